"""The two contact laws, evaluated for arrays of contacts at once.

Both are the damped linear spring of Third et al. (2010) eqs. (2)–(3) with a tangential spring
whose displacement history lives as long as the contact. They differ where the paper and LIGGGHTS
3.8 (``hooke/stiffness`` + ``tangential history``) differ; see docs/numpy-engine.md, "Contact
laws", for the list. Sign conventions: ``n`` points from the partner (sphere j or a wall) into
sphere i, ``v_rel`` is the velocity of i's contact point relative to the partner's, the force
returned acts on i.
"""

from __future__ import annotations

import numpy as np

LAWS = ("paper", "liggghts")


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (K, 3) arrays."""
    return np.einsum("ij,ij->i", a, b)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (K, 3) arrays (faster than ``np.cross`` for small K)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def damping(law: str, m_eff: np.ndarray, k: float, eta: float, gamma: float) -> np.ndarray:
    """Dashpot coefficient (N s/m) of each contact.

    ``paper``: ``2 eta sqrt(m_ij k_ij)`` with the pair's own effective mass, so every pair has
    damping ratio ``eta``. ``liggghts``: ``gamma * m_ij`` with one ``gamma`` per type pair (fixed
    for the nominal pair), so the damping ratio scales as ``sqrt(m_ij / m_nominal)``.
    """
    if law == "paper":
        return 2.0 * eta * np.sqrt(m_eff * k)
    if law == "liggghts":
        return gamma * m_eff
    raise ValueError(f"unknown contact law {law!r}; allowed: {LAWS}")


def contact_forces(law: str, delta: np.ndarray, n: np.ndarray, v_rel: np.ndarray, xi: np.ndarray,
                   kn: float, kt: float, mu: np.ndarray, cn: np.ndarray, ct: np.ndarray, dt: float,
                   limit_force: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Normal + tangential force on sphere i for K touching contacts.

    Parameters
    ----------
    law : {'paper', 'liggghts'}
    delta : (K,) overlap, > 0
    n : (K, 3) unit normal, partner → i
    v_rel : (K, 3) contact-point velocity of i relative to the partner
    xi : (K, 3) tangential displacement from the previous step (zero for a new contact)
    kn, kt : pair stiffnesses
    mu, cn, ct : (K,) friction coefficient and normal/tangential dashpot coefficients
    dt : timestep (the history grows by ``v_t dt`` per call)
    limit_force : bool
        Clip attractive normal forces to zero (eq. 2's ``max``; LIGGGHTS ``limitForce on``).

    Returns
    -------
    force : (K, 3) total force on i
    ft : (K, 3) its tangential part (for torques)
    xi : (K, 3) updated tangential displacement
    """
    vn = dot(v_rel, n)
    vt = v_rel - vn[:, None] * n
    # vn < 0 while approaching: the dashpot pushes apart then.
    fn = kn * delta - cn * vn
    if limit_force:
        fn = np.maximum(fn, 0.0)
    if law == "paper":
        # Carry the old displacement into the current tangent plane as a rotation (length kept),
        # then integrate delta_t = ∫ v_t dt.
        proj = xi - dot(xi, n)[:, None] * n
        old, new = np.sqrt(dot(xi, xi)), np.sqrt(dot(proj, proj))
        xi = proj * (old / np.where(new > 0.0, new, 1.0))[:, None] + vt * dt
        ft = -kt * xi - ct[:, None] * vt
        # eq. (3): the whole spring-dashpot force is capped by mu times the elastic normal force.
        cap = mu * kn * delta
        ftm = np.sqrt(dot(ft, ft))
        slip = ftm > cap
        ratio = np.where(slip, cap / np.where(slip, ftm, 1.0), 1.0)
        ft = ft * ratio[:, None]
        # While sliding, the spring holds what the capped force and the dashpot leave over.
        xi = np.where(slip[:, None], -(ft + ct[:, None] * vt) / kt, xi)
    elif law == "liggghts":
        # Integrate, then project onto the tangent plane (the length is not kept).
        xi = xi + vt * dt
        xi = xi - dot(xi, n)[:, None] * n
        fsm = kt * np.sqrt(dot(xi, xi))
        # Coulomb compares the spring part alone with mu |Fn| (Fn includes the normal dashpot);
        # while sliding the tangential dashpot is dropped.
        cap = mu * np.abs(fn)
        slip = fsm > cap
        ratio = np.where(slip, cap / np.where(slip, fsm, 1.0), 1.0)
        ft = np.where(slip[:, None], -kt * xi * ratio[:, None], -kt * xi - ct[:, None] * vt)
        xi = np.where(slip[:, None], -ft / kt, xi)
    else:
        raise ValueError(f"unknown contact law {law!r}; allowed: {LAWS}")
    return fn[:, None] * n + ft, ft, xi
