"""Nakagawa et al. (1997) velocity profile, the paper's eq. (1), fitted to a TVP.

``V(r) = V_m (1 - r/r0)² - Ω̂ r`` for ``r ≤ r0`` and ``-Ω̂ r`` beyond.

Fit range ``r_s ≤ r ≤ r_max`` (``r_max`` defaults to ``R - d``: the wall-contact layer,
where slip lives, is analyzed separately). For a trial ``r0`` the model is linear in its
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

The paper's own procedure (Fig. 4: ``r0 = 29 mm`` set by hand, ``Ω̂`` = drum speed, only
``V_m`` fitted over ``7.5 mm ≤ r ≤ r0``) is :func:`fit_nakagawa_paper`; it decides the
paper's ``V_m = 0.302 m/s`` claim. :func:`paper_procedure_from_profile` applies the same
function to a saved ``profile.csv`` (old runs whose dumps are gone).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ..physics import rpm_to_radps

__all__ = [
    "nakagawa",
    "fit_nakagawa",
    "fit_nakagawa_paper",
    "paper_procedure_from_profile",
    "PAPER_R0_M",
    "PAPER_R_MIN_M",
]

#: Fig. 4 of the paper: r0 set by hand, and the lower end of the fit range (r_s of the base case).
PAPER_R0_M = 0.029
PAPER_R_MIN_M = 0.0075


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
        return float(np.sum(w * res**2)), vm, omega_fixed
    A = np.column_stack([g, -r]) * np.sqrt(w)[:, None]
    coef, *_ = np.linalg.lstsq(A, y * np.sqrt(w), rcond=None)
    vm, om = float(coef[0]), float(coef[1])
    res = y - (vm * g - om * r)
    return float(np.sum(w * res**2)), vm, om


def fit_nakagawa(
    r_m, v_mps, err_mps=None, *, r_s_m: float, r_max_m: float, omega_fixed_radps: float | None = None, n_grid: int = 200
) -> dict:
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
    out = {"omega_fixed": fixed, "n_points": int(len(r)), "r_range_m": [float(r_s_m), float(r_max_m)], "ok": False}
    nan_keys = ("r0_m", "r0_err_m", "vm_mps", "vm_err_mps", "omega_hat_radps", "omega_hat_err_radps", "chi2_red")
    if len(r) < npar + 2:
        out.update({k: math.nan for k in nan_keys}, r0_interval_m=[math.nan, math.nan])
        return out
    weighted = bool(np.all(np.isfinite(e) & (e > 0)))
    if weighted:
        e = np.maximum(e, 0.2 * np.median(e))
        w = 1.0 / e**2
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
    # here, not at the top: scipy.optimize imports most of scipy (~0.5 s), which a process that
    # reads analysis results without fitting (check, the report, a dry run) need not pay
    from scipy.optimize import minimize_scalar

    opt = minimize_scalar(chi2, bounds=(a, b), method="bounded", options={"xatol": 1e-7})
    r0 = float(opt.x) if opt.fun <= vals[k] else float(grid[k])
    c2, vm, om = _linear(r, v, w, r0, omega_fixed_radps)
    dof = max(len(r) - npar, 1)
    chi2_red = c2 / dof
    scale = chi2_red if not weighted else max(1.0, chi2_red)
    # Jacobian columns: dV/dVm, dV/dr0 (, dV/dΩ̂)
    inside = r < r0
    g = np.where(inside, (1.0 - r / r0) ** 2, 0.0)
    dr0 = np.where(inside, 2.0 * vm * (1.0 - r / r0) * r / r0**2, 0.0)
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
    out.update(
        ok=True,
        r0_m=r0,
        r0_err_m=float(errs[1]),
        r0_interval_m=interval,
        vm_mps=vm,
        vm_err_mps=float(errs[0]),
        omega_hat_radps=float(om),
        omega_hat_err_radps=0.0 if fixed else float(errs[2]),
        chi2_red=float(chi2_red),
        weighted=weighted,
    )
    return out


PAPER_PROCEDURE = (
    "Third et al. Fig. 4: eq. (1) with r0 fixed and Omega_hat = drum speed; only V_m "
    "by unweighted linear least squares over r_min <= r <= r0 (slice centres)"
)


def fit_nakagawa_paper(
    r_m, v_mps, err_mps=None, *, omega_radps: float, r0_m: float = PAPER_R0_M, r_min_m: float = PAPER_R_MIN_M
) -> dict:
    """The paper's Fig. 4 fit of eq. (1): ``r0`` fixed, ``Ω̂`` fixed, ``V_m`` fitted.

    The paper: "r0 was adjusted manually and V_m was then calculated using a least-squares
    fit for data in the range 7.5 mm ≤ r ≤ r0", with ``Ω̂`` the drum speed (10 rpm). It says
    nothing of weights, so the paper's procedure is taken to be **unweighted** least
    squares (``vm_mps``); the fit weighted by ``1/err²`` (errors floored at 20 % of their
    median, as in :func:`fit_nakagawa`) is reported alongside (``vm_weighted_mps``).

    With ``r0`` and ``Ω̂`` fixed the model is ``y_i = v_i + Ω̂ r_i = V_m g_i`` with
    ``g_i = (1 - r_i/r0)²``, so ``V_m = Σ w_i g_i y_i / Σ w_i g_i²`` is linear in the data
    and its standard error is exact given the per-slice errors ``σ_i`` (block-averaged,
    slices treated as independent): ``sqrt(Σ (w_i g_i)² σ_i²) / Σ w_i g_i²``. That error is
    statistical only; the misfit of eq. (1) itself shows in ``chi2_red`` (unweighted fit,
    residuals over the block errors) and is not folded into ``vm_err_mps``.

    Parameters
    ----------
    r_m, v_mps : array_like
        Slice centres (m) and mean tangential velocity (m/s, positive downslope).
    err_mps : array_like, optional
        Per-slice standard errors (``v_t_err_mps``); without them the errors are NaN.
    omega_radps : float
        ``Ω̂`` (rad/s), the drum speed in the paper's procedure.
    r0_m, r_min_m : float
        ``r0`` set by hand (29 mm) and the lower end of the range (7.5 mm). A slice is
        used when its centre lies in ``[r_min, r0]``; points outside have no influence.

    Returns
    -------
    dict
        ``r0_m, r_range_m, omega_hat_radps, vm_mps, vm_err_mps, vm_weighted_mps,
        vm_weighted_err_mps, chi2_red, vm_err_scaled_mps`` (``vm_err_mps·sqrt(max(1,
        χ²_red))``, information only), ``n_points, ok, procedure``. ``ok`` is False (values
        NaN) with fewer than 3 usable points.
    """
    r = np.asarray(r_m, float)
    v = np.asarray(v_mps, float)
    e = np.full_like(v, np.nan) if err_mps is None else np.asarray(err_mps, float)
    # 1e-9 m: slice centres read back from a CSV carry rounding; no centre sits that close
    sel = (r >= r_min_m - 1e-9) & (r <= r0_m + 1e-9) & np.isfinite(v)
    r, v, e = r[sel], v[sel], e[sel]
    out = {
        "r0_m": float(r0_m),
        "r0_fixed": True,
        "r_range_m": [float(r_min_m), float(r0_m)],
        "omega_hat_radps": float(omega_radps),
        "n_points": int(len(r)),
        "ok": False,
        "procedure": PAPER_PROCEDURE,
        "vm_mps": math.nan,
        "vm_err_mps": math.nan,
        "vm_weighted_mps": math.nan,
        "vm_weighted_err_mps": math.nan,
        "chi2_red": math.nan,
        "vm_err_scaled_mps": math.nan,
    }
    g = (1.0 - r / r0_m) ** 2
    if len(r) < 3 or not float(g @ g) > 0:
        return out
    y = v + omega_radps * r
    have_err = bool(len(e) and np.all(np.isfinite(e) & (e > 0)))

    def solve(w):
        wg = w * g
        den = float(wg @ g)
        vm = float(wg @ y) / den
        err = math.sqrt(float(np.sum((wg / den) ** 2 * e**2))) if have_err else math.nan
        return vm, err

    vm, vm_err = solve(np.ones_like(g))
    out.update(ok=True, vm_mps=vm, vm_err_mps=vm_err)
    if have_err:
        ef = np.maximum(e, 0.2 * np.median(e))
        out["vm_weighted_mps"], out["vm_weighted_err_mps"] = solve(1.0 / ef**2)
        chi2_red = float(np.sum(((y - vm * g) / e) ** 2) / max(len(r) - 1, 1))
        # information only: the error if the misfit of eq. (1) were noise
        out.update(chi2_red=chi2_red, vm_err_scaled_mps=vm_err * math.sqrt(max(1.0, chi2_red)))
    return out


def paper_procedure_from_profile(
    profile_csv_path, rpm: float, *, r0_m: float = PAPER_R0_M, r_min_m: float = PAPER_R_MIN_M
) -> dict:
    """:func:`fit_nakagawa_paper` on a saved ``profile.csv`` (``r_m, v_t_mps, v_t_err_mps, ...``).

    Parameters
    ----------
    profile_csv_path : str or path
        A ``profile.csv`` written by :func:`~liggghts_drum.analysis.analyze`.
    rpm : float
        Drum speed; ``Ω̂ = |rpm| 2π/60``.

    Returns
    -------
    dict
        As :func:`fit_nakagawa_paper`, plus ``source`` (the file).
    """
    path = Path(profile_csv_path)
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))

    def col(name):
        return np.array([float(row[name]) if row.get(name, "") not in ("", None) else math.nan for row in rows], float)

    out = fit_nakagawa_paper(
        col("r_m"),
        col("v_t_mps"),
        col("v_t_err_mps"),
        omega_radps=rpm_to_radps(abs(rpm)),
        r0_m=r0_m,
        r_min_m=r_min_m,
    )
    out["source"] = str(path)
    return out
