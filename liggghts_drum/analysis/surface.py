"""Free surface: dynamic angle of repose θ, free-surface radius r_s, fill level f, ε.

Method for θ (per frame, then time-averaged over the steady frames)
-------------------------------------------------------------------
Only particles in the central axial band are used (end caps disturb the flow).

1. First guess from the bed's centroid ``c``: for a circular segment the centroid lies on
   the line A–B, so ``θ0 = atan2(c_x', -c_y')``.
2. With the current θ, project the particles onto the surface direction ``u = p·t`` and
   the inward normal ``r = p·n``. In the central 60 % of the chord, cut ``u`` into
   columns two mean diameters wide. In each column the free-surface height is the
   median ``r`` of its top layer: the ``m`` particles of smallest ``r``, with ``m`` the
   number that fill one monolayer of the column (``≈ 0.9 · width · band / d²``). The
   median makes a few saltating particles above the bed harmless.
3. Fit a straight line ``r = a + b u`` through the column heights; the surface is
   steeper than assumed by ``atan(b)``: ``θ ← θ + atan(b)``. Repeat until the change is
   below 0.01° (two or three rounds).

``r_s`` is the free-surface position along A–B from the time-averaged count profile:
the smallest ``r`` at which the count, smoothed over one particle diameter, reaches half
its bulk level (the median of the smoothed counts over slices holding at least a quarter
of the maximum). The fill level is that of the circular segment cut by the chord at
``r_s``: ``ε = arccos(r_s / R)``, ``f = (ε - sin ε cos ε) / π``.
"""
from __future__ import annotations

import math

import numpy as np

from .. import physics
from .base import AnalysisBase, Particles, surface_axes

__all__ = ["SurfaceAngle", "free_surface_angle", "surface_radius_from_counts",
           "fill_level_from_surface"]


def free_surface_angle(p: Particles, *, max_iter: int = 8,
                       tol_deg: float = 0.01) -> tuple[float, float]:
    """Dynamic angle of repose of one frame (see module docstring).

    Parameters
    ----------
    p : Particles
        Canonical-frame particles of the axial band (``x, y, z, radius, mass`` are used).

    Returns
    -------
    theta_rad, surface_r_m : float
        Angle of repose (rad) and the fitted surface's distance from the axis along
        A–B (NaN if the bed is too small to define a surface).
    """
    if len(p.x) < 10:
        return math.nan, math.nan
    cx, cy = np.average(p.x, weights=p.mass), np.average(p.y, weights=p.mass)
    theta = math.atan2(cx, -cy)
    d = 2.0 * float(np.mean(p.radius))
    zlen = float(np.ptp(p.z)) + d
    width = 2.0 * d
    m_top = max(1, int(round(0.9 * width * zlen / d ** 2)))
    a = math.nan
    for _ in range(max_iter):
        t, n = surface_axes(theta)
        u = p.x * t[0] + p.y * t[1]
        r = p.x * n[0] + p.y * n[1]
        half = 0.6 * 0.5 * (u.max() - u.min())
        mid = 0.5 * (u.max() + u.min())
        edges = np.arange(mid - half, mid + half + 1e-12, width)
        if len(edges) < 4:
            return theta, math.nan
        col = np.digitize(u, edges) - 1
        us, rs = [], []
        for k in range(len(edges) - 1):
            rk = r[col == k]
            if len(rk) < 3:
                continue
            top = np.partition(rk, min(m_top, len(rk)) - 1)[:min(m_top, len(rk))]
            us.append(0.5 * (edges[k] + edges[k + 1]))
            rs.append(float(np.median(top)))
        if len(us) < 3:
            return theta, math.nan
        b, a = np.polyfit(us, rs, 1)
        step = math.atan(b)
        theta += step
        if abs(math.degrees(step)) < tol_deg:
            break
    return theta, float(a)


class SurfaceAngle(AnalysisBase):
    """θ of every frame. Results: ``step``, ``theta_deg``, ``surface_r_m`` (arrays)."""

    def _prepare(self):
        self._steps, self._theta, self._rsurf = [], [], []

    def _single_frame(self, index, particles, frame):
        half = self.geometry.band_half_length(frame)
        p = particles
        if math.isfinite(half):
            p = particles.subset(np.abs(particles.z) <= half, names=("x", "y", "z", "radius", "mass"))
        th, a = free_surface_angle(p)
        self._steps.append(frame.step)
        self._theta.append(math.degrees(th))
        self._rsurf.append(a)

    def _conclude(self):
        self.results.step = np.asarray(self._steps, dtype=np.int64)
        self.results.theta_deg = np.asarray(self._theta, float)
        self.results.surface_r_m = np.asarray(self._rsurf, float)


def surface_radius_from_counts(r_m: np.ndarray, count: np.ndarray,
                               diameter_m: float) -> float:
    """Free-surface position ``r_s`` from a count profile (see module docstring).

    Parameters
    ----------
    r_m : ndarray
        Slice centres (ascending).
    count : ndarray
        Particles per slice (any normalisation).
    diameter_m : float
        Mean particle diameter (smoothing window).
    """
    count = np.asarray(count, float)
    if count.sum() <= 0:
        return math.nan
    dr = float(r_m[1] - r_m[0]) if len(r_m) > 1 else diameter_m
    # odd window: a centred average, so a step in the counts is not shifted by half a slice
    w = 2 * int(round(0.5 * diameter_m / dr)) + 1
    sm = np.convolve(count, np.ones(w) / w, mode="same")
    bulk = float(np.median(sm[sm >= 0.25 * sm.max()]))
    above = np.flatnonzero(sm >= 0.5 * bulk)
    k = int(above[0])
    if k == 0:
        return float(r_m[0])
    # linear interpolation between the slices that straddle the half level
    c0, c1 = sm[k - 1], sm[k]
    frac = (0.5 * bulk - c0) / (c1 - c0) if c1 != c0 else 0.0
    return float(r_m[k - 1] + frac * (r_m[k] - r_m[k - 1]))


def fill_level_from_surface(r_s_m: float, radius_m: float) -> tuple[float, float]:
    """``(f, ε_rad)`` of the circular segment below the chord at distance ``r_s`` from the axis."""
    if not math.isfinite(r_s_m):
        return math.nan, math.nan
    eps = math.acos(max(-1.0, min(1.0, r_s_m / radius_m)))
    return physics.segment_fill_fraction(eps), eps
