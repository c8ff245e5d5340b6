"""Wall-contact mechanics: the drum wall's force on the wall layer, friction mobilised, torque balance.

Input: dumps with the drum wall's force on each grain, ``f_force_drum[1..3]``
(:data:`~liggghts_drum.deck.render.WALL_FORCE_COLUMNS`), which both engines write when the
scene sets ``run.wall_forces`` (LIGGGHTS 3.8: ``fix drum wall/gran ... store_force yes``,
docs/liggghts-3.8-notes.md §11). Without those columns there is nothing to report and
:meth:`WallMechanics.results` is None.

Per steady frame, for the grains of the wall layer (:func:`~.wall.touches_wall`, in the axial
band), in the canonical frame (drum turning counter-clockwise about +z'):

* ``F_n = -F·ρ̂`` (along the inward radius, > 0 pressing), ``F_t = F·φ̂`` (along the wall's
  motion, > 0 when the wall drags the grain with it), ``F_z`` (axial);
* the mobilised friction ``m = √(F_t² + F_z²) / (μ_w F_n)`` of each contact (``F_n > 0``) and
  the fraction at the Coulomb limit, ``m ≥ 1 − SLIDING_TOL`` (sliding);
* the layer's ``v_φ/(ωR)``, ``spin/ω`` and the slip of the contact point,
  ``1 − (v_φ + a·spin)/(ωR)`` (0 rolling on the wall, 1 at rest);
* per frame, the torques about the axis: the wall friction on every grain,
  ``T_w = Σ (ρ + a) F_t`` (the normal force of the smooth cylinder has none), against the
  weight of the whole bed, ``T_g = −g Σ m x'`` (the wall must supply ``−T_g`` in steady
  state: frictionless caps add nothing about the axis; lifters do, and are not in ``T_w``);
  and for the layer in the band, per unit length, its wall torque, its own weight's torque
  and their sum with the sign changed, the torque the bed above must exert on the layer if
  the layer's angular momentum is steady (neglecting the grains that enter and leave it);
* the **layer slip**, the slip between the first and second layers: the mean angular velocity of
  the centres about the axis, ``Ω_k = ⟨v_φ/ρ⟩`` over layer ``k`` in the band, as
  ``(Ω_1 − Ω_2)/ω`` (= ``(Ω_1 − Ω_2) R / (ωR)``, a speed at the wall in units of ωR). Layer 1 is
  the wall layer (:func:`~.wall.touches_wall`, whether or not it is pressed this frame), layer 2
  the grains whose gap to the wall, ``R − ρ − a``, is in ``[0.5 d, 1.5 d)`` (a grain resting in
  the hollows of the wall layer has a gap of 0.82–0.87 d; the third layer's is ≈ 1.7 d). Rigid
  rotation gives 0; the wall slip of the same convention is ``1 − Ω_1/ω``, so the two add up to
  the second layer's lag, ``1 − Ω_2/ω``. Per frame, then block-averaged.

``F_n``/``F_t`` are about the radius through the grain's centre: exact for the smooth
(primitive) cylinder. An N-facet mesh tilts the facet normal from the radius by up to 180°/N,
which moves up to ``sin(180°/N) F_n`` into ``F_t`` (0.044 F_n for 72 facets) and so biases the
mobilised friction; for a mesh wall LIGGGHTS' per-contact ``compute wall/gran/local``
(``force_normal force_tangential``) gives the exact split (§11).

Errors are block-averaged standard errors over the steady frames, as elsewhere.
"""

from __future__ import annotations

import math
import types

import numpy as np

from ..deck.render import WALL_FORCE_COLUMNS
from .base import AnalysisBase, BlockAccumulator, DrumGeometry, _rotate
from .wall import CONTACT_TOL, azimuthal_velocity, touches_wall

__all__ = [
    "LAYER2_GAP_DP",
    "SLIDING_TOL",
    "WALL_FORCE_COLUMNS",
    "WallMechanics",
    "at_coulomb_limit",
    "decompose",
    "mobilised_friction",
    "wall_rows",
]

#: A contact is at the Coulomb limit (sliding) when its mobilised friction is at least 1 - this.
#: Sliding contacts hold |F_t| = μ_w F_n exactly in both engines' LIGGGHTS law; the dumps'
#: 6 significant digits (``%g``) put ~1e-5 of noise on the ratio.
SLIDING_TOL = 1e-3

_CONTACT_NAMES = (
    "f_n_n",
    "f_t_n",
    "abs_f_t_n",
    "f_n_over_weight",
    "f_t_over_weight",
    "mobilised_friction",
    "sliding_fraction",
    "velocity_ratio",
    "spin_over_omega",
    "contact_slip",
)
_FRAME_NAMES = (
    "n_contacts",
    "wall_torque_nm",
    "bed_weight_torque_nm",
    "layer_wall_torque_nm_per_m",
    "layer_weight_torque_nm_per_m",
    "layer_torque_from_bed_nm_per_m",
    "layer1_angular_velocity_ratio",
    "layer2_angular_velocity_ratio",
    "layer1_velocity_ratio",
    "layer2_velocity_ratio",
    "layer_slip",
)
#: The second layer: grains whose gap to the wall, ``R − ρ − a``, is in this range of diameters.
LAYER2_GAP_DP = (0.5, 1.5)


def decompose(x, y, fx, fy):
    """``(F_n, F_t, ρ)``: a force at ``(x, y)`` along the inward radius and the counter-clockwise tangent.

    Examples
    --------
    >>> decompose(np.array([0.0]), np.array([-1.0]), np.array([0.5]), np.array([2.0]))
    (array([2.]), array([0.5]), array([1.]))
    """
    rho = np.hypot(x, y)
    rs = np.where(rho > 0, rho, 1.0)
    return -(x * fx + y * fy) / rs, (x * fy - y * fx) / rs, rho


def mobilised_friction(f_n, f_t, f_z, mu_wall: float):
    """``√(F_t² + F_z²) / (μ_w F_n)`` (NaN where ``F_n ≤ 0`` or ``μ_w`` is not positive)."""
    f_n = np.asarray(f_n, float)
    if not (mu_wall is not None and math.isfinite(mu_wall) and mu_wall > 0):
        return np.full(f_n.shape, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(f_n > 0, np.hypot(f_t, f_z) / (mu_wall * f_n), np.nan)


def at_coulomb_limit(ratio):
    """1.0 where a contact's mobilised friction is at the Coulomb limit (``≥ 1 − SLIDING_TOL``), 0.0
    below, NaN where it is undefined: the per-contact sample of the sliding fraction."""
    ratio = np.asarray(ratio, float)
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(ratio), (ratio >= 1.0 - SLIDING_TOL).astype(float), np.nan)


def wall_rows(
    frame, geometry: DrumGeometry, contact_tol: float = CONTACT_TOL, *, near_wall: bool = False
) -> types.SimpleNamespace:
    """One frame's dump rows in the canonical frame, with the wall force split and the wall layer.

    Per row (a clump's spheres one by one: each touches the wall with its own force), not per
    body. Without the wall-force columns the forces are NaN (no row is then pressed).

    Parameters
    ----------
    frame : liggghts_drum.frames.Frame
    geometry : DrumGeometry
    contact_tol : float
        The wall-contact tolerance of :func:`~.wall.touches_wall`.
    near_wall : bool
        Only the rows that can touch the wall, ``ρ ≥ R − (1 + contact_tol) a_max`` (a tenth of a
        bed: cheaper for an analysis of the wall layer alone).

    Returns
    -------
    types.SimpleNamespace
        ``x, y, z, vx, vy`` (canonical), ``spin`` (about +z', NaN without the omega column),
        ``radius``, ``mass`` (NaN without the column), ``f_n, f_t, f_z`` (:func:`decompose`), ``rho``,
        ``band`` (in the axial band), ``layer`` (:func:`~.wall.touches_wall` and in the band) and
        ``has_forces``.
    """
    g = geometry
    M = g.basis()
    get = frame.__getitem__
    if near_wall and "radius" in frame and frame.natoms:
        # the distance to the axis from the two dump columns across it (the basis only permutes and
        # negates them), with a margin for the rounding
        across = [c for i, c in enumerate("xyz") if i != g.axis_index()]
        r2 = frame[across[0]] ** 2 + frame[across[1]] ** 2
        reach = max(g.radius_m - (1.0 + contact_tol) * float(frame["radius"].max()), 0.0)
        idx = np.flatnonzero(r2 >= (reach * (1.0 - 1e-6)) ** 2)

        def get(c):
            return frame[c][idx]

    x, y, z = _rotate(M, get("x"), get("y"), get("z"))
    vx, vy, _ = _rotate(M, get("vx"), get("vy"), get("vz"))
    n = len(x)
    has_forces = all(c in frame for c in WALL_FORCE_COLUMNS)
    if has_forces:
        fx, fy, fz = _rotate(M, *(get(c) for c in WALL_FORCE_COLUMNS))
    else:
        fx = fy = fz = np.full(n, np.nan)
    w_axis = "omega" + "xyz"[g.axis_index()]
    # an angular velocity is a pseudovector: the mirror (rpm < 0) flips it once more
    spin = get(w_axis) * M[2][g.axis_index()] * g.sense if w_axis in frame else np.full(n, np.nan)
    if "radius" in frame:
        a = get("radius").astype(float)
    else:
        a = np.full(n, 0.5 * float(g.particle_diameter_m or math.nan))
    mass = get("mass").astype(float) if "mass" in frame else np.full(n, math.nan)
    f_n, f_t, rho = decompose(x, y, fx, fy)
    half = g.band_half_length(frame)
    band = np.abs(z) <= half if math.isfinite(half) else np.ones(n, bool)
    layer = touches_wall(rho, a, g.radius_m, contact_tol) & band
    return types.SimpleNamespace(
        x=x,
        y=y,
        z=z,
        vx=vx,
        vy=vy,
        spin=spin,
        radius=a,
        mass=mass,
        f_n=f_n,
        f_t=f_t,
        f_z=fz,
        rho=rho,
        band=band,
        layer=layer,
        has_forces=has_forces,
    )


class WallMechanics(AnalysisBase):
    """Block-averaged wall forces, friction and torques over the steady frames (see module docstring).

    Each frame's sums are kept (a few numbers), so that the averaging can start at a steady cut
    found after the pass (:meth:`conclude`), in the same pass as every other analysis
    (:class:`~.pipeline.DrumAnalysis`). Whether the dumps have the wall-force columns is decided
    by the first frame: without them nothing is computed and :meth:`results` is None.

    Parameters
    ----------
    geometry : DrumGeometry
    mu_wall : float or None
        The wall friction coefficient (None: no mobilised friction or sliding fraction).
    n_blocks : int
    g_mps2 : float
    contact_tol : float
        The wall-contact tolerance of :func:`~.wall.touches_wall`.
    """

    def __init__(
        self,
        geometry: DrumGeometry,
        *,
        mu_wall: float | None,
        n_blocks: int = 10,
        g_mps2: float = 9.81,
        contact_tol: float = CONTACT_TOL,
    ):
        super().__init__(geometry)
        self.n_blocks_requested = int(n_blocks)
        self.mu_wall = mu_wall
        self.g = float(g_mps2)
        self.contact_tol = float(contact_tol)
        # only their frame_sums are used (they do not depend on the blocks)
        self._contacts_t = BlockAccumulator(1, 1, _CONTACT_NAMES)
        self._frames_t = BlockAccumulator(1, 1, _FRAME_NAMES)
        self._prepare()

    def _prepare(self):
        self._sums: list[tuple | None] = []
        self.has_forces: bool | None = None  # decided by the first frame

    def _single_frame(self, index, p, frame):
        if self.has_forces is None:
            self.has_forces = all(c in frame for c in WALL_FORCE_COLUMNS)
        ok = self.has_forces and all(c in frame for c in WALL_FORCE_COLUMNS)
        self._sums.append(self.frame_sums(frame, p) if ok else None)

    def frame_sums(self, frame, bed) -> tuple:
        """One frame's sums: ``(contact sums, frame sums, layer grains, forces outside the rule)``.

        ``bed`` is the frame's :class:`~.base.Particles` (bodies: a clump's weight once, at its
        centre of mass).
        """
        g = self.geometry
        w = wall_rows(frame, g, self.contact_tol)
        x, y, vx, vy, spin, a, mass = w.x, w.y, w.vx, w.vy, w.spin, w.radius, w.mass
        f_n, f_t, fz, rho, band, layer = w.f_n, w.f_t, w.f_z, w.rho, w.band, w.layer
        wR, om = g.wall_speed_mps, g.omega_radps
        half = g.band_half_length(frame)
        pushed = f_n > 0
        c = layer & pushed
        weight = mass[c] * self.g
        vphi = azimuthal_velocity(x[c], y[c], vx[c], vy[c], rho[c])
        ratio = mobilised_friction(f_n[c], f_t[c], fz[c], self.mu_wall)
        sliding = at_coulomb_limit(ratio)
        contacts = self._contacts_t.frame_sums(
            np.zeros(int(c.sum()), dtype=np.int64),
            f_n_n=f_n[c],
            f_t_n=f_t[c],
            abs_f_t_n=np.hypot(f_t[c], fz[c]),
            f_n_over_weight=f_n[c] / weight,
            f_t_over_weight=f_t[c] / weight,
            mobilised_friction=ratio,
            sliding_fraction=sliding,
            velocity_ratio=vphi / wR,
            spin_over_omega=spin[c] / om,
            contact_slip=1.0 - (vphi + a[c] * spin[c]) / wR,
        )
        # torques about the axis (positive with the drum); the wall's acts at the contact, rho + a
        t_wall = (rho + a) * f_t
        length = 2.0 * half if math.isfinite(half) else float(np.ptp(frame.box[g.axis_index()]))
        layer_wall = float(t_wall[layer].sum()) / length
        clumps = "mol" in frame and bool((frame["mol"] > 0).any())  # a row's mass is its body's
        layers = self._layers(x, y, vx, vy, rho, a, band, layer)
        layer_weight = math.nan if clumps else -self.g * float((mass[layer] * x[layer]).sum()) / length
        frames = self._frames_t.frame_sums(
            np.zeros(1, dtype=np.int64),
            n_contacts=np.array([float(c.sum())]),
            wall_torque_nm=np.array([float(t_wall[pushed].sum())]),
            bed_weight_torque_nm=np.array([-self.g * float((bed.mass * bed.x).sum())]),
            layer_wall_torque_nm_per_m=np.array([layer_wall]),
            layer_weight_torque_nm_per_m=np.array([layer_weight]),
            layer_torque_from_bed_nm_per_m=np.array([-(layer_wall + layer_weight)]),
            **{k: np.array([v]) for k, v in layers.items()},
        )
        return contacts, frames, int(layer.sum()), int((pushed & band & ~layer).sum())

    def _conclude(self):
        self.conclude(0)

    def conclude(self, first_frame: int = 0) -> None:
        """Block-average the frames from ``first_frame`` (0-based, in pass order) on.

        The blocks are laid out over all those frames; a frame without the force columns is left
        out of them (as a frame that was never added).
        """
        kept = self._sums[int(first_frame) :]
        n_expected = max(1, len(kept))
        self.n_blocks = max(1, min(self.n_blocks_requested, n_expected))
        self.contacts = BlockAccumulator(self.n_blocks, 1, _CONTACT_NAMES)
        self.frames = BlockAccumulator(self.n_blocks, 1, _FRAME_NAMES)
        self.n_layer = 0  # wall-layer grains (geometric rule) summed over frames
        self.n_force_outside = 0  # grains with a wall force that the rule does not count
        n = 0
        for s in kept:
            if s is None:
                continue
            block = min(n * self.n_blocks // n_expected, self.n_blocks - 1)
            self.contacts.add_sums(block, s[0])
            self.frames.add_sums(block, s[1])
            self.n_layer += s[2]
            self.n_force_outside += s[3]
            n += 1
        self.n_frames = n

    def _layers(self, x, y, vx, vy, rho, a, band, layer1) -> dict[str, float]:
        """One frame's first- and second-layer means and the layer slip (module docstring)."""
        g = self.geometry
        R, om = g.radius_m, g.omega_radps
        gap = R - rho - a
        lo, hi = LAYER2_GAP_DP
        layer2 = band & (gap >= lo * 2.0 * a) & (gap < hi * 2.0 * a) & (rho > 0)
        out = {}
        for k, sel in (("1", layer1 & (rho > 0)), ("2", layer2)):
            vphi = azimuthal_velocity(x[sel], y[sel], vx[sel], vy[sel], rho[sel])
            n = int(sel.sum())
            out[f"layer{k}_angular_velocity_ratio"] = float(np.mean(vphi / rho[sel])) / om if n else math.nan
            out[f"layer{k}_velocity_ratio"] = float(np.mean(vphi)) / g.wall_speed_mps if n else math.nan
        out["layer_slip"] = out["layer1_angular_velocity_ratio"] - out["layer2_angular_velocity_ratio"]
        return out

    def summary(self) -> dict | None:
        """The ``wall_mechanics`` table of ``summary.json`` (after :meth:`conclude`), None without
        wall forces or a frame that has them."""
        if not self.has_forces or not self.n_frames:
            return None
        out: dict = {}
        for acc in (self.contacts, self.frames):
            for name in acc.names:
                m, e = acc.result(name)
                out[name] = float(m[0])
                out[name + "_err"] = float(e[0])
        total = self.frames.sums["n_contacts"].sum()
        out.update(
            n_frames=self.n_frames,
            n_blocks=self.contacts.blocks_with_data(),
            n_contact_samples=int(total),
            fraction_of_layer_in_contact=float(total / self.n_layer) if self.n_layer else math.nan,
            n_force_outside_rule=self.n_force_outside,
            mu_wall=self.mu_wall,
            sliding_tol=SLIDING_TOL,
            torque_balance=(
                out["wall_torque_nm"] / -out["bed_weight_torque_nm"] if out["bed_weight_torque_nm"] else math.nan
            ),
            contact_rule=f"rho + a >= R - {self.contact_tol:g} a, in the axial band, and F_n > 0",
            layer_slip_rule="(Omega_1 - Omega_2)/omega, Omega_k = <v_phi/rho> over layer k in the band; "
            f"layer 1 rho + a >= R - {self.contact_tol:g} a, layer 2 gap R - rho - a in "
            f"[{LAYER2_GAP_DP[0]:g} d, {LAYER2_GAP_DP[1]:g} d)",
            decomposition="F_n along the inward radius, F_t along the counter-clockwise tangent (with "
            "the drum), F_z axial; exact for the smooth cylinder, a mesh's facet normal is tilted by "
            "up to 180/N deg",
            columns=list(WALL_FORCE_COLUMNS),
        )
        return out
