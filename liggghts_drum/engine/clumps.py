"""Rigid two-sphere clumps: quaternions, rotation matrices and body properties.

Quaternions are ``(w, x, y, z)`` arrays of shape ``(N, 4)`` mapping body-frame vectors to the
world frame. A clump's body frame has its symmetry axis (big sphere → small sphere) along +x, so
the principal inertia is ``(I_axial, I_t, I_t)``.
"""

from __future__ import annotations

import numpy as np

from .. import physics


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` of ``(N, 4)`` quaternion arrays."""
    aw, ax, ay, az = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
    bw, bx, by, bz = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    return np.column_stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(N, 3, 3)`` of unit quaternions ``(N, 4)``."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    r = np.empty((len(q), 3, 3))
    r[:, 0, 0] = 1 - 2 * (y * y + z * z)
    r[:, 0, 1] = 2 * (x * y - w * z)
    r[:, 0, 2] = 2 * (x * z + w * y)
    r[:, 1, 0] = 2 * (x * y + w * z)
    r[:, 1, 1] = 1 - 2 * (x * x + z * z)
    r[:, 1, 2] = 2 * (y * z - w * x)
    r[:, 2, 0] = 2 * (x * z - w * y)
    r[:, 2, 1] = 2 * (y * z + w * x)
    r[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def quat_from_rotvec(phi: np.ndarray) -> np.ndarray:
    """Unit quaternions of rotation vectors ``phi`` (N, 3): angle ``|phi|`` about ``phi/|phi|``."""
    angle = np.linalg.norm(phi, axis=1)
    half = 0.5 * angle
    # sin(x/2)/x -> 1/2 as x -> 0; the series keeps full precision for tiny steps.
    small = angle < 1e-8
    s = np.where(small, 0.5 - angle * angle / 48.0, np.sin(half) / np.where(small, 1.0, angle))
    return np.column_stack([np.cos(half), s[:, None] * phi])


def rotate(q: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Turn orientations ``q`` by the world-frame rotation vectors ``phi``; renormalised."""
    out = quat_multiply(quat_from_rotvec(phi), q)
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def quat_from_axis(axis: np.ndarray) -> np.ndarray:
    """Quaternions turning body +x onto the unit vectors ``axis`` (N, 3) by the shortest arc."""
    a = np.asarray(axis, dtype=float)
    q = np.column_stack([1.0 + a[:, 0], np.zeros(len(a)), -a[:, 2], a[:, 1]])
    anti = q[:, 0] < 1e-12  # axis = -x: any half-turn about an axis normal to x
    q[anti] = [0.0, 0.0, 0.0, 1.0]
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def world_omega(q: np.ndarray, angmom: np.ndarray, inertia: np.ndarray) -> np.ndarray:
    """Angular velocity ``R I^-1 R^T L`` from world angular momentum and principal inertia (N, 3)."""
    r = quat_to_matrix(q)
    body = np.einsum("nji,nj->ni", r, angmom) / inertia
    return np.einsum("nij,nj->ni", r, body)


def clump_bodies(d_p: float, d_b: float, density: float, scale: np.ndarray) -> dict:
    """Per-body mass, principal inertia and body-frame sphere offsets for scaled clumps.

    A clump of size factor ``s`` has mass ``s^3 m``, inertia ``s^5 I`` and offsets ``s x``.
    """
    props = physics.clump_properties(d_p, d_b, density)
    s = np.asarray(scale, dtype=float)
    offsets = np.zeros((2 * len(s), 3))
    offsets[0::2, 0] = props["offsets_m"][0] * s
    offsets[1::2, 0] = props["offsets_m"][1] * s
    return {
        "mass": props["mass_kg"] * s**3,
        "inertia": np.outer(s**5, props["inertia_kgm2"]),
        "offsets": offsets,
    }
