"""Detect a failed drum run from its dumps, for either engine.

The numpy engine checks itself while running (NaN, escape, overlap above 20 % of d, runaway kinetic
energy: :func:`liggghts_drum.engine.run`); LIGGGHTS' own checks (lost atoms, NaN thermo) catch only
part of that, so the same four tests are applied to every dump frame here. A run that fails is
reported with the reason instead of a profile.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from ..scene import Scene, derive

MAX_OVERLAP = 0.20


def frame_failure(frame, scene: Scene, n_expected: int) -> str | None:
    """Reason the state in ``frame`` is broken, or None."""
    d = derive(scene)
    x = np.column_stack([frame["x"], frame["y"], frame["z"]]).astype(float)
    v = np.column_stack([frame["vx"], frame["vy"], frame["vz"]]).astype(float)
    r = np.asarray(frame["radius"], float)
    step = frame.step
    if len(x) != n_expected:
        return f"{n_expected - len(x)} particles lost by step {step}"
    if not (np.isfinite(x).all() and np.isfinite(v).all()):
        return f"non-finite positions or velocities at step {step}"
    R = 0.5 * scene.drum.diameter_m
    rho = np.hypot(x[:, 0], x[:, 1])
    if rho.max() > R + 2 * r.max():
        return f"a sphere left the drum by step {step} (r = {rho.max():.4g} m)"
    # before the overlap test: a KD-tree over a blown-up z (1e300 m) fails with scipy's overflow error
    if scene.drum.end_caps != "periodic" and np.abs(x[:, 2]).max() > 0.5 * scene.drum.length_m + 2 * r.max():
        return f"a sphere went through an end cap by step {step} (z = {np.abs(x[:, 2]).max():.4g} m)"
    mass = np.asarray(frame["mass"], float) if "mass" in frame else r**3
    if "mol" in frame:  # body mass on each row: count each body once, with its centre velocity ~ rows
        mass = mass * (r**3 / _body_sum(np.asarray(frame["mol"]), r**3))
    ke = 0.5 * float((mass * (v**2).sum(axis=1)).sum())
    m_tot = float(mass.sum())
    g = scene.run.gravity_mps2
    limit = 100.0 * m_tot * (g * scene.drum.diameter_m + (d.omega_radps * R) ** 2)
    if not math.isfinite(ke) or ke > limit:
        return f"kinetic energy {ke:.3g} J above {limit:.3g} J at step {step}: energy is not bounded"
    worst = _max_overlap(x, r, scene, frame)
    if worst > MAX_OVERLAP:
        return f"overlap of {100 * worst:.0f} % of a diameter at step {step} (limit {100 * MAX_OVERLAP:.0f} %)"
    return None


def _body_sum(mol: np.ndarray, w: np.ndarray) -> np.ndarray:
    _, inv = np.unique(mol, return_inverse=True)
    return np.bincount(inv, weights=w)[inv]


def _max_overlap(x: np.ndarray, r: np.ndarray, scene: Scene, frame) -> float:
    """Largest sphere-sphere overlap as a fraction of the smaller diameter (clump partners excluded)."""
    periodic = scene.drum.end_caps == "periodic"
    big = 4.0 * scene.drum.diameter_m
    pos = x + np.array([0.5 * big, 0.5 * big, 0.5 * big])
    if periodic:
        L = scene.drum.length_m
        pos[:, 2] = np.mod(x[:, 2] + 0.5 * L, L)
        tree = cKDTree(np.clip(pos, 0, [big * (1 - 1e-12), big * (1 - 1e-12), L * (1 - 1e-12)]), boxsize=[big, big, L])
    else:
        tree = cKDTree(pos)
    pairs = tree.query_pairs(2.0 * float(r.max()), output_type="ndarray")
    if not len(pairs):
        return 0.0
    i, j = pairs[:, 0], pairs[:, 1]
    if "mol" in frame:
        mol = np.asarray(frame["mol"])
        keep = mol[i] != mol[j]
        i, j = i[keep], j[keep]
    dx = x[i] - x[j]
    if periodic:
        dx[:, 2] -= scene.drum.length_m * np.round(dx[:, 2] / scene.drum.length_m)
    delta = r[i] + r[j] - np.linalg.norm(dx, axis=1)
    return float(np.max(delta / (2.0 * np.minimum(r[i], r[j])), initial=0.0))


def run_failure(frames, scene: Scene, n_expected: int) -> str | None:
    """The first failure found in a run's frames, or None."""
    for f in frames:
        why = frame_failure(f, scene, n_expected)
        if why:
            return why
    return None
