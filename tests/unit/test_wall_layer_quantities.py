"""The TVP figures' slip: the A-B profile read in the outermost particle layer (check.py profile.*)."""

import json
import math
from pathlib import Path

import pytest

from liggghts_drum.check import quantity, result_of
from liggghts_drum.scene import dumps_toml, load

SCENE = load(Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes" / "f26_mu0.7.toml")
OMEGA = 10 * math.pi / 30
R = 0.05


def _run(tmp_path, speed_factor: float, spin_factor: float = 1.0):
    (tmp_path / "analysis").mkdir()
    (tmp_path / "scene.toml").write_text(dumps_toml(SCENE))
    (tmp_path / "run.json").write_text(json.dumps({"status": "ok", "engine": "liggghts"}))
    (tmp_path / "analysis" / "summary.json").write_text(json.dumps({"mean_particle_diameter_m": 0.003}))
    lines = ["r_m,v_t_mps,v_t_err_mps,spin_radps,spin_err_radps,count"]
    for r, n in ((0.030, 500), (0.0455, 300), (0.0472, 200), (0.0482, 1000), (0.0488, 600)):
        # rigid rotation reads -Omega r (TVP positive downslope); the wall layer is r >= R - d = 47 mm
        factor = speed_factor if r >= R - 0.003 else 1.0
        lines.append(f"{r},{-OMEGA * r * factor},0.001,{OMEGA * spin_factor},0.01,{n}")
    (tmp_path / "analysis" / "profile.csv").write_text("\n".join(lines) + "\n")
    return result_of(tmp_path)


def test_rigid_rotation_at_the_wall_has_no_slip_and_the_rigid_velocity_ratio(tmp_path):
    r = _run(tmp_path, 1.0)
    slip, err = quantity(r, "profile.wall_layer_slip")
    assert slip == pytest.approx(0.0, abs=1e-12) and 0 < err < 0.02  # bins of +-2 % of rigid speed
    ratio, _ = quantity(r, "profile.wall_layer_velocity_ratio")
    mean_r = (0.0472 * 200 + 0.0482 * 1000 + 0.0488 * 600) / 1800
    assert ratio == pytest.approx(mean_r / R)  # ~0.97: the paper's rolling value
    assert quantity(r, "profile.wall_layer_spin_over_omega")[0] == pytest.approx(1.0)


def test_a_wall_layer_at_60_percent_of_rigid_rotation_slips_by_40_percent(tmp_path):
    r = _run(tmp_path, 0.6, spin_factor=6.8)
    assert quantity(r, "profile.wall_layer_slip")[0] == pytest.approx(0.4)
    assert quantity(r, "profile.wall_layer_spin_over_omega")[0] == pytest.approx(6.8)
