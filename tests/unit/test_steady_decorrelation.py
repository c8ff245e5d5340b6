"""The steady frames' autocorrelation time and decorrelated blocks (analysis/steady.py).

Synthetic AR(1) series have a known integrated autocorrelation time ``τ = (1 + φ) / (1 − φ)``;
the estimate must find it, and the block count ``floor(n / 2τ)`` must decide ``decorrelated``.
"""

import math

import numpy as np
import pytest

from liggghts_drum.analysis.steady import (
    BLOCK_TAUS,
    MIN_DECORRELATED_BLOCKS,
    MIN_STEADY_REVOLUTIONS,
    decorrelation,
    detect_steady,
    integrated_autocorrelation_time,
)


def ar1(phi: float, n: int, seed: int = 0, sigma: float = 1.0) -> np.ndarray:
    """Stationary AR(1): x_i = φ x_{i-1} + e_i (started from its stationary distribution)."""
    rng = np.random.default_rng(seed)
    e = rng.normal(scale=sigma, size=n)
    x = np.empty(n)
    x[0] = e[0] / math.sqrt(1 - phi**2)
    for i in range(1, n):
        x[i] = phi * x[i - 1] + e[i]
    return x


@pytest.mark.parametrize("phi", [0.0, 0.5, 0.8, 0.9])
def test_ar1_integrated_autocorrelation_time_is_found(phi):
    exact = (1 + phi) / (1 - phi)
    estimates = [integrated_autocorrelation_time(ar1(phi, 40_000, seed)) for seed in range(3)]
    # Sokal's estimator: relative error ~ sqrt(2 (2M + 1) / n) with M ~ 5τ: < 8 % here
    assert np.mean(estimates) == pytest.approx(exact, rel=0.15), estimates
    assert all(e >= 1.0 for e in estimates)


def test_degenerate_series():
    assert integrated_autocorrelation_time(np.full(100, 3.0)) == 1.0  # constant: nothing to correlate
    assert math.isnan(integrated_autocorrelation_time([1.0, 2.0, np.nan]))
    assert integrated_autocorrelation_time(np.tile([1.0, -1.0], 200)) < 1.01  # anticorrelated: clipped at 1
    # a trend spanning the whole series: the window reaches half of it, too short to measure
    assert integrated_autocorrelation_time(np.linspace(0.0, 1.0, 200)) == math.inf


def test_blocks_decide_decorrelated_and_tau_is_converted_to_steps_and_seconds():
    phi = 0.9  # τ = 19 frames
    n = 20_000
    steps = np.arange(0, n * 250, 250)
    long = decorrelation({"a": ar1(phi, n, 1), "b": ar1(0.0, n, 2)}, steps, dt_s=2e-5)
    tau = long["tau_frames"]
    # one series of 20,000: Sokal's relative error ~ sqrt(2 (2M + 1) / n) = 0.15
    assert tau == pytest.approx(19, rel=0.3) and tau == long["tau_frames_a"] > long["tau_frames_b"]
    assert long["decorrelated_blocks"] == math.floor(n / (BLOCK_TAUS * tau)) > MIN_DECORRELATED_BLOCKS
    assert long["decorrelated"] and "decorrelation_warning" not in long
    assert long["tau_steps"] == pytest.approx(250 * tau) and long["tau_s"] == pytest.approx(250 * tau * 2e-5)
    # the same process over 120 frames: 120 / (2 x ~19) = 3 blocks, fewer than 4
    short = decorrelation({"a": ar1(phi, 120, 3)}, steps[:120])
    assert short["decorrelated_blocks"] < MIN_DECORRELATED_BLOCKS and not short["decorrelated"]
    assert "fewer than 4" in short["decorrelation_warning"] and short["tau_s"] is None  # no dt: no seconds


def test_detect_steady_flags_too_few_decorrelated_blocks_but_keeps_its_verdict():
    """A stationary but slowly decorrelating short run stays steady (as today), flagged."""
    n, omega = 150, 1.0
    steps = np.arange(n) * 100
    theta = 25.0 + 0.3 * ar1(0.95, n, 4) * math.sqrt(1 - 0.95**2)  # τ = 39 frames, σ = 0.3°
    wbed = omega * (0.9 + 0.005 * ar1(0.95, n, 5) * math.sqrt(1 - 0.95**2))
    out = detect_steady(steps, theta, wbed, omega, dt_s=1e-5)
    assert out["decorrelated_blocks"] < MIN_DECORRELATED_BLOCKS and out["decorrelated"] is False
    assert out["tau_frames"] is None or out["tau_frames"] > 10  # None: longer than 150 frames can measure
    assert out["steady"] and "fewer than 4" in out["decorrelation_warning"]
    # the same statistics over 30 x as many frames: enough blocks
    theta = 25.0 + 0.3 * ar1(0.95, 30 * n, 6) * math.sqrt(1 - 0.95**2)
    wbed = omega * (0.9 + 0.005 * ar1(0.95, 30 * n, 7) * math.sqrt(1 - 0.95**2))
    out = detect_steady(np.arange(30 * n) * 100, theta, wbed, omega, dt_s=1e-5)
    assert out["steady"] and out["decorrelated"] and out["decorrelated_blocks"] >= 30
    assert out["tau_s"] == pytest.approx(out["tau_frames"] * 100 * 1e-5)


def test_a_window_shorter_than_half_a_revolution_is_flagged_however_many_blocks():
    """The issue's case: 0.3 revolutions of well-decorrelated frames still count as too short."""
    omega = 2.0 * math.pi * 10.0 / 60.0  # 10 rpm
    dt_s, dstep, n = 1e-5, 500, 360  # 5 ms frames
    revs = n * dstep * dt_s * omega / (2 * math.pi)
    assert revs == pytest.approx(0.3)
    white = {"a": np.random.default_rng(8).normal(size=n)}
    short = decorrelation(white, np.arange(n) * dstep, dt_s=dt_s, omega_radps=omega)
    assert short["decorrelated_blocks"] >= 4 * MIN_DECORRELATED_BLOCKS  # τ ~ 1 frame: blocks are plenty
    assert short["steady_revolutions"] == pytest.approx(0.3) and short["decorrelated"] is False
    assert "revolution" in short["decorrelation_warning"]
    assert MIN_STEADY_REVOLUTIONS == 0.5
    # twice as long a window at the same sampling: 0.6 revolutions, decorrelated
    white = {"a": np.random.default_rng(9).normal(size=2 * n)}
    long = decorrelation(white, np.arange(2 * n) * dstep, dt_s=dt_s, omega_radps=omega)
    assert long["decorrelated"] and "decorrelation_warning" not in long
    # without the timestep the span is unknown: only the blocks decide
    blind = decorrelation({"a": white["a"][:n]}, np.arange(n) * dstep, omega_radps=omega)
    assert blind["steady_revolutions"] is None and blind["decorrelated"]
