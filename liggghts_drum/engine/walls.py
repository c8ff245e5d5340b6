"""Wall geometry: the drum cylinder (smooth or faceted), flat end caps and lifter spheres.

Each function returns the touching (sphere, wall) contacts only: the sphere index, overlap,
unit normal pointing from the wall into the sphere and the wall's contact point. The drum turns
about +z through the origin; ``theta`` is its angle (0 at the end of settling).
"""

from __future__ import annotations

import math

import numpy as np


def near_wall(pos: np.ndarray, radius: np.ndarray, reach: float) -> np.ndarray:
    """Indices (ascending) of the spheres whose surface reaches beyond the circle of radius ``reach``."""
    return (np.hypot(pos[:, 0], pos[:, 1]) + radius > reach).nonzero()[0]


def cylinder_primitive(pos_t: np.ndarray, radius: np.ndarray, r_drum: float, candidates: np.ndarray | None = None):
    """Contacts with the smooth cylinder ``x^2 + y^2 = R^2`` (particles inside).

    ``pos_t`` are the sphere centres component-first, (3, N). ``candidates`` (ascending sphere
    indices) restricts the search to spheres known to be near the wall (default: all).

    Returns
    -------
    idx : (K,) sphere indices; delta : (K,) overlaps; n : (3, K) inward normals, component-first;
    rho : (K,) radial distance of the sphere centres (for the wall velocity)
    """
    if candidates is None:
        candidates = np.arange(pos_t.shape[1])
    xn, yn = pos_t[0, candidates], pos_t[1, candidates]
    rho = np.hypot(xn, yn)
    delta = rho + radius[candidates] - r_drum
    hit = (delta > 0.0).nonzero()[0]
    idx, rho_c = candidates[hit], rho[hit]
    n = np.zeros((3, len(idx)))
    n[0] = -xn[hit] / rho_c
    n[1] = -yn[hit] / rho_c
    return idx, delta[hit], n, rho_c


def polygon(vertex_radius: float, facets: int) -> tuple[float, float]:
    """Apothem and half facet length of a regular ``facets``-gon of vertex radius ``vertex_radius``."""
    half = math.pi / facets
    return vertex_radius * math.cos(half), vertex_radius * math.sin(half)


def cylinder_mesh(
    pos: np.ndarray,
    radius: np.ndarray,
    vertex_radius: float,
    facets: int,
    theta: float,
    candidates: np.ndarray | None = None,
):
    """Contacts with the faceted cylinder: vertex ``k`` at angle ``2 pi k / N + theta``.

    A sphere may touch the facet of its own angular sector and its two neighbours (in a concave
    corner it touches two at once). A contact counts only where the sphere centre projects onto
    the facet itself; edge contacts between these nearly coplanar facets are left out, as LIGGGHTS
    does for edges flatter than the mesh ``curvature``. ``candidates`` (ascending sphere indices)
    restricts the search to spheres known to be near the wall (default: all).

    Returns
    -------
    idx : (K,) sphere indices; slot : (K,) which of the sphere's 3 candidate facets (0..2);
    facet : (K,) facet ids; delta : (K,) overlaps;
    n : (K, 3) inward facet normals; point : (K, 3) contact points on the facets
    """
    apothem, half_len = polygon(vertex_radius, facets)
    step = 2.0 * math.pi / facets
    # Only spheres that can reach the inscribed circle need the facet search.
    if candidates is None:
        near = near_wall(pos, radius, apothem)
    else:
        near = candidates[near_wall(pos[candidates], radius[candidates], apothem)]
    if len(near) == 0:
        z = np.zeros(0, dtype=np.intp)
        return z, z, z, np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))
    p = pos[near]
    ang = np.arctan2(p[:, 1], p[:, 0]) - theta
    k = np.floor(ang / step).astype(np.intp)
    cand = (k[:, None] + np.arange(-1, 2)[None, :]) % facets  # (n, 3)
    mid = (cand + 0.5) * step + theta
    ux, uy = np.cos(mid), np.sin(mid)  # outward facet normals
    dist = apothem - (p[:, 0:1] * ux + p[:, 1:2] * uy)
    along = -p[:, 0:1] * uy + p[:, 1:2] * ux
    delta = radius[near][:, None] - dist
    hit = (delta > 0.0) & (np.abs(along) <= half_len)
    rows, cols = np.nonzero(hit)
    idx = near[rows]
    n = np.zeros((len(rows), 3))
    n[:, 0], n[:, 1] = -ux[rows, cols], -uy[rows, cols]
    d = dist[rows, cols]
    point = pos[idx] - d[:, None] * n
    return idx, cols, cand[rows, cols], delta[rows, cols], n, point


def end_caps(pos: np.ndarray, radius: np.ndarray, half_length: float):
    """Contacts with the flat end plates ``z = -L/2`` (normal +z) and ``z = +L/2`` (normal -z)."""
    lo = pos[:, 2] - radius + half_length
    hi = half_length - pos[:, 2] - radius
    i_lo, i_hi = (lo < 0.0).nonzero()[0], (hi < 0.0).nonzero()[0]
    idx = np.concatenate([i_lo, i_hi])
    delta = np.concatenate([-lo[i_lo], -hi[i_hi]])
    n = np.zeros((len(idx), 3))
    n[: len(i_lo), 2], n[len(i_lo) :, 2] = 1.0, -1.0
    return idx, delta, n


def rotate_z(points: np.ndarray, theta: float) -> np.ndarray:
    """Points turned by ``theta`` about +z."""
    c, s = math.cos(theta), math.sin(theta)
    out = points.copy()
    out[:, 0] = c * points[:, 0] - s * points[:, 1]
    out[:, 1] = s * points[:, 0] + c * points[:, 1]
    return out
