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

Decorrelated blocks
-------------------
An average over the steady frames is only as good as the number of independent stretches it
holds. The integrated autocorrelation time ``τ`` of θ(t) and ω_bed(t) over the kept frames
(:func:`integrated_autocorrelation_time`: ``τ = 1 + 2 Σ ρ(t)``, Sokal's window, the larger of
the two series) sets the block length ``2 τ`` (:data:`BLOCK_TAUS`); the kept frames must hold at
least :data:`MIN_DECORRELATED_BLOCKS` (4) such blocks. Fewer is reported
(``decorrelated = False``, ``decorrelated_blocks``, ``tau_frames``, ``tau_steps``, ``tau_s``, and a
warning) but does not, on its own, make the run unsteady: the averages are kept, their error
bars are not to be trusted.

A frame-level τ cannot see what the window is too short to hold: the bed's slow modes (a grain's
circuit through the rising bed and the flowing layer, slip-stick of the wall layer) take a good
part of a drum revolution. So the kept frames must also span at least
:data:`MIN_STEADY_REVOLUTIONS` (0.5) drum revolutions when the timestep and the drum speed are
known (``steady_revolutions``); a shorter window is reported the same way (``decorrelated = False``).
"""

from __future__ import annotations

import math

import numpy as np

from .base import AnalysisBase, block_mean_error

__all__ = [
    "BLOCK_TAUS",
    "MIN_DECORRELATED_BLOCKS",
    "MIN_STEADY_REVOLUTIONS",
    "BedRotation",
    "decorrelation",
    "detect_steady",
    "integrated_autocorrelation_time",
    "mser_cut",
    "series_mean_error",
]

#: Decorrelated blocks the steady frames must hold for their average to carry a trustworthy error.
MIN_DECORRELATED_BLOCKS = 4
#: A decorrelated block is this many integrated autocorrelation times long.
BLOCK_TAUS = 2.0
#: Drum revolutions the kept frames must span for their average to count as decorrelated.
MIN_STEADY_REVOLUTIONS = 0.5
#: Sokal's window constant: the autocorrelation is summed up to the first lag M >= C tau(M).
SOKAL_C = 5.0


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


def integrated_autocorrelation_time(y: np.ndarray, c: float = SOKAL_C) -> float:
    """Integrated autocorrelation time of a series, in samples.

    ``τ = 1 + 2 Σ_{t=1}^{M} ρ(t)``: the variance of the mean of ``n`` samples is ``σ² τ / n``; an
    uncorrelated series has ``τ = 1``, AR(1) with coefficient ``φ`` has ``τ = (1 + φ) / (1 - φ)``.
    Estimated by Sokal's windowed sum (the normalised autocovariance by FFT, summed up to the
    first lag ``M >= c τ(M)``), divided by ``1 - 2M/n`` for the bias the sample mean puts into
    every lag (``E ρ̂(t) ≈ ρ(t) - τ/n``); infinite when the window spans half the series or never
    closes (too short to measure). The plain sum cannot read more than ``n / c`` (its window must
    fit), so it would always find at least 2.5 blocks of 2τ and reads low on short series (AR(1)
    3-8 τ long: by a factor of 2-4); with the division the estimate is conservative where the
    series is short: AR(1) series under 2 blocks of 2τ are flagged 70-80 % of the time, series of
    10 blocks and more 0-10 % (200 seeds each); on the small drum (θ and ω_bed every 5 ms) 155 kept
    frames read τ = 0.17-0.18 s whatever the dump interval (1, 2 or 3 frames), 1,409 frames 0.077 s.

    Parameters
    ----------
    y : array
        The series (non-finite values are dropped).
    c : float
        Window constant.

    Returns
    -------
    float
        τ (at least 1; ``inf`` when too short to measure), NaN for fewer than 4 finite samples,
        1 for a constant series.

    Examples
    --------
    >>> integrated_autocorrelation_time(np.full(10, 2.0))  # a constant: nothing correlates
    1.0
    >>> integrated_autocorrelation_time(np.linspace(0.0, 1.0, 50))  # a trend: too short to measure
    inf
    """
    y = np.asarray(y, float)
    y = y[np.isfinite(y)]
    n = len(y)
    if n < 4:
        return math.nan
    z = y - y.mean()
    if not np.any(z):
        return 1.0
    f = np.fft.rfft(z, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[:n]
    acf /= acf[0]
    taus = 2.0 * np.cumsum(acf) - 1.0  # τ(M) = 1 + 2 Σ_{t=1}^{M} ρ(t)
    inside = np.flatnonzero(np.arange(n) >= c * taus)
    m = int(inside[0]) if len(inside) else n - 1
    if not len(inside) or 2 * m >= n:
        return math.inf
    return max(1.0, float(taus[m])) / (1.0 - 2.0 * m / n)


def decorrelation(
    kept: dict[str, np.ndarray],
    steps: np.ndarray,
    *,
    dt_s: float | None = None,
    min_blocks: int = MIN_DECORRELATED_BLOCKS,
    omega_radps: float | None = None,
    min_revolutions: float = MIN_STEADY_REVOLUTIONS,
) -> dict:
    """How many decorrelated blocks the kept frames hold (the module's rule).

    Parameters
    ----------
    kept : dict of str to array
        The kept (steady) frames of each series, by name.
    steps : array
        The kept frames' steps (for ``tau_steps``).
    dt_s : float, optional
        The timestep, for ``tau_s`` (None: not known, ``tau_s`` is None).
    min_blocks : int
        Blocks of ``BLOCK_TAUS x τ`` frames needed.
    omega_radps : float, optional
        The drum's angular velocity: with ``dt_s``, the kept frames' span in revolutions.
    min_revolutions : float
        Revolutions the kept frames must span (checked when ``dt_s`` and ``omega_radps`` are known).

    Returns
    -------
    dict
        ``tau_frames`` (the largest of the series'), ``tau_frames_<name>`` each, ``tau_steps``,
        ``tau_s``, ``block_frames``, ``decorrelated_blocks``, ``min_decorrelated_blocks``,
        ``steady_revolutions`` (None when not known), ``decorrelated`` (bool) and, when False,
        ``decorrelation_warning``.
    """
    out: dict = {}
    taus = []
    for name, y in kept.items():
        tau = integrated_autocorrelation_time(y)
        out[f"tau_frames_{name}"] = tau if math.isfinite(tau) else None
        if not math.isnan(tau):
            taus.append(tau)
    n = len(steps)
    tau = max(taus) if taus else math.nan
    dstep = float(np.median(np.diff(steps))) if n >= 2 else math.nan
    block = BLOCK_TAUS * tau
    blocks = int(n // block) if math.isfinite(block) else 0
    revs = None
    if dt_s and omega_radps and n >= 2:
        # the kept frames stand for n dump intervals (each frame its own interval)
        revs = n * dstep * dt_s * abs(omega_radps) / (2.0 * math.pi)
    long_enough = revs is None or revs >= min_revolutions
    ok = blocks >= min_blocks and long_enough
    tau_steps = tau * dstep if math.isfinite(tau * dstep) else None
    out.update(
        tau_frames=tau if math.isfinite(tau) else None,  # None: too short to measure (or no series)
        tau_steps=tau_steps,
        tau_s=tau_steps * dt_s if tau_steps is not None and dt_s else None,
        block_frames=block if math.isfinite(block) else None,
        decorrelated_blocks=blocks,
        min_decorrelated_blocks=int(min_blocks),
        steady_revolutions=revs,
        min_steady_revolutions=float(min_revolutions),
        decorrelated=bool(ok),
    )
    if blocks < min_blocks:
        length = f"{tau:.3g} frames" if math.isfinite(tau) else "longer than the frames can measure"
        out["decorrelation_warning"] = (
            f"the steady frames ({n}) hold {blocks} decorrelated block(s) of {BLOCK_TAUS:g} x the "
            f"autocorrelation time ({length}), fewer than {min_blocks}: the averages' error bars "
            "are not to be trusted (run longer)"
        )
    elif not long_enough:
        out["decorrelation_warning"] = (
            f"the steady frames span {revs:.2g} drum revolution(s), fewer than {min_revolutions:g}: "
            "the bed's slow modes are not sampled and the averages' error bars are not to be "
            "trusted (run longer)"
        )
    return out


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
    dt_s: float | None = None,
) -> dict:
    """Find the start-up transient and decide whether the run reached a steady state.

    Parameters
    ----------
    steps, theta_deg, omega_bed_radps : array
        Per frame: the step, θ and ω_bed.
    omega_radps : float
        The drum's angular velocity (ω_bed's tolerance is a fraction of it).
    min_frames : int
        Fewer frames cannot establish a steady state.
    theta_tol_deg, omega_tol : float
        Drift tolerances: degrees, and a fraction of ``omega_radps``.
    n_blocks : int
        Blocks of the drift test's errors.
    dt_s : float, optional
        The timestep, for ``tau_s``.

    Returns
    -------
    dict
        ``steady`` (bool), ``cut_frames`` (frames dropped), ``steady_from_step`` (first
        kept step, None if not steady), ``reason`` (text), ``method``, per series
        the cut and the drift test, and the decorrelation of the kept frames
        (:func:`decorrelation`; computed when there are enough frames).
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
        decorrelation(
            {k: y[cut:] for k, (y, _) in series.items()}, np.asarray(steps)[cut:], dt_s=dt_s, omega_radps=omega_radps
        )
    )
    out.update(
        steady=steady,
        cut_frames=int(cut),
        steady_from_step=int(steps[cut]) if steady else None,
        reason="steady" if steady else "; ".join(reasons),
    )
    return out
