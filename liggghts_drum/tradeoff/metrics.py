"""Cost and error of a study point against the reference.

Errors are differences from the reference normalised by the *combined* block-averaged errors of
the two runs (both are independent samples of the same steady flow):

``z_i = (q_i - q_ref,i) / sqrt(σ_i² + σ_ref,i²)``; per quantity ``chi2 = Σ z_i²`` over the points
both runs resolve, ``chi2_red = chi2 / n`` and ``max |z|``. Profile slices (0.5 mm) are much
thinner than a particle, so neighbouring slices share particles and their z are correlated: the
p-value counts ``n_eff = n · slice / d`` independent points (at least 1),
``p = P(χ²_{n_eff} ≥ n_eff · chi2_red)``; ``chi2_eff = n_eff · chi2_red`` is stored with it.
A variant *agrees within the error bars* for a quantity when ``p ≥ ALPHA``; with a tolerance
``t`` the error bars are widened by ``t`` first (``chi2 / t²``). Quantities:

``tvp``     v_t(r) of ``profile.csv`` (bins matched by their r, both counts ≥ ``min_count_fraction``
            of the larger run's maximum, both errors > 0)
``spin``    spin(r), same bins
``theta``   the dynamic angle of repose (one value)
``wall``    the wall-contact velocity ratio and spin ratio (two values)

Physical sizes are also kept: ``rms`` (RMS difference) and ``rms_rel`` (over ωR for the TVP, Ω for
spin, the reference θ for θ, 1 for the ratios), and ``sigma_rel`` (median combined error on the
same scale) so that "agrees" can be read against how large the error bars were.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from ..analysis.io import AnalysisFolder, read_table
from ..io import read_json
from ..runfolder import RunFolder
from ..selection import ALPHA, QUANTITIES, p_value  # noqa: F401 - the metric's names, defined with the rule


@dataclass
class PointResult:
    """What the study needs from one finished point folder."""

    r_m: np.ndarray
    v_t: np.ndarray
    v_t_err: np.ndarray
    spin: np.ndarray
    spin_err: np.ndarray
    count: np.ndarray
    theta_deg: float
    theta_err_deg: float
    wall: dict[str, tuple[float, float]]
    omega_radps: float
    wall_speed_mps: float
    cost: dict[str, float]
    diameter_m: float = math.nan  # mean particle diameter (sets the correlation length of the profile)


def _f(x) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return math.nan
    return v


def cost_of(run: dict) -> dict[str, float]:
    """Cost numbers from ``run.json``: CPU and wall seconds per simulated second, particle-steps."""
    d = run.get("derived", {})
    sim_s = _f(d.get("total_steps")) * _f(d.get("dt_s"))
    cpu, wall, ps = _f(run.get("cpu_s")), _f(run.get("wall_s")), _f(run.get("particle_steps"))
    return {
        "cpu_s": cpu,
        "wall_s": wall,
        "particle_steps": ps,
        "simulated_s": sim_s,
        "cpu_s_per_sim_s": cpu / sim_s if sim_s > 0 else math.nan,
        "wall_s_per_sim_s": wall / sim_s if sim_s > 0 else math.nan,
        "particle_steps_per_sim_s": ps / sim_s if sim_s > 0 else math.nan,
        "particle_steps_per_cpu_s": ps / cpu if cpu > 0 else math.nan,
        "n_particles": _f(d.get("n_particles")),
        "np": _f(run.get("np") or 1),
    }


def load_point(point_dir: str | Path) -> PointResult | None:
    """The result of a finished point folder, or None if it has no averaged profile yet."""
    d = Path(point_dir)
    folder = RunFolder(d)
    if not folder.finished():
        return None
    run = folder.record()
    summary = run.get("analysis_summary") or read_json(folder.summary_file) or {}
    return point_result(summary, AnalysisFolder(folder.analysis_dir).profile_file, run)


def point_result(summary: dict, profile_csv: str | Path, run: dict) -> PointResult | None:
    """A :class:`PointResult` from an analysis summary, its ``profile.csv`` and a ``run.json``-like
    record (``derived``, ``cpu_s``, ``wall_s``, ``particle_steps``); None when not averaged."""
    if not summary.get("averaged") or not Path(profile_csv).exists():
        return None
    p = read_table(profile_csv)
    w = summary.get("wall") or {}
    der = run.get("derived", {})
    return PointResult(
        r_m=p["r_m"],
        v_t=p["v_t_mps"],
        v_t_err=p["v_t_err_mps"],
        spin=p["spin_radps"],
        spin_err=p["spin_err_radps"],
        count=p["count"],
        theta_deg=_f(summary.get("angle_of_repose_deg")),
        theta_err_deg=_f(summary.get("angle_of_repose_err_deg")),
        wall={k: (_f(w.get(k)), _f(w.get(k + "_err"))) for k in ("velocity_ratio", "spin_ratio")},
        omega_radps=abs(_f(der.get("omega_radps"))),
        wall_speed_mps=_f(der.get("wall_speed_mps")),
        cost=cost_of(run),
        diameter_m=_f(summary.get("mean_particle_diameter_m")),
    )


def _stats(delta: np.ndarray, sigma: np.ndarray, scale: float, points_per_independent: float = 1.0) -> dict:
    ok = np.isfinite(delta) & np.isfinite(sigma) & (sigma > 0)
    delta, sigma = delta[ok], sigma[ok]
    n = int(len(delta))
    if n == 0:
        return {
            "n": 0,
            "n_eff": 0.0,
            "chi2": math.nan,
            "chi2_red": math.nan,
            "chi2_eff": math.nan,
            "p": math.nan,
            "max_abs_z": math.nan,
            "rms": math.nan,
            "rms_rel": math.nan,
            "sigma_rel": math.nan,
        }
    z = delta / sigma
    chi2 = float(np.sum(z**2))
    rms = float(np.sqrt(np.mean(delta**2)))
    corr = points_per_independent if math.isfinite(points_per_independent) else 1.0
    n_eff = max(1.0, n / max(1.0, corr))
    chi2_eff = chi2 / n * n_eff
    return {
        "n": n,
        "n_eff": n_eff,
        "chi2": chi2,
        "chi2_red": chi2 / n,
        "chi2_eff": chi2_eff,
        "p": float(stats.chi2.sf(chi2_eff, n_eff)),
        "max_abs_z": float(np.max(np.abs(z))),
        "rms": rms,
        "rms_rel": rms / scale if scale > 0 else math.nan,
        "sigma_rel": float(np.median(sigma)) / scale if scale > 0 else math.nan,
    }


def matched_bins(a: PointResult, b: PointResult, min_count_fraction: float):
    """Indices into ``a`` and ``b`` of the profile slices both hold (matched by r), sparse ones dropped."""
    ka = {int(round(r * 1e6)): i for i, r in enumerate(a.r_m)}
    kb = {int(round(r * 1e6)): i for i, r in enumerate(b.r_m)}
    ca = min_count_fraction * np.nanmax(a.count) if len(a.count) else 0
    cb = min_count_fraction * np.nanmax(b.count) if len(b.count) else 0
    keys = sorted(k for k in ka.keys() & kb.keys() if a.count[ka[k]] >= ca and b.count[kb[k]] >= cb)
    return np.array([ka[k] for k in keys], dtype=int), np.array([kb[k] for k in keys], dtype=int)


def compare(var: PointResult, ref: PointResult, *, min_count_fraction: float = 0.05) -> dict[str, dict]:
    """Error of ``var`` against ``ref`` for every quantity (see the module docstring)."""
    ia, ib = matched_bins(var, ref, min_count_fraction)
    width = float(np.median(np.diff(ref.r_m))) if len(ref.r_m) > 1 else math.nan
    corr = ref.diameter_m / width if width > 0 else 1.0
    comb = lambda e1, e2: np.sqrt(np.asarray(e1, float) ** 2 + np.asarray(e2, float) ** 2)  # noqa: E731
    out = {
        "tvp": _stats(var.v_t[ia] - ref.v_t[ib], comb(var.v_t_err[ia], ref.v_t_err[ib]), ref.wall_speed_mps, corr),
        "spin": _stats(var.spin[ia] - ref.spin[ib], comb(var.spin_err[ia], ref.spin_err[ib]), ref.omega_radps, corr),
        "theta": _stats(
            np.array([var.theta_deg - ref.theta_deg]),
            comb([var.theta_err_deg], [ref.theta_err_deg]),
            abs(ref.theta_deg),
        ),
    }
    keys = ("velocity_ratio", "spin_ratio")
    out["wall"] = _stats(
        np.array([var.wall[k][0] - ref.wall[k][0] for k in keys]),
        comb([var.wall[k][1] for k in keys], [ref.wall[k][1] for k in keys]),
        1.0,
    )
    return out


def tolerance_needed(metric: dict, alpha: float = ALPHA) -> float:
    """The smallest widening of the error bars at which the difference is consistent (p = alpha).

    ``sqrt(chi2_eff / q)`` with ``q`` the χ²_{n_eff} value exceeded with probability ``alpha``;
    below 1 the difference is already within the error bars. NaN without data.
    """
    chi2 = metric.get("chi2_eff", metric.get("chi2", math.nan))
    n = metric.get("n_eff", metric.get("n")) or 0
    if not (n and chi2 is not None and math.isfinite(chi2)):
        return math.nan
    return math.sqrt(chi2 / float(stats.chi2.isf(alpha, n)))


def agrees(metric: dict, tolerance: float = 1.0, alpha: float = ALPHA) -> bool:
    """True when the difference is consistent with zero at level ``alpha`` (error bars x ``tolerance``)."""
    p = p_value(
        metric.get("chi2_eff", metric.get("chi2", math.nan)), metric.get("n_eff", metric.get("n")) or 0, tolerance
    )
    return bool(math.isfinite(p) and p >= alpha)
