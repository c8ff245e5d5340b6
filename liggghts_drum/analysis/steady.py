"""Start-up transient detection.

Two per-frame series describe the bed's state: the angle of repose θ and the bed's
rotation rate ``ω_bed = L_z / I_z`` (angular momentum about the axis over the moment of
inertia, both of the whole bed; rigid rotation with the drum gives ``ω_bed = Ω``).

Rule
----
* Each series is truncated with MSER (White 1997, the marginal standard error rule):
  the cut ``d`` minimises ``Σ_{i≥d} (y_i - ȳ_d)² / (n - d)²`` over ``d ≤ n/2`` (series
  of ≥ 50 frames use batch means of 5 frames, MSER-5). On short stationary series MSER
  tends to cut too much: unless the dropped frames' mean differs significantly from the
  rest (by more than ``3 s/√d + tolerance``, ``s`` the standard deviation of the frames
  after ``d``), the cut is moved back to the first frame within ``3 s + tolerance`` of
  the mean of the frames after ``d``: only frames outside the steady band count. The start-up cut
  is the later of the two series' cuts.
* The run is **not steady** when: it has fewer than ``min_frames`` frames; or the
  transient, after the band correction, still reaches half the run; or after the cut the two
  halves' means differ by more than ``3 σ + tolerance`` (σ from block averaging; tolerance 0.5° for θ and 3 % of Ω for
  ``ω_bed``) — a drift.
"""

from __future__ import annotations

import math

import numpy as np

from .base import AnalysisBase, block_mean_error

__all__ = ["BedRotation", "mser_cut", "detect_steady", "series_mean_error"]


class BedRotation(AnalysisBase):
    """Per frame: ``omega_bed_radps = Σ m (x v_y - y v_x) / Σ m (x² + y²)`` and ``n``."""

    def _prepare(self):
        self._w, self._n = [], []

    def _single_frame(self, index, p, frame):
        m = p.mass
        inertia = float(np.sum(m * (p.x**2 + p.y**2)))
        lz = float(np.sum(m * (p.x * p.vy - p.y * p.vx)))
        self._w.append(lz / inertia if inertia > 0 else math.nan)
        self._n.append(len(p))

    def _conclude(self):
        self.results.omega_bed_radps = np.asarray(self._w, float)
        self.results.n_particles = np.asarray(self._n, np.int64)


def _batches(y: np.ndarray) -> tuple[np.ndarray, int]:
    b = 5 if len(y) >= 50 else 1
    nb = len(y) // b
    return y[: nb * b].reshape(nb, b).mean(axis=1), b


def mser_cut(y: np.ndarray) -> tuple[int, bool]:
    """MSER truncation point of ``y``.

    Returns
    -------
    cut : int
        Number of leading frames to drop (minimiser over ``d ≤ n/2``).
    late : bool
        True if the minimiser sits at the limit ``n/2`` (the transient may go on).
    """
    y = np.asarray(y, float)
    y = y[np.isfinite(y)]
    if len(y) < 4:
        return 0, False
    z, b = _batches(y)
    n = len(z)
    # suffix sums give every MSER(d) in one pass
    s1 = np.cumsum(z[::-1])[::-1]
    s2 = np.cumsum((z**2)[::-1])[::-1]
    cnt = n - np.arange(n)
    var_sum = s2 - s1**2 / cnt
    mser = np.maximum(var_sum, 0.0) / cnt**2
    valid = cnt >= 2
    scale = max(float(np.abs(z).max()), 1e-300)
    mser = np.where(valid, mser, np.inf)
    # a flat series has MSER ~ 0 everywhere: keep everything
    if np.nanmax(np.where(valid, mser, 0.0)) <= (1e-12 * scale) ** 2:
        return 0, False
    half = n // 2
    d = int(np.argmin(mser[: half + 1]))
    return d * b, d >= half


def series_mean_error(y: np.ndarray, n_blocks: int) -> tuple[float, float]:
    """Mean and block-averaged standard error of a correlated series."""
    y = np.asarray(y, float)
    y = y[np.isfinite(y)]
    if len(y) == 0:
        return math.nan, math.nan
    nb = max(1, min(n_blocks, len(y) // 2 or 1))
    idx = np.arange(len(y)) * nb // len(y)
    sums = np.bincount(idx, weights=y, minlength=nb)[:, None]
    cnts = np.bincount(idx, minlength=nb)[:, None].astype(float)
    mean, err, _ = block_mean_error(sums, cnts)
    return float(mean[0]), float(err[0])


def detect_steady(
    steps: np.ndarray,
    theta_deg: np.ndarray,
    omega_bed_radps: np.ndarray,
    omega_radps: float,
    *,
    min_frames: int = 10,
    theta_tol_deg: float = 0.5,
    omega_tol: float = 0.03,
    n_blocks: int = 5,
) -> dict:
    """Find the start-up transient and decide whether the run reached a steady state.

    Returns
    -------
    dict
        ``steady`` (bool), ``cut_frames`` (frames dropped), ``steady_from_step`` (first
        kept step, None if not steady), ``reason`` (text), ``method``, and per series
        the cut and the drift test.
    """
    n = len(steps)
    out = {
        "method": "MSER truncation of θ(t) and ω_bed(t) = L_z/I_z, then a drift test "
        "(halves of the kept part differ by < 3σ + tolerance)",
        "n_frames_total": int(n),
    }
    if n < min_frames:
        out.update(
            steady=False,
            cut_frames=0,
            steady_from_step=None,
            reason=f"only {n} frames; at least {min_frames} are needed to find a steady state",
        )
        return out
    series = {
        "theta_deg": (np.asarray(theta_deg, float), theta_tol_deg),
        "omega_bed_radps": (np.asarray(omega_bed_radps, float), omega_tol * omega_radps),
    }
    cut = 0
    reasons = []
    for name, (y, tol) in series.items():
        c, _ = mser_cut(y)
        if c > 0:
            tail = y[c:][np.isfinite(y[c:])]
            mu, sd = float(np.mean(tail)), float(np.std(tail))
            head_dev = abs(float(np.nanmean(y[:c])) - mu)
            if head_dev <= 3.0 * sd / math.sqrt(c) + tol:
                # the dropped frames are not significantly different: keep only the run of
                # frames before the first one inside the steady band as transient
                inside = np.flatnonzero(np.abs(y[:c] - mu) <= 3.0 * sd + tol)
                c = int(inside[0]) if len(inside) else c
        out[f"cut_{name}"] = int(c)
        if c >= n // 2:
            reasons.append(f"{name} is still changing in the second half of the run")
        cut = max(cut, c)
    for name, (y, tol) in series.items():
        kept = y[cut:]
        h = len(kept) // 2
        m1, e1 = series_mean_error(kept[:h], n_blocks)
        m2, e2 = series_mean_error(kept[h:], n_blocks)
        sig = math.sqrt(np.nan_to_num(e1) ** 2 + np.nan_to_num(e2) ** 2)
        drift = abs(m2 - m1) if math.isfinite(m1) and math.isfinite(m2) else math.nan
        out[f"drift_{name}"] = drift
        if not math.isfinite(drift):
            reasons.append(f"{name} is undefined")
        elif drift > 3.0 * sig + tol:
            reasons.append(f"{name} drifts by {drift:.3g} between the halves of the kept frames")
    steady = not reasons
    out.update(
        steady=steady,
        cut_frames=int(cut),
        steady_from_step=int(steps[cut]) if steady else None,
        reason="steady" if steady else "; ".join(reasons),
    )
    return out
