"""The two contact laws, evaluated for arrays of contacts at once.

Both are the damped linear spring of Third et al. (2010) eqs. (2)–(3) with a tangential spring
whose displacement history lives as long as the contact. They differ where the paper and LIGGGHTS
3.8 (``hooke/stiffness`` + ``tangential history``) differ; see docs/numpy-engine.md, "Contact
laws", for the list. Sign conventions: ``n`` points from the partner (sphere j or a wall) into
sphere i, ``v_rel`` is the velocity of i's contact point relative to the partner's, the force
returned acts on i.

Vectors of K contacts are stored component-first, shape ``(3, K)``: each component is one
contiguous row, so every operation is a contiguous pass and a per-contact scalar ``(K,)``
broadcasts against it without reshaping.
"""

from __future__ import annotations

import functools

import numpy as np

LAWS = ("paper", "liggghts")


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot products of the columns of (3, K) arrays: ``(K,)``."""
    return np.einsum("ij,ij->j", a, b)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of the columns of (3, K) arrays of equal shape (one contiguous row per component)."""
    out = np.empty(a.shape)
    np.multiply(a[1], b[2], out=out[0])
    out[0] -= a[2] * b[1]
    np.multiply(a[2], b[0], out=out[1])
    out[1] -= a[0] * b[2]
    np.multiply(a[0], b[1], out=out[2])
    out[2] -= a[1] * b[0]
    return out


@functools.lru_cache(maxsize=64)
def _row_starts(rows: int, cols: int) -> np.ndarray:
    """Flat index of each row's first element, ``(rows, 1)`` (read-only: it is shared)."""
    out = (cols * np.arange(rows))[:, None]
    out.flags.writeable = False
    return out


def put_columns(dst: np.ndarray, idx: np.ndarray, src) -> None:
    """``dst[:, idx] = src`` for a C-contiguous component-first ``dst``, as one 1-d fancy assignment
    on the flat array (2-3 times faster than numpy's 2-d fancy assignment)."""
    if not dst.flags.c_contiguous:
        raise ValueError("put_columns needs a C-contiguous destination")
    flat = (idx + _row_starts(len(dst), dst.shape[1])).ravel()
    dst.reshape(-1)[flat] = np.reshape(src, -1) if np.ndim(src) == 2 else src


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


def contact_forces(
    law: str,
    delta: np.ndarray,
    n: np.ndarray,
    v_rel: np.ndarray,
    xi: np.ndarray,
    kn: float,
    kt: float,
    mu: np.ndarray,
    cn: np.ndarray,
    ct: np.ndarray,
    dt: float,
    limit_force: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Normal + tangential force on sphere i for K touching contacts.

    Parameters
    ----------
    law : {'paper', 'liggghts'}
    delta : (K,) overlap, > 0
    n : (3, K) unit normal, partner → i
    v_rel : (3, K) contact-point velocity of i relative to the partner
    xi : (3, K) tangential displacement from the previous step (zero for a new contact); not modified
    kn, kt : pair stiffnesses
    mu, cn, ct : (K,) friction coefficient and normal/tangential dashpot coefficients
    dt : timestep (the history grows by ``v_t dt`` per call)
    limit_force : bool
        Clip attractive normal forces to zero (eq. 2's ``max``; LIGGGHTS ``limitForce on``).

    Returns
    -------
    force : (3, K) total force on i
    ft : (3, K) its tangential part (for torques)
    xi : (3, K) updated tangential displacement
    """
    vn = dot(v_rel, n)
    vt = v_rel - vn * n
    # vn < 0 while approaching: the dashpot pushes apart then.
    fn = kn * delta
    fn -= cn * vn
    if limit_force:
        np.maximum(fn, 0.0, out=fn)
    if law == "paper":
        # Carry the old displacement into the current tangent plane as a rotation (length kept),
        # then integrate delta_t = ∫ v_t dt.
        proj = xi - dot(xi, n) * n
        old, new = np.sqrt(dot(xi, xi)), np.sqrt(dot(proj, proj))
        xi = proj * (old / np.where(new > 0.0, new, 1.0)) + vt * dt
        ctv = ct * vt
        ft = -kt * xi - ctv
        # eq. (3): the whole spring-dashpot force is capped by mu times the elastic normal force.
        cap = mu * kn * delta
        ftm = np.sqrt(dot(ft, ft))
        slip = (ftm > cap).nonzero()[0]
        if len(slip):
            # While sliding, the spring holds what the capped force and the dashpot leave over.
            fs = ft.take(slip, axis=1) * (cap[slip] / ftm[slip])
            put_columns(ft, slip, fs)
            put_columns(xi, slip, -(fs + ctv.take(slip, axis=1)) / kt)
    elif law == "liggghts":
        # Integrate, then project onto the tangent plane (the length is not kept).
        xi = xi + vt * dt
        xi -= dot(xi, n) * n
        fsm = kt * np.sqrt(dot(xi, xi))
        # Coulomb compares the spring part alone with mu |Fn| (Fn includes the normal dashpot);
        # while sliding the tangential dashpot is dropped.
        cap = mu * np.abs(fn)
        spring = -kt * xi
        ft = spring - ct * vt
        slip = (fsm > cap).nonzero()[0]
        if len(slip):
            fs = spring.take(slip, axis=1) * (cap[slip] / fsm[slip])
            put_columns(ft, slip, fs)
            put_columns(xi, slip, -fs / kt)
    else:
        raise ValueError(f"unknown contact law {law!r}; allowed: {LAWS}")
    force = fn * n
    force += ft
    return force, ft, xi
