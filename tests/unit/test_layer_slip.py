"""The slip between the first and second layers (``wall_mechanics.layer_slip``) on synthetic frames.

Frames with known layer velocities: the wall layer turns at Ω_1, the second layer (in the hollows
of the first, 0.85 d from the wall) at Ω_2, and grains that belong to neither (a third layer, a
grain lifted off the wall by 0.3 d) at speeds that would spoil the answer if the rule took them.
"""

import math

import numpy as np
import pytest

from liggghts_drum.analysis.base import DrumGeometry
from liggghts_drum.analysis.wallforce import LAYER2_GAP_DP, WALL_FORCE_COLUMNS, WallMechanics
from liggghts_drum.frames import Frame

R, A, RPM = 0.05, 0.0015, 10.0
D = 2 * A


def _frame(step, layers, rng):
    """``layers``: (gap to the wall in d, angular velocity in rad/s, count) groups in the lower half."""
    cols = {c: [] for c in ("id", "type", "x", "y", "z", "vx", "vy", "vz", "omegaz", "radius", "mass")}
    for gap_dp, w, n in layers:
        rho = R - A - gap_dp * D
        phi = rng.uniform(-0.8 * math.pi, -0.2 * math.pi, n)  # the bed's part of the circle
        x, y = rho * np.cos(phi), rho * np.sin(phi)
        cols["x"] += list(x)
        cols["y"] += list(y)
        cols["vx"] += list(-w * y)  # v = w z x r: counter-clockwise seen from +z
        cols["vy"] += list(w * x)
        for k in ("z", "vz", "omegaz"):
            cols[k] += [0.0] * n
        cols["radius"] += [A] * n
        cols["mass"] += [2500 * 4 / 3 * math.pi * A**3] * n
    n = len(cols["x"])
    cols["id"] = list(range(1, n + 1))
    cols["type"] = [1] * n
    columns = {k: np.asarray(v, dtype=np.int64 if k in ("id", "type") else float) for k, v in cols.items()}
    rho = np.hypot(columns["x"], columns["y"])
    press = np.where(R - rho - A < 0.01 * A, 0.01, 0.0)  # the wall pushes the wall layer inward
    columns[WALL_FORCE_COLUMNS[0]] = -press * columns["x"] / rho
    columns[WALL_FORCE_COLUMNS[1]] = -press * columns["y"] / rho
    columns[WALL_FORCE_COLUMNS[2]] = np.zeros(n)
    box = np.array([[-R, R], [-R, R], [-0.0075, 0.0075]])
    return Frame(step=step, box=box, boundary=("ff", "ff", "pp"), columns=columns)


def _mechanics(layers, n_frames=20, seed=1):
    g = DrumGeometry(rpm=RPM, diameter_m=2 * R, band_m=None, particle_diameter_m=D)
    rng = np.random.default_rng(seed)
    frames = [_frame(1000 * i, layers, rng) for i in range(n_frames)]
    return g, WallMechanics(g, mu_wall=0.7).run(frames).summary()


def test_known_layer_velocities_give_the_layer_slip():
    g, out = _mechanics([(0.0, 0.6, 40), (0.85, 0.45, 30), (0.3, 5.0, 5), (1.8, -3.0, 30)])
    om = g.omega_radps
    assert out["layer1_angular_velocity_ratio"] == pytest.approx(0.6 / om, rel=1e-9)
    assert out["layer2_angular_velocity_ratio"] == pytest.approx(0.45 / om, rel=1e-9)
    assert out["layer_slip"] == pytest.approx(0.15 / om, rel=1e-9)
    # centre speeds over omega R: each layer at its own radius
    assert out["layer1_velocity_ratio"] == pytest.approx(0.6 * (R - A) / (om * R), rel=1e-9)
    assert out["layer2_velocity_ratio"] == pytest.approx(0.45 * (R - A - 0.85 * D) / (om * R), rel=1e-9)
    assert out["layer_slip_err"] == pytest.approx(0.0, abs=1e-12)  # the same slip in every frame
    # wall slip of the same convention, 1 - Omega_1/omega, and the two add up to layer 2's lag
    wall_slip = 1 - out["layer1_angular_velocity_ratio"]
    assert wall_slip + out["layer_slip"] == pytest.approx(1 - out["layer2_angular_velocity_ratio"], rel=1e-12)
    assert "layer 2 gap" in out["layer_slip_rule"]


def test_rigid_rotation_has_no_layer_slip_and_the_layer_edges_hold():
    g, out = _mechanics([(0.0, g_om := 2 * math.pi * RPM / 60, 40), (0.55, g_om, 10), (1.45, g_om, 10)])
    assert out["layer_slip"] == pytest.approx(0.0, abs=1e-12)
    assert out["layer1_angular_velocity_ratio"] == pytest.approx(1.0, rel=1e-12)
    # just outside the second layer's gap range on both sides: not counted
    lo, hi = LAYER2_GAP_DP
    _, out = _mechanics([(0.0, g_om, 40), (lo - 0.02, 9.0, 10), (hi + 0.02, 9.0, 10), (1.0, 0.5 * g_om, 10)])
    assert out["layer2_angular_velocity_ratio"] == pytest.approx(0.5, rel=1e-12)
    assert out["layer_slip"] == pytest.approx(0.5, rel=1e-12)


def test_no_second_layer_reads_nan():
    _, out = _mechanics([(0.0, 1.0, 20)], n_frames=4)
    assert math.isnan(out["layer_slip"]) and math.isfinite(out["layer1_velocity_ratio"])
