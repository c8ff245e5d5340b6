"""Nakagawa et al. (1997) velocity profile, the paper's eq. (1), fitted to a TVP.

``V(r) = V_m (1 - r/r0)² - Ω̂ r`` for ``r ≤ r0`` and ``-Ω̂ r`` beyond.

Fit range ``r_s ≤ r ≤ r_max`` (``r_max`` defaults to ``R - d``: the wall-contact layer,
where slip lives, is analysed separately). For a trial ``r0`` the model is linear in its
other parameters, so they follow by (weighted) linear least squares; with ``Ω̂`` fixed
to the drum speed (the paper's way) only ``V_m`` is fitted, and it depends only on the
points with ``r_s ≤ r ≤ r0`` exactly as in the paper. ``r0`` — which the paper set by
hand — is then chosen to minimise χ² (a grid over the range, refined by a bounded
scalar search): this is the profile likelihood in ``r0``.

Uncertainties: the covariance of all fitted parameters from the Jacobian at the optimum,
``(Jᵀ W J)⁻¹ · max(1, χ²_red)``, where the weights are ``1/err²`` of the block-averaged
errors (uniform weights and ``χ²_red`` scaling when errors are missing). The scaling
guards against correlated or under-estimated errors. ``r0_interval_m`` is the
profile-likelihood interval ``χ²(r0) ≤ χ²_min + max(1, χ²_red)``.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize_scalar

__all__ = ["nakagawa", "fit_nakagawa"]


def nakagawa(r, r0: float, vm: float, omega_hat: float) -> np.ndarray:
    """Eq. (1) evaluated at ``r`` (m); returns m/s, positive downslope."""
    r = np.asarray(r, float)
    g = np.where(r < r0, (1.0 - r / r0) ** 2, 0.0)
    return vm * g - omega_hat * r


def _linear(r, y, w, r0, omega_fixed):
    g = np.where(r < r0, (1.0 - r / r0) ** 2, 0.0)
    if omega_fixed is not None:
        yy = y + omega_fixed * r
        den = float(np.sum(w * g * g))
        vm = float(np.sum(w * g * yy) / den) if den > 0 else 0.0
        res = yy - vm * g
        return float(np.sum(w * res ** 2)), vm, omega_fixed
    A = np.column_stack([g, -r]) * np.sqrt(w)[:, None]
    coef, *_ = np.linalg.lstsq(A, y * np.sqrt(w), rcond=None)
    vm, om = float(coef[0]), float(coef[1])
    res = y - (vm * g - om * r)
    return float(np.sum(w * res ** 2)), vm, om


def fit_nakagawa(r_m, v_mps, err_mps=None, *, r_s_m: float, r_max_m: float,
                 omega_fixed_radps: float | None = None, n_grid: int = 200) -> dict:
    """Fit eq. (1) with ``Ω̂`` fixed (``omega_fixed_radps``) or free (None).

    Parameters
    ----------
    r_m, v_mps : array_like
        Profile (slice centres and mean tangential velocity).
    err_mps : array_like, optional
        Standard errors (weights ``1/err²``; floored at 20 % of their median so that a
        slice with a lucky tiny error cannot dominate).
    r_s_m, r_max_m : float
        Fit range.

    Returns
    -------
    dict
        ``r0_m, r0_err_m, r0_interval_m, vm_mps, vm_err_mps, omega_hat_radps,
        omega_hat_err_radps, chi2_red, n_points, r_range_m, omega_fixed``; values are
        NaN (and ``ok`` False) when there are too few points.
    """
    r = np.asarray(r_m, float)
    v = np.asarray(v_mps, float)
    e = np.full_like(v, np.nan) if err_mps is None else np.asarray(err_mps, float)
    sel = (r >= r_s_m) & (r <= r_max_m) & np.isfinite(v)
    r, v, e = r[sel], v[sel], e[sel]
    fixed = omega_fixed_radps is not None
    npar = 2 if fixed else 3
    out = {"omega_fixed": fixed, "n_points": int(len(r)),
           "r_range_m": [float(r_s_m), float(r_max_m)], "ok": False}
    nan_keys = ("r0_m", "r0_err_m", "vm_mps", "vm_err_mps", "omega_hat_radps",
                "omega_hat_err_radps", "chi2_red")
    if len(r) < npar + 2:
        out.update({k: math.nan for k in nan_keys}, r0_interval_m=[math.nan, math.nan])
        return out
    weighted = bool(np.all(np.isfinite(e) & (e > 0)))
    if weighted:
        e = np.maximum(e, 0.2 * np.median(e))
        w = 1.0 / e ** 2
    else:
        w = np.ones_like(v)
    lo = float(r.min()) + 1e-9
    hi = float(r.max()) + 0.5 * (r[1] - r[0] if len(r) > 1 else 0.0)

    def chi2(r0):
        return _linear(r, v, w, r0, omega_fixed_radps)[0]

    grid = np.linspace(lo + 0.02 * (hi - lo), hi, n_grid)
    vals = np.array([chi2(g) for g in grid])
    k = int(np.argmin(vals))
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, n_grid - 1)]
    opt = minimize_scalar(chi2, bounds=(a, b), method="bounded", options={"xatol": 1e-7})
    r0 = float(opt.x) if opt.fun <= vals[k] else float(grid[k])
    c2, vm, om = _linear(r, v, w, r0, omega_fixed_radps)
    dof = max(len(r) - npar, 1)
    chi2_red = c2 / dof
    scale = chi2_red if not weighted else max(1.0, chi2_red)
    # Jacobian columns: dV/dVm, dV/dr0 (, dV/dΩ̂)
    inside = r < r0
    g = np.where(inside, (1.0 - r / r0) ** 2, 0.0)
    dr0 = np.where(inside, 2.0 * vm * (1.0 - r / r0) * r / r0 ** 2, 0.0)
    cols = [g, dr0] + ([] if fixed else [-r])
    J = np.column_stack(cols)
    try:
        cov = np.linalg.inv(J.T @ (J * w[:, None])) * scale
        errs = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        errs = np.full(npar, np.nan)
    # profile-likelihood interval for r0
    level = c2 + scale
    ok_r0 = grid[vals <= level]
    interval = [float(min(ok_r0.min(), r0)), float(max(ok_r0.max(), r0))] if len(ok_r0) else [r0, r0]
    out.update(ok=True, r0_m=r0, r0_err_m=float(errs[1]), r0_interval_m=interval,
               vm_mps=vm, vm_err_mps=float(errs[0]), omega_hat_radps=float(om),
               omega_hat_err_radps=0.0 if fixed else float(errs[2]),
               chi2_red=float(chi2_red), weighted=weighted)
    return out
