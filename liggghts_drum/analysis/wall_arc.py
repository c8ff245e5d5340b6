"""The wall layer along the arc: contacts, slip, spin and wall friction against the position on the wall.

docs/slip.md: the wall layer slips at low fill and not at high fill, and the data put the
transition at ``φ_u = ε + θ``, where the bed's contact with the wall ends on the rising side. The
whole-arc means of :mod:`.wall` and :mod:`.wallforce` cannot say where along the arc the layer
slips; this bins the same wall layer by its angular position.

The angle ``φ`` of a grain's centre is measured about the axis from the drum's bottom, positive in
the direction the wall moves: ``φ = atan2(x', −y')`` in the canonical frame (:mod:`.base`), so 0°
is straight down, +90° the rising side, −90° the falling side, for either sense of rotation (the
canonical frame mirrors ``x'`` for rpm < 0). A bed at rest-angle θ with segment half-angle ε wets
the wall over ``θ − ε ≤ φ ≤ θ + ε``.

Per steady frame, the rows of the wall layer (:func:`~.wallforce.wall_rows`: the rule of
:func:`~.wall.touches_wall`, in the axial band, per sphere row as in :mod:`.wallforce`), in bins of
``bin_deg`` (5°) from −180° to 180°:

* ``contacts_per_frame``: wall-layer rows per frame (geometric rule); ``pressed_per_frame``: those
  the wall pushes, ``F_n > 0`` (with wall forces);
* ``velocity_ratio = ⟨v_φ⟩/(ωR)`` of the centres, ``velocity_ratio_rigid = ⟨ρ⟩/R`` (what rigid
  rotation gives) and the **wall slip** ``slip = 1 − velocity_ratio/velocity_ratio_rigid``
  (0 rigid, 1 at rest; the whole-arc rule of :data:`~.wall.REGIME_RULE`, bin by bin);
  ``spin_over_omega = ⟨spin⟩/ω``; ``contact_slip = 1 − ⟨v_φ + a·spin⟩/(ωR)`` (0: the contact
  point moves with the wall);
* with wall forces (``run.wall_forces``), over the pressed rows: ``f_n_n`` (mean ``F_n`` per
  contact), ``f_n_over_weight`` (``F_n/(m g)``), ``mobilised_friction`` ``⟨√(F_t² + F_z²)/(μ_w F_n)⟩``,
  ``sliding_fraction`` (at the Coulomb limit, :data:`~.wallforce.SLIDING_TOL`) and the signed
  ``f_t_over_f_n = ⟨F_t⟩/⟨F_n⟩`` (> 0: the wall drags the layer along; μ_w at full sliding).

Errors are block-averaged standard errors over the steady frames (:func:`~.base.block_mean_error`);
the ratio ``⟨F_t⟩/⟨F_n⟩`` is block-averaged as a ratio of sums.

The **ends of the wetted arc** are read off ``contacts_per_frame``: from its peak, outwards to where
it falls below :data:`ARC_END_FRACTION` of the arc's plateau (the median over the bins holding at
least a tenth of the peak), linearly between bin centres; their errors are the block scatter of the
same rule applied to each block's profile.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from ..errors import InputError
from .base import AnalysisBase, BlockAccumulator, DrumGeometry, block_mean_error
from .io import WALL_ARC_CSV
from .wall import CONTACT_TOL, azimuthal_velocity
from .wallforce import SLIDING_TOL, at_coulomb_limit, mobilised_friction, wall_rows

__all__ = [
    "ARC_END_FRACTION",
    "BIN_DEG",
    "SLIP_THRESHOLD",
    "WALL_ARC_COLUMNS",
    "WallArc",
    "arc_angle_deg",
    "arc_ends",
]

log = logging.getLogger(__name__)

#: Default bin width along the arc.
BIN_DEG = 5.0
#: The wall slip above which a bin counts as slipping (the regime rule's threshold for slipping).
SLIP_THRESHOLD = 0.1
#: An end of the wetted arc is where the contacts per bin fall below this fraction of the plateau.
ARC_END_FRACTION = 0.5

_NAMES = (
    "velocity_ratio",
    "rho_over_R",
    "spin_over_omega",
    "contact_slip",
    "f_n_n",
    "f_t_n",
    "f_n_over_weight",
    "mobilised_friction",
    "sliding_fraction",
)
#: Per-bin quantities with a block error, in the order of ``wall_arc.csv``.
_ERR_NAMES = (
    "contacts_per_frame",
    "pressed_per_frame",
    "velocity_ratio",
    "slip",
    "spin_over_omega",
    "contact_slip",
    "f_n_n",
    "f_n_over_weight",
    "mobilised_friction",
    "sliding_fraction",
    "f_t_over_f_n",
)
#: The columns of ``wall_arc.csv``: one row per bin.
WALL_ARC_COLUMNS = (
    "phi_lo_deg",
    "phi_hi_deg",
    "phi_deg",
    "velocity_ratio_rigid",
    *(c for k in _ERR_NAMES for c in (k, k + "_err")),
)


def arc_angle_deg(x, y):
    """``φ`` in degrees, (−180°, 180°]: about the axis from the bottom (−y'), positive toward +x'.

    Examples
    --------
    >>> arc_angle_deg(np.array([0.0, 1.0, -1.0]), np.array([-1.0, 0.0, 0.0]))
    array([  0.,  90., -90.])
    """
    return np.degrees(np.arctan2(x, -y))


def arc_ends(phi_deg, contacts, fraction: float = ARC_END_FRACTION) -> tuple[float, float]:
    """``(lower, upper)``: where a contacts-per-bin profile falls below ``fraction`` of its plateau.

    Parameters
    ----------
    phi_deg : ndarray
        Bin centres, equally spaced round the whole circle.
    contacts : ndarray
        Contacts per bin (e.g. per frame).
    fraction : float
        Of the plateau: the median over the bins holding at least a tenth of the peak.

    Returns
    -------
    tuple of float
        Interpolated linearly between bin centres, walking out from the peak (so the lower end may
        be below −180° or the upper above 180° if the arc crosses the top); NaN when there is no
        contact or the whole circle is above the level.

    Examples
    --------
    >>> phi = np.arange(-177.5, 180, 5.0)
    >>> arc_ends(phi, np.where(np.abs(phi) < 40, 4.0, 0.0))
    (-40.0, 40.0)
    """
    c = np.nan_to_num(np.asarray(contacts, float))
    if not len(c) or c.max() <= 0:
        return math.nan, math.nan
    level = fraction * float(np.median(c[c >= 0.1 * c.max()]))
    above = c >= level
    if above.all():
        return math.nan, math.nan
    nb, k = len(c), int(np.argmax(c))
    width = float(phi_deg[1] - phi_deg[0])
    ends = []
    for step in (-1, 1):
        j = k
        while above[(j + step) % nb]:
            j += step
        inner, outer = c[j % nb], c[(j + step) % nb]
        ends.append(float(phi_deg[k] + (j - k + step * (inner - level) / (inner - outer)) * width))
    return ends[0], ends[1]


class WallArc(AnalysisBase):
    """Wall-layer contacts, slip, spin and friction binned along the arc (see the module docstring).

    Each frame's per-bin sums are kept (a few kB), so that the averaging can start at a steady cut
    found after the pass: :meth:`conclude` averages the frames from any frame on; ``run`` averages
    them all.

    Parameters
    ----------
    geometry : DrumGeometry
    bin_deg : float
        Bin width; 360° must be a whole number of bins.
    n_blocks : int
        Blocks for the errors.
    mu_wall : float or None
        The wall friction (None: no mobilised friction or sliding fraction).
    g_mps2 : float
        Gravity, for ``F_n/(m g)``.
    contact_tol : float
        The wall-contact tolerance of :func:`~.wall.touches_wall`.
    """

    def __init__(
        self,
        geometry: DrumGeometry,
        *,
        bin_deg: float = BIN_DEG,
        n_blocks: int = 10,
        mu_wall: float | None = None,
        g_mps2: float = 9.81,
        contact_tol: float = CONTACT_TOL,
    ):
        super().__init__(geometry)
        nb = 360.0 / bin_deg if isinstance(bin_deg, (int, float)) and bin_deg > 0 else math.nan
        if not (math.isfinite(nb) and abs(nb - round(nb)) < 1e-9 and round(nb) >= 2):
            raise InputError("bin_deg", bin_deg, "a bin width in degrees that divides 360 (e.g. 5)")
        self.bin_deg = float(bin_deg)
        self.n_bins = int(round(nb))
        self.edges_deg = np.linspace(-180.0, 180.0, self.n_bins + 1)
        self.n_blocks = max(1, int(n_blocks))
        self.mu_wall = mu_wall
        self.g = float(g_mps2)
        self.contact_tol = float(contact_tol)
        self._template = BlockAccumulator(1, self.n_bins, _NAMES)  # only its frame_sums are used

    def _prepare(self):
        self._sums: list[tuple] = []
        self.has_forces = False

    def _single_frame(self, index, p, frame):
        self._sums.append(self.frame_sums(frame))

    def frame_sums(self, frame) -> tuple:
        """One frame's per-bin count and sums (:meth:`~.base.BlockAccumulator.frame_sums`)."""
        g = self.geometry
        w = wall_rows(frame, g, self.contact_tol, near_wall=True)
        self.has_forces |= w.has_forces
        sel = w.layer & (w.rho > 0)
        x, y, rho, a, spin = w.x[sel], w.y[sel], w.rho[sel], w.radius[sel], w.spin[sel]
        f_n, f_t = w.f_n[sel], w.f_t[sel]
        bins = np.clip(((arc_angle_deg(x, y) + 180.0) // self.bin_deg).astype(np.int64), 0, self.n_bins - 1)
        vphi = azimuthal_velocity(x, y, w.vx[sel], w.vy[sel], rho)
        wR = g.wall_speed_mps
        # force samples only where the wall pushes; NaN elsewhere keeps them out of their counts
        pressed = f_n > 0
        nan = np.full(len(x), np.nan)
        ratio = mobilised_friction(f_n, f_t, w.f_z[sel], self.mu_wall)
        return self._template.frame_sums(
            bins,
            velocity_ratio=vphi / wR,
            rho_over_R=rho / g.radius_m,
            spin_over_omega=spin / g.omega_radps,
            contact_slip=1.0 - (vphi + a * spin) / wR,
            f_n_n=np.where(pressed, f_n, nan),
            f_t_n=np.where(pressed, f_t, nan),
            f_n_over_weight=np.where(pressed, f_n / (w.mass[sel] * self.g), nan),
            mobilised_friction=np.where(pressed, ratio, nan),
            sliding_fraction=np.where(pressed, at_coulomb_limit(ratio), nan),
        )

    def _conclude(self):
        self.conclude(0)

    def conclude(self, first_frame: int = 0) -> None:
        """Average the frames from ``first_frame`` (0-based, in pass order) on into ``results``."""
        kept = self._sums[int(first_frame) :]
        n = len(kept)
        nb = self.n_bins
        B = max(1, min(self.n_blocks, n))
        acc = BlockAccumulator(B, nb, _NAMES)
        frames_b = np.zeros(B)
        for j, s in enumerate(kept):
            b = min(j * B // max(n, 1), B - 1)
            acc.add_sums(b, s)
            frames_b[b] += 1
        per_frame = np.repeat(frames_b[:, None], nb, axis=1)
        res = self.results
        res.clear()
        res.phi_lo_deg, res.phi_hi_deg = self.edges_deg[:-1], self.edges_deg[1:]
        res.phi_deg = 0.5 * (res.phi_lo_deg + res.phi_hi_deg)
        res.contacts_per_frame, res.contacts_per_frame_err, _ = block_mean_error(acc.count, per_frame)
        res.pressed_per_frame, res.pressed_per_frame_err, _ = block_mean_error(acc.counts["f_n_n"], per_frame)
        for k in _NAMES:
            res[k], res[k + "_err"] = acc.result(k)
        res.velocity_ratio_rigid = res.pop("rho_over_R")
        res.pop("rho_over_R_err")
        with np.errstate(invalid="ignore", divide="ignore"):
            res.slip = 1.0 - res.velocity_ratio / res.velocity_ratio_rigid
            res.slip_err = res.velocity_ratio_err / res.velocity_ratio_rigid
        # a ratio of sums, block-averaged as one: the F_n sums are the weights
        res.f_t_over_f_n, res.f_t_over_f_n_err, _ = block_mean_error(acc.sums["f_t_n"], acc.sums["f_n_n"])
        res.pop("f_t_n")
        res.pop("f_t_n_err")
        if not self.has_forces:
            res.pressed_per_frame = np.full(nb, np.nan)
            res.pressed_per_frame_err = np.full(nb, np.nan)
        res.arc_lower_deg, res.arc_upper_deg = arc_ends(res.phi_deg, res.contacts_per_frame)
        # the ends' errors: the same rule on each block's profile, block-averaged
        with np.errstate(invalid="ignore", divide="ignore"):
            ends = np.array([arc_ends(res.phi_deg, acc.count[b] / frames_b[b]) for b in range(B)]).reshape(B, 2)
        ok = np.isfinite(ends) & (frames_b[:, None] > 0)
        _, err, _ = block_mean_error(np.where(ok, ends, 0.0) * frames_b[:, None], np.where(ok, frames_b[:, None], 0.0))
        res.arc_lower_err_deg, res.arc_upper_err_deg = float(err[0]), float(err[1])
        res.n_frames = n
        res.n_blocks = acc.blocks_with_data()
        res.n_samples = int(acc.count.sum())
        res.has_forces = self.has_forces
        log.debug(
            "wall arc: %d frames, %d samples, arc %.1f to %.1f deg",
            n,
            res.n_samples,
            res.arc_lower_deg,
            res.arc_upper_deg,
        )

    def rows(self) -> list[list[float]]:
        """``wall_arc.csv``'s rows (:data:`WALL_ARC_COLUMNS`), one per bin."""
        res = self.results
        return [[float(res[c][i]) for c in WALL_ARC_COLUMNS] for i in range(self.n_bins)]

    def summary(self, *, theta_deg: float | None = None, eps_deg: float | None = None) -> dict:
        """The compact ``summary["wall_arc"]``: bins, the arc's ends, where the wall layer slips.

        Parameters
        ----------
        theta_deg, eps_deg : float, optional
            The run's θ and ε: the ends a flat-surfaced segment would have, ``θ ∓ ε``, go beside
            the measured ones.
        """
        res = self.results
        lo, hi = res.arc_lower_deg, res.arc_upper_deg
        out: dict = {
            "csv": WALL_ARC_CSV,
            "bin_deg": self.bin_deg,
            "phi_edges_deg": self.edges_deg,
            "phi_rule": "phi = atan2(x', -y') of the centre: 0 at the bottom, positive in the direction "
            "the wall moves (the rising side), for either sense of rotation",
            "contact_rule": f"rho + a >= R - {self.contact_tol:g} a, in the axial band (per dump row); "
            "forces over the rows with F_n > 0",
            "n_frames": res.n_frames,
            "n_blocks": res.n_blocks,
            "n_samples": res.n_samples,
            "has_forces": res.has_forces,
            "mu_wall": self.mu_wall,
            "sliding_tol": SLIDING_TOL,
            "arc_lower_deg": lo,
            "arc_lower_err_deg": res.arc_lower_err_deg,
            "arc_upper_deg": hi,
            "arc_upper_err_deg": res.arc_upper_err_deg,
            "arc_end_rule": f"contacts per frame below {ARC_END_FRACTION:g} of the plateau (median of the "
            "bins with at least a tenth of the peak), walking out from the peak, linear between bin centres",
        }
        if theta_deg is not None and eps_deg is not None and math.isfinite(theta_deg) and math.isfinite(eps_deg):
            out["theta_minus_eps_deg"] = theta_deg - eps_deg
            out["theta_plus_eps_deg"] = theta_deg + eps_deg
        # where the layer slips: bins centred within the measured arc
        inside = (res.phi_deg >= lo) & (res.phi_deg <= hi) & np.isfinite(res.slip)
        slipping = inside & (res.slip > SLIP_THRESHOLD)
        out["slip_threshold"] = SLIP_THRESHOLD
        out["slip_above_threshold_deg"] = _runs(res.phi_lo_deg, res.phi_hi_deg, slipping)
        out["slip_above_threshold_fraction_of_arc"] = float(slipping.sum() / inside.sum()) if inside.any() else math.nan
        if inside.any():
            k = int(np.flatnonzero(inside)[np.argmax(res.slip[inside])])
            out["slip_max"] = {
                key: float(res[key][k])
                for key in (
                    "phi_deg",
                    "slip",
                    "slip_err",
                    "spin_over_omega",
                    "spin_over_omega_err",
                    "contacts_per_frame",
                    "mobilised_friction",
                    "mobilised_friction_err",
                    "sliding_fraction",
                    "f_t_over_f_n",
                )
            }
        else:
            out["slip_max"] = None
        return out


def _runs(lo_deg, hi_deg, mask) -> list[list[float]]:
    """``[[from, to], ...]``: the spans of consecutive bins where ``mask`` holds, in degrees.

    Examples
    --------
    >>> _runs(np.arange(0.0, 50, 10), np.arange(10.0, 60, 10), np.array([1, 1, 0, 1, 0], bool))
    [[0.0, 20.0], [30.0, 40.0]]
    """
    out: list[list[float]] = []
    for k in np.flatnonzero(mask):
        if out and k > 0 and mask[k - 1]:
            out[-1][1] = float(hi_deg[k])
        else:
            out.append([float(lo_deg[k]), float(hi_deg[k])])
    return out
