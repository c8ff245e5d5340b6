"""Particles in contact with the wall (the paper's Figs. 9 and 12), Mellmann's eq. (5), regime.

Wall contact: a particle of radius ``a`` at distance ``ρ`` from the axis touches the
wall when ``ρ + a ≥ R - tol`` with ``tol = contact_tol · a`` (10 % by default: soft
contacts overlap slightly, and a faceted wall sits a little inside ``R``). Only the
central axial band is used.

Dimensionless quantities, both divided by the wall speed ``ωR``:

* ``velocity_ratio = ⟨v_φ⟩ / (ωR)`` with ``v_φ`` the azimuthal velocity of the centre
  (positive with the drum). A bed in rigid rotation gives ``⟨ρ⟩/R`` (0.97 for 3 mm
  spheres in the 100 mm drum, the paper's remark on Fig. 9): reported as
  ``velocity_ratio_rigid``.
* ``spin_ratio = ⟨spin · a⟩ / (ωR)``: the surface speed of the particle's own rotation
  over the wall speed (spin positive with the drum). Rigid rotation gives ``a/R``.
  ``spin_over_omega = ⟨spin⟩ / ω`` is reported too (1 for rigid rotation).

Errors are block-averaged standard errors over the steady frames, as for the profiles.
"""

from __future__ import annotations

import math

import numpy as np

from .. import physics
from .base import AnalysisBase, BlockAccumulator

__all__ = [
    "CONTACT_TOL",
    "WallContact",
    "azimuthal_velocity",
    "touches_wall",
    "mellmann_mu_w_crit",
    "classify_regime",
    "wall_slip",
    "REGIME_RULE",
]

#: Default wall-contact tolerance, as a fraction of the particle radius (see the module docstring).
CONTACT_TOL = 0.1


def touches_wall(rho, radius, radius_m: float, contact_tol: float = CONTACT_TOL):
    """The wall-contact rule: ``ρ + a ≥ R − contact_tol · a`` (boolean array)."""
    return rho + radius >= radius_m - contact_tol * radius


def azimuthal_velocity(x, y, vx, vy, rho):
    """``v_φ`` of the centres, positive counter-clockwise seen from +z (``ρ = 0`` reads 0)."""
    rs = np.where(rho > 0, rho, 1.0)
    return (x * vy - y * vx) / rs


class WallContact(AnalysisBase):
    """Block-averaged velocity and spin ratios of the wall-contact particles."""

    def __init__(self, geometry, n_frames: int, *, n_blocks: int = 10, contact_tol: float = CONTACT_TOL):
        super().__init__(geometry)
        self.n_expected = max(1, int(n_frames))
        self.n_blocks = max(1, min(int(n_blocks), self.n_expected))
        self.contact_tol = float(contact_tol)

    def _prepare(self):
        self.acc = BlockAccumulator(self.n_blocks, 1, ["velocity_ratio", "spin_ratio", "spin_over_omega", "rho_over_R"])

    def _single_frame(self, index, p, frame):
        sums = self.frame_sums(p, frame)
        if sums is not None:
            self.add_frame(index, sums)

    def frame_sums(self, p, frame) -> tuple | None:
        """One frame's contribution (None: no particle at the wall), for :meth:`add_frame`.

        It needs no θ, so the one-pass analysis keeps it for every frame and adds the
        frames after the steady cut once the cut is known.
        """
        g = self.geometry
        R, wR, om = g.radius_m, g.wall_speed_mps, g.omega_radps
        # only particles that can touch the wall get the (costly) hypot: rho >= R - (1 + tol) a
        # needs x² + y² >= (R - (1 + tol) a_max)², with a margin for the rounding of either
        reach = R - (1.0 + self.contact_tol) * float(p.radius.max()) if len(p) else 0.0
        near = np.flatnonzero(p.x * p.x + p.y * p.y >= (reach * (1.0 - 1e-6)) ** 2) if reach > 0 else slice(None)
        x, y, a = p.x[near], p.y[near], p.radius[near]
        rho = np.hypot(x, y)
        sel = touches_wall(rho, a, R, self.contact_tol)
        half = g.band_half_length(frame)
        if math.isfinite(half):
            sel &= np.abs(p.z[near]) <= half
        if not sel.any():
            return None
        vphi = azimuthal_velocity(x[sel], y[sel], p.vx[near][sel], p.vy[near][sel], rho[sel])
        spin = p.spin[near][sel]
        return self.acc.frame_sums(
            np.zeros(int(sel.sum()), dtype=np.int64),
            velocity_ratio=vphi / wR,
            spin_ratio=spin * a[sel] / wR,
            spin_over_omega=spin / om,
            rho_over_R=rho[sel] / R,
        )

    def add_frame(self, index: int, sums: tuple) -> None:
        """Add frame ``index``'s :meth:`frame_sums` (frames in order)."""
        self.acc.add_sums(min(index * self.n_blocks // self.n_expected, self.n_blocks - 1), sums)

    def _conclude(self):
        res = self.results
        for name in self.acc.names:
            m, e = self.acc.result(name)
            res[name] = float(m[0])
            res[name + "_err"] = float(e[0])
        res.velocity_ratio_rigid = res.pop("rho_over_R")
        res.pop("rho_over_R_err")
        res.n_samples = int(self.acc.count.sum())
        res.n_blocks = self.acc.blocks_with_data()
        res.contact_rule = f"rho + a >= R - {self.contact_tol:g} a, in the axial band"


def mellmann_mu_w_crit(
    theta_deg: float, fill: float, eps_rad: float, omega_radps: float, diameter_m: float, g: float = 9.81
) -> float:
    """Mellmann's critical wall friction, eq. (5): ``2 sin³ε sin θ / (3π f (1 + Fr))``,
    ``Fr = ω² D / (2g)``. NaN if an input is undefined."""
    if not all(math.isfinite(x) for x in (theta_deg, fill, eps_rad)) or fill <= 0:
        return math.nan
    fr = physics.froude_number(omega_radps, diameter_m, g)
    return physics.mellmann_critical_wall_friction(eps_rad, math.radians(theta_deg), fill, fr)


REGIME_RULE = (
    "Fr = ω²D/(2g); wall slip s = 1 - velocity_ratio/velocity_ratio_rigid. In order: "
    "Fr >= 1 -> centrifuging; s > 0.5 and spin_over_omega < 2 -> sliding (the bed slides "
    "on the wall as a body, Mellmann's slipping/surging); s > 0.1 -> slipping (Third et "
    "al.'s regime: the wall layer lags the wall, typically spinning, spin_over_omega >= 2); "
    "Fr >= 0.1 -> cataracting; Fr >= 0.01 -> cascading; Fr < 1e-4 -> slumping; "
    "else rolling. Undefined wall data give 'unknown' unless Fr decides."
)


def wall_slip(velocity_ratio: float, velocity_ratio_rigid: float) -> float:
    """The wall slip of :data:`REGIME_RULE`, ``s = 1 - velocity_ratio/velocity_ratio_rigid``; NaN
    when either is undefined or the rigid ratio is not positive.

    Examples
    --------
    >>> round(wall_slip(0.485, 0.97), 12), wall_slip(0.5, 0.0)
    (0.5, nan)
    """
    if not (math.isfinite(velocity_ratio) and math.isfinite(velocity_ratio_rigid) and velocity_ratio_rigid > 0):
        return math.nan
    return 1.0 - velocity_ratio / velocity_ratio_rigid


def classify_regime(
    *, froude: float, velocity_ratio: float, velocity_ratio_rigid: float, spin_over_omega: float
) -> str:
    """Regime label by :data:`REGIME_RULE`."""
    if froude >= 1.0:
        return "centrifuging"
    slip = wall_slip(velocity_ratio, velocity_ratio_rigid)
    if not math.isfinite(slip):
        return "unknown"
    spinning = math.isfinite(spin_over_omega) and spin_over_omega >= 2.0
    if slip > 0.5 and not spinning:
        return "sliding"
    if slip > 0.1:
        return "slipping"
    if froude >= 0.1:
        return "cataracting"
    if froude >= 0.01:
        return "cascading"
    if froude < 1e-4:
        return "slumping"
    return "rolling"
