"""Multisphere bodies: the rows of a clump (sharing ``mol``) merged into one particle."""

from __future__ import annotations

import dataclasses

import numpy as np

from .frame import INT_COLUMNS, Frame


def collapse_bodies(frame: Frame) -> Frame:
    """Merge the rows of each multisphere body (rows sharing ``mol`` > 0) into one.

    Per body: mass-weighted centre (minimum image across periodic boundaries) and
    velocity, mass-weighted angular velocity (all rows of a rigid body carry the body's
    ω, so this is the body ω), the body mass, volume-equivalent radius. Rows with
    ``mol`` <= 0 (spheres) pass through. Without a ``mol`` column the frame is returned
    unchanged.

    LIGGGHTS writes the whole body's mass in ``mass`` on every row of a multisphere body
    (measured, docs/liggghts-3.8-multisphere-notes.md §4; the numpy engine does the same),
    so the rows of a body are weighted by sphere volume, ``radius``³ (uniform density), and
    the body's mass is that of one row, not their sum.

    Returns
    -------
    Frame
        A new frame with one row per particle; ``id`` of a body is its ``mol``.
    """
    if "mol" not in frame.columns:
        return frame
    mol = frame["mol"]
    is_body = mol > 0
    if not is_body.any():
        return frame
    n = len(mol)
    if "radius" in frame:
        m = frame["radius"].astype(float) ** 3
    elif "mass" in frame:
        m = frame["mass"].astype(float)
    else:
        m = np.ones(n)
    # group index: bodies first (by mol), then single spheres
    body_ids, inv = np.unique(mol[is_body], return_inverse=True)
    nb = len(body_ids)
    single = np.flatnonzero(~is_body)
    group = np.empty(n, dtype=np.int64)
    group[is_body] = inv
    group[single] = nb + np.arange(len(single))
    ng = nb + len(single)
    mg = np.bincount(group, weights=m, minlength=ng)
    msafe = np.where(mg > 0, mg, 1.0)

    def wmean(col):
        return np.bincount(group, weights=m * col, minlength=ng) / msafe

    out: dict[str, np.ndarray] = {}
    first = np.full(ng, n, dtype=np.int64)
    np.minimum.at(first, group, np.arange(n))
    for name, col in frame.columns.items():
        if name in ("x", "y", "z"):
            dim = "xyz".index(name)
            ref = col[first][group]
            d = col - ref
            if frame.periodic(dim):
                length = frame.box[dim, 1] - frame.box[dim, 0]
                d = d - length * np.round(d / length)
            out[name] = col[first] + wmean(d)
        elif name == "mass":
            out[name] = col[first]  # every row of a body holds the body's mass
        elif name == "radius":
            out[name] = np.cbrt(np.bincount(group, weights=col**3, minlength=ng))
        elif name == "id":
            ids = col[first].copy()
            ids[:nb] = body_ids
            out[name] = ids
        elif name in INT_COLUMNS:
            out[name] = col[first]
        else:
            out[name] = wmean(col)
    return dataclasses.replace(frame, columns=out)
