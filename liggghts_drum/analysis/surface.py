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

Other definitions of θ, reported side by side (``THETA_DEFINITIONS``)
-------------------------------------------------------------------
The step above, over the central 60 % of the chord, is the default
(``surface_fit_central60``, the summary's ``angle_of_repose_deg``). To tell definition
effects from physics, every frame also gives:

* ``surface_fit_full_chord``: the same iterated column fit over the whole extent of the
  bed along the surface (columns near the walls included);
* ``end_chord``: the tilt of the chord through the two points where the free surface
  meets the wall. The wall layer is the particles within half a diameter of the largest
  centre radius; their angular positions ``ψ = atan2(x', -y')`` (from the downward
  vertical, positive towards the lifted side) span the wetted arc. Each end is the
  median ``ψ`` of the ``m`` outermost wall-layer particles (``m ≈ 0.9 · band / d``: one
  monolayer over one diameter of arc; a median, so a few strays do not move it). A chord
  between wall points at ``ψ_lo, ψ_hi`` is tilted by ``(ψ_lo + ψ_hi) / 2``;
* ``centroid``: the direction of the bed's centre of mass from the axis, measured from
  the downward vertical (``atan2(c_x', -c_y')``, the fit's first guess). For a circular
  segment under a flat surface it equals the surface tilt.

For a flat surface all four agree. For a curved surface they weigh the shape
differently. Take an S-shaped (sigmoid) surface: steepest in the middle, flatter towards
both walls. The two line fits give the mean slope over their ranges, so the full chord
reads flatter than the central 60 %. The end chord joins the flattest parts: flattest
of the three. The centroid moves towards the lower end (the surface is raised there and
lowered at the upper end), so it reads below the mid-chord tilt. For a surface steeper
at the ends than in the middle, everything reverses. ``tests/unit/test_theta_definitions.py``
checks both cases.

``r_s`` is the free-surface position along A–B from the time-averaged count profile:
the smallest ``r`` at which the count, smoothed over one particle diameter, reaches half
its bulk level (the median of the smoothed counts over slices holding at least a quarter
of the maximum). The fill level is that of the circular segment cut by the chord at
``r_s``: ``ε = arccos(r_s / R)``, ``f = (ε - sin ε cos ε) / π``.

Solid fraction (:func:`passive_solid_fraction`): a fill level from the particle volume,
``Σ V_p / (φ · π R² L)``, needs the packing fraction ``φ`` of the bed. So the pipeline
measures ``φ`` where the bed is passive: particle volume per volume in the slices along
A–B in the deeper half of the bed (``r_s + (R - r_s)/2 ≤ r ≤ R - 3 d``; the last three
layers are left out because the wall orders the packing there). It then reports the fill
level that this ``φ`` gives beside the one from the surface.
"""

from __future__ import annotations

import math

import numpy as np

from .. import physics
from .base import AnalysisBase, Particles, block_mean_error, surface_axes

__all__ = [
    "SurfaceAngle",
    "free_surface_angle",
    "theta_definitions",
    "surface_end_angles",
    "surface_radius_from_counts",
    "fill_level_from_surface",
    "passive_solid_fraction",
    "THETA_DEFINITIONS",
    "FILL_DEFINITIONS",
]

#: name -> one-line description; ``theta_definitions.<name>_deg`` in the summary.
THETA_DEFINITIONS = {
    "surface_fit_central60": "line fit to the top-layer median heights in columns across the central "
    "60 % of the chord, iterated (the default, angle_of_repose_deg)",
    "surface_fit_full_chord": "the same iterated column fit over the whole chord, columns at the walls included",
    "end_chord": "tilt of the chord between the two ends of the wetted wall arc (median angular "
    "position of the outermost wall-layer particles at each end)",
    "centroid": "direction of the bed's centre of mass from the drum axis, from the downward "
    "vertical (equals the tilt for a flat surface over a circular segment)",
}

#: name -> one-line description; ``fill_level_definitions.<name>`` in the summary.
FILL_DEFINITIONS = {
    "from_surface": "circular segment below the chord at r_s (r_s from the count profile): "
    "f = (eps - sin eps cos eps)/pi, eps = arccos(r_s/R) (the summary's fill_level)",
    "solids_volume_fraction": "particle volume in the band over the drum volume in the band "
    "(= fill level x packing fraction; needs no packing)",
    "passive_solid_fraction": "particle volume per volume in the A-B slices of the deeper half "
    "of the bed, r_s + (R - r_s)/2 <= r <= R - 3 d (measured packing)",
    "from_particle_volume": "solids_volume_fraction / passive_solid_fraction: the fill level if "
    "the whole bed were packed as its passive region",
}


def free_surface_angle(
    p: Particles,
    *,
    max_iter: int = 8,
    tol_deg: float = 0.01,
    chord_fraction: float = 0.6,
    theta0_rad: float | None = None,
    r_cut: list | None = None,
    shape: tuple[float, float] | None = None,
) -> tuple[float, float]:
    """Dynamic angle of repose of one frame (see module docstring).

    Parameters
    ----------
    p : Particles
        Canonical-frame particles of the axial band (``x, y, z, radius, mass`` are used).
    chord_fraction : float
        Part of the bed's extent along the surface that the column fit uses, centred
        (0.6: the default definition; 1.0: the full chord).
    theta0_rad : float, optional
        Starting angle (default: the centroid direction).
    r_cut : list, optional
        A one-item list shared by the fits of one frame: the depth ``r`` below which every
        column's top layer lay in the last round, plus a margin (:func:`_dense_tops`). It
        only saves time; the result is the same with or without it.
    shape : tuple of float, optional
        :func:`_band_shape` of ``p`` if already computed (then ``p.z`` is not read).

    Returns
    -------
    theta_rad, surface_r_m : float
        Angle of repose (rad) and the fitted surface's distance from the axis along
        A–B (NaN if the bed is too small to define a surface).
    """
    if len(p.x) < 10:
        return math.nan, math.nan
    if theta0_rad is None:
        theta = centroid_angle(p)
    else:
        theta = float(theta0_rad)
    d, zlen = _band_shape(p) if shape is None else shape
    width = 2.0 * d
    m_top = max(1, int(round(0.9 * width * zlen / d**2)))
    a = math.nan
    for _ in range(max_iter):
        t, n = surface_axes(theta)
        u = p.x * t[0] + p.y * t[1]
        r = p.x * n[0] + p.y * n[1]
        u_max, u_min = float(u.max()), float(u.min())
        half = chord_fraction * 0.5 * (u_max - u_min)
        mid = 0.5 * (u_max + u_min)
        edges = np.arange(mid - half, mid + half + 1e-12, width)
        if len(edges) < 4:
            return theta, math.nan
        if r_cut is not None and r_cut[0] is not None:
            us, rs, deepest = _dense_tops(u, r, edges, m_top, r_cut[0])
        else:
            us, rs = [], []
            deepest = -math.inf
            for k, rk in _columns(u, r, edges):
                if len(rk) < 3:
                    continue
                m = min(m_top, len(rk))
                top = np.partition(rk, m - 1)[:m]
                deepest = max(deepest, float(top.max()))
                us.append(0.5 * (edges[k] + edges[k + 1]))
                rs.append(_median(top))
        if r_cut is not None and math.isfinite(deepest):
            r_cut[0] = deepest + 0.5 * width  # one diameter: the next round's line moves far less
        if len(us) < 3:
            return theta, math.nan
        b, a = _line_fit(us, rs)
        step = math.atan(b)
        theta += step
        if abs(math.degrees(step)) < tol_deg:
            break
    return theta, float(a)


def _column_index(u: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """``np.digitize(u, edges) - 1`` for evenly spaced ``edges``, by arithmetic.

    The floor of ``(u - edges[0]) / spacing`` can be one off where ``u`` sits on an edge
    (rounding), so it is corrected against ``edges`` itself: the result is exactly the
    number of edges ``<= u`` minus one (digitize costs a binary search per particle, ~20x more).
    """
    ne = len(edges)
    k = np.floor((u - edges[0]) / (edges[1] - edges[0]))
    np.maximum(k, -1, out=k)  # np.clip's value, without its ~15 us of wrapping
    k = np.minimum(k, ne - 1, out=k).astype(np.intp)
    k -= (k >= 0) & (u < edges[np.maximum(k, 0)])
    k += (k + 1 < ne) & (u >= edges[np.minimum(k + 1, ne - 1)])
    return k


def _column_index_inside(u: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """:func:`_column_index` for ``edges[0] <= u < edges[-1]`` (every value inside a column):
    the same corrected estimate without the clipping to -1 and ``len(edges) - 1``. ``u - edges[0]``
    is then >= 0, so truncation is the floor; an estimate one over the last column is clipped to
    it, which the corrections would have given."""
    ncol = len(edges) - 1
    k = ((u - edges[0]) / (edges[1] - edges[0])).astype(np.intp)
    np.minimum(k, ncol - 1, out=k)
    k -= u < edges[k]
    k += u >= edges[k + 1]
    return k


def _band_shape(p) -> tuple[float, float]:
    """``(d, zlen)``: mean particle diameter and the band's extent along the axis plus ``d``
    (the column fits' monolayer count and the end-chord's wall-layer count use both)."""
    d = 2.0 * float(np.mean(p.radius))
    return d, float(np.ptp(p.z)) + d


def _columns(u: np.ndarray, r: np.ndarray, edges: np.ndarray):
    """``(k, r of the particles in column k)`` for the columns between ``edges``.

    One stable counting sort by column (int16 keys sort by radix) instead of a mask per
    column; each column gets the same values as ``r[col == k]``, in the same order.
    """
    ncol = len(edges) - 1
    col = _column_index(u, edges)
    key = (np.clip(col, -1, ncol, out=col) + 1).astype(np.int16)  # 0 and ncol + 1: outside
    order = np.argsort(key, kind="stable")
    counts = np.bincount(key, minlength=ncol + 2)
    ends = np.cumsum(counts)
    rs = r[order]
    for k in range(ncol):
        yield k, rs[ends[k] : ends[k + 1]]


def _dense_tops(u: np.ndarray, r: np.ndarray, edges: np.ndarray, m_top: int, r_cut: float):
    """``(column centres, top-layer medians, deepest top-layer r)`` of the columns with at
    least 3 particles, in column order, grouping only the particles with ``r <= r_cut``.

    A column with at least ``max(m_top, 3)`` of them has its top layer (its ``m_top``
    smallest ``r``) among them (every smaller ``r`` of the column is there); sorting them by
    (column, r) puts it
    first in the column's run, and its median is read off at the run's middle, all columns
    at once: the same values as ``np.partition`` and :func:`_median` in the loop. The other
    columns (sparse ones at the walls) are taken whole, one by one.
    """
    ncol = len(edges) - 1
    # the depth test first (a tenth of the band passes it), then the chord on those: the same
    # particles in the same order as one combined mask, for a third of the work
    near = np.flatnonzero(r <= r_cut)
    un = u[near]
    inside = (un >= edges[0]) & (un < edges[-1])
    col = _column_index_inside(un[inside], edges)
    rc = r[near[inside]]
    counts = np.bincount(col, minlength=ncol)
    m = m_top
    # sorted by (column, r): by r, then a stable radix sort by column (~3x cheaper than lexsort)
    by_r = np.argsort(rc)
    rs = rc[by_r][np.argsort(col[by_r].astype(np.int16), kind="stable")]
    starts = np.cumsum(counts) - counts
    dense = counts >= max(m, 3)
    med = np.full(ncol, np.nan)
    deep = np.full(ncol, -np.inf)
    s0 = starts[dense]
    h = m // 2
    med[dense] = rs[s0 + h] if m % 2 else (rs[s0 + h - 1] + rs[s0 + h]) / 2.0
    deep[dense] = rs[s0 + m - 1]
    use = dense.copy()
    sparse = np.flatnonzero(~dense)
    if len(sparse):
        col_all = _column_index(u, edges)
        for k in sparse:
            rk = r[col_all == k]
            if len(rk) < 3:
                continue
            mk = min(m, len(rk))
            top = np.partition(rk, mk - 1)[:mk]
            med[k], deep[k], use[k] = _median(top), top.max(), True
    centres = 0.5 * (edges[:-1] + edges[1:])
    return centres[use], med[use], float(deep[use].max()) if use.any() else -math.inf


def _line_fit(x, y) -> tuple[float, float]:
    """``np.polyfit(x, y, 1)`` (slope, intercept) without its checks and wrappers: the same
    scaled Vandermonde matrix and the same ``lstsq`` call, so the same numbers."""
    x = np.asarray(x, dtype=float)
    lhs = np.empty((len(x), 2))
    lhs[:, 0], lhs[:, 1] = x, 1.0
    scale = np.sqrt((lhs * lhs).sum(axis=0))
    lhs /= scale
    c = np.linalg.lstsq(lhs, np.asarray(y, dtype=float), len(x) * np.finfo(float).eps)[0] / scale
    return c[0], c[1]


def _median(v: np.ndarray) -> float:
    """``float(np.median(v))`` for a small array, without its per-call overhead (same value)."""
    s = np.sort(v)
    h = len(s) // 2
    return float(s[h]) if len(s) % 2 else float((s[h - 1] + s[h]) / 2.0)


def centroid_angle(p: Particles) -> float:
    """Direction (rad) of the mass centre from the axis, from the downward vertical."""
    # np.average(v, weights=m) is (v * m).sum() / m.sum(): the weights summed once for both
    m = p.mass
    total = m.sum()
    if total == 0.0:
        raise ZeroDivisionError("Weights sum to zero, can't be normalized")
    return math.atan2(float((p.x * m).sum() / total), float(-((p.y * m).sum() / total)))


def surface_end_angles(
    p: Particles, *, centre_rad: float | None = None, shape: tuple[float, float] | None = None
) -> tuple[float, float]:
    """Angular positions ``(ψ_lo, ψ_hi)`` (rad, from the downward vertical) of the two
    points where the free surface meets the wall (see the module docstring).

    Parameters
    ----------
    p : Particles
        Canonical-frame band particles (``x, y, z, radius``).
    centre_rad : float, optional
        A direction inside the wetted arc (default: the centroid direction); angles are
        unwrapped around it.
    shape : tuple of float, optional
        :func:`_band_shape` of ``p`` if already computed (then ``p.z`` is not read).
    """
    if len(p.x) < 10:
        return math.nan, math.nan
    c = centroid_angle(p) if centre_rad is None else float(centre_rad)
    d, zlen = _band_shape(p) if shape is None else shape
    # hypot only where it can be within d/2 of the largest: x² + y² bounds it to ~1e-16
    r2 = p.x * p.x + p.y * p.y
    lo = (math.sqrt(float(r2.max())) * (1.0 - 1e-9) - 0.5 * d) / (1.0 + 1e-9)
    near = np.flatnonzero(r2 >= lo * lo) if lo > 0 else np.arange(len(r2))
    x, y = p.x[near], p.y[near]
    rho = np.hypot(x, y)
    wall = rho >= float(rho.max()) - 0.5 * d
    psi = np.arctan2(x[wall], -y[wall]) - c
    psi = (psi + math.pi) % (2.0 * math.pi) - math.pi + c
    m = max(1, int(round(0.9 * zlen / d)))
    if len(psi) < 2 * m:
        return math.nan, math.nan
    lo = np.partition(psi, m - 1)[:m]
    hi = np.partition(psi, len(psi) - m)[len(psi) - m :]
    return _median(lo), _median(hi)


def theta_definitions(
    p: Particles,
    *,
    theta_default_rad: float | None = None,
    r_cut: list | None = None,
    centroid_rad: float | None = None,
    shape: tuple[float, float] | None = None,
) -> dict:
    """θ (rad) of one frame by every definition of ``THETA_DEFINITIONS``.

    Parameters
    ----------
    p : Particles
        Canonical-frame band particles (``x, y, z, radius, mass``).
    theta_default_rad : float, optional
        The default definition's value if already computed (saves one fit).
    r_cut : list, optional
        Shared with :func:`free_surface_angle` (saves time, same result).
    centroid_rad : float, optional
        :func:`centroid_angle` of ``p`` if already computed.
    shape : tuple of float, optional
        :func:`_band_shape` of ``p`` if already computed (then ``p.z`` is not read).

    Returns
    -------
    dict
        ``{name: theta_rad}`` (NaN where the bed is too small).
    """
    if len(p.x) < 10:
        return {k: math.nan for k in THETA_DEFINITIONS}
    c = centroid_angle(p) if centroid_rad is None else float(centroid_rad)
    if shape is None:
        shape = _band_shape(p)
    if theta_default_rad is None:
        th = free_surface_angle(p, r_cut=r_cut, shape=shape)[0]
    else:
        th = float(theta_default_rad)
    # start from the default: the full-chord fit then converges in a round or two
    start = th if math.isfinite(th) else c
    full = free_surface_angle(p, chord_fraction=1.0, theta0_rad=start, r_cut=r_cut, shape=shape)[0]
    lo, hi = surface_end_angles(p, centre_rad=c, shape=shape)
    return {"surface_fit_central60": th, "surface_fit_full_chord": full, "end_chord": 0.5 * (lo + hi), "centroid": c}


class SurfaceAngle(AnalysisBase):
    """θ of every frame.

    Results (arrays over frames): ``step``, ``theta_deg`` (the default definition),
    ``surface_r_m``, ``theta_<name>_deg`` for every name of ``THETA_DEFINITIONS``, and
    for the band particles ``band_volume_m3`` (Σ particle volume), ``band_count`` and
    ``band_length_m`` (the band, or the box length along the axis for the whole drum).
    """

    def _prepare(self):
        self._steps, self._theta, self._rsurf = [], [], []
        self._defs = {k: [] for k in THETA_DEFINITIONS}
        self._vol, self._cnt, self._len = [], [], []
        self._r_cut = [None]

    def _single_frame(self, index, particles, frame):
        half = self.geometry.band_half_length(frame)
        p = particles
        if math.isfinite(half):
            inband = np.abs(particles.z) <= half
            # z only for the band's extent: max and min over the mask are exact, so no copy of z
            p = particles.subset(np.flatnonzero(inband), names=("x", "y", "radius", "mass"))
            length = 2.0 * half
            shape = None
            if len(p.x) >= 10:
                d = 2.0 * float(np.mean(p.radius))
                zr = float(np.max(particles.z, where=inband, initial=-math.inf)) - float(
                    np.min(particles.z, where=inband, initial=math.inf)
                )
                shape = (d, zr + d)  # == _band_shape(p): ptp is max - min
        else:
            k = self.geometry.axis_index()
            length = float(frame.box[k, 1] - frame.box[k, 0])
            shape = _band_shape(p) if len(p.x) >= 10 else None
        # shared by this frame's fits and seeded by the last frame's: saves time, same result
        r_cut = self._r_cut
        c = centroid_angle(p) if len(p.x) >= 10 else None  # the fit's first guess: computed once
        th, a = free_surface_angle(p, r_cut=r_cut, theta0_rad=c, shape=shape)
        for k, v in theta_definitions(p, theta_default_rad=th, r_cut=r_cut, centroid_rad=c, shape=shape).items():
            self._defs[k].append(math.degrees(v))
        self._steps.append(frame.step)
        self._theta.append(math.degrees(th))
        self._rsurf.append(a)
        self._vol.append(float(np.sum(4.0 / 3.0 * math.pi * p.radius**3)))
        self._cnt.append(len(p.x))
        self._len.append(length)

    def _conclude(self):
        self.results.step = np.asarray(self._steps, dtype=np.int64)
        self.results.theta_deg = np.asarray(self._theta, float)
        self.results.surface_r_m = np.asarray(self._rsurf, float)
        for k, v in self._defs.items():
            self.results[f"theta_{k}_deg"] = np.asarray(v, float)
        self.results.band_volume_m3 = np.asarray(self._vol, float)
        self.results.band_count = np.asarray(self._cnt, np.int64)
        self.results.band_length_m = np.asarray(self._len, float)


def surface_radius_from_counts(r_m: np.ndarray, count: np.ndarray, diameter_m: float) -> float:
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


def passive_solid_fraction(
    r_m: np.ndarray,
    count_blocks: np.ndarray,
    frames_blocks: np.ndarray,
    *,
    r_s_m: float,
    radius_m: float,
    diameter_m: float,
    particle_volume_m3: float,
    slice_m: float,
    slab_width_m: float,
    band_length_m: float,
) -> dict:
    """Solid fraction of the passive bed from the TVP slice counts (see module docstring).

    Parameters
    ----------
    r_m : ndarray
        Slice centres along A–B.
    count_blocks : ndarray, shape (n_blocks, n_slices)
        Particle centres counted per block and slice (summed over the block's frames).
    frames_blocks : ndarray, shape (n_blocks,)
        Frames per block.
    r_s_m, radius_m, diameter_m : float
        Free-surface radius, drum radius, mean particle diameter.
    particle_volume_m3 : float
        Mean particle volume (centres counted × mean volume = solid volume, on average).
    slice_m, slab_width_m, band_length_m : float
        Slice thickness, full slab width around A–B (2 × half-width) and band length.

    Returns
    -------
    dict
        ``value, err`` (block-averaged standard error), ``r_range_m``, ``n_slices``;
        NaN when the range is narrower than two particle diameters (a shallow bed), with the
        ``reason`` (absent when the value is defined).
    """
    lo = r_s_m + 0.5 * (radius_m - r_s_m)
    hi = radius_m - 3.0 * diameter_m
    out = {"r_range_m": [float(lo), float(hi)], "n_slices": 0, "value": math.nan, "err": math.nan}
    # centres layer at the wall: a range under ~2 d samples one layer's peak or trough (a 1 mm range in
    # an 8,000-sphere bed read a solid fraction of 2.2, a 4 mm range in slipping beds 0.80 and 0.86)
    if not (math.isfinite(lo) and math.isfinite(hi) and hi - lo >= 2.0 * diameter_m):
        width = hi - lo if math.isfinite(lo) and math.isfinite(hi) else math.nan
        out["reason"] = (
            f"the passive range r_s + (R - r_s)/2 <= r <= R - 3 d is {width * 1e3:.2g} mm wide, under two "
            "particle diameters: it samples the wall's layering, not a bulk packing (a shallow or slipping bed)"
        )
        return out
    sel = (np.asarray(r_m) >= lo) & (np.asarray(r_m) <= hi)
    out["n_slices"] = int(sel.sum())
    frames_blocks = np.asarray(frames_blocks, float)
    if not sel.any() or frames_blocks.sum() <= 0:
        return out
    per_block = np.asarray(count_blocks, float)[:, sel].sum(axis=1)
    keep = frames_blocks > 0
    mean, err, _ = block_mean_error(per_block[keep, None], frames_blocks[keep, None])
    volume = sel.sum() * slice_m * slab_width_m * band_length_m
    scale = particle_volume_m3 / volume
    out.update(value=float(mean[0]) * scale, err=float(err[0]) * scale)
    return out
