"""The new statements read from the A-B profile (issue 22 §1): the layer speed difference of Fig. 5,
the gradient increase at r_s of Figs. 3 and 11, eq. (1)'s residual inside and beyond 7.5-23 mm
(Fig. 4), and the whole-TVP comparison of Figs. 7 and 10, each on a made-up profile of known answer."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from liggghts_drum.analysis.fits import nakagawa
from liggghts_drum.check import Claim, evaluate, quantity, result_of, tvp_rms_rel
from liggghts_drum.scene import dumps_toml, load

SCENE = load(Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes" / "base.toml")
OMEGA = 10 * math.pi / 30
R, D = 0.05, 0.003
RS = 0.0075


def run(tmp_path, v_of_r, *, r_s=RS, vm=None, err=0.001, name="a"):
    d = tmp_path / name
    (d / "analysis").mkdir(parents=True)
    (d / "scene.toml").write_text(dumps_toml(SCENE))
    (d / "run.json").write_text(json.dumps({"status": "ok", "engine": "liggghts"}))
    summary = {"mean_particle_diameter_m": D, "r_s_m": r_s}
    if vm is not None:
        summary["nakagawa"] = {"paper_procedure": {"r0_m": 0.029, "vm_mps": vm}}
    (d / "analysis" / "summary.json").write_text(json.dumps(summary))
    lines = ["r_m,v_t_mps,v_t_err_mps,spin_radps,spin_err_radps,count"]
    for r in np.arange(0.00025, R, 0.0005):
        lines.append(f"{r},{v_of_r(r)},{err},1.0,0.1,100")
    (d / "analysis" / "profile.csv").write_text("\n".join(lines) + "\n")
    return result_of(d)


def test_layer_speed_difference_is_the_outer_layers_fraction_of_rigid_minus_the_seconds(tmp_path):
    def v(r):
        frac = 0.8 if r >= R - D else 0.3 if r >= R - 2 * D else 0.1
        return -OMEGA * r * frac

    res = run(tmp_path, v)
    diff, e = quantity(res, "profile.layer_speed_difference")
    assert diff == pytest.approx(0.5) and 0 < e < 0.02  # 0.001 m/s per slice, six slices a layer
    assert quantity(res, "profile.second_layer_rigid_fraction")[0] == pytest.approx(0.3)
    rigid = run(tmp_path, lambda r: -OMEGA * r, name="rigid")
    assert quantity(rigid, "profile.layer_speed_difference")[0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("steeper", [2.0, 1.0])
def test_gradient_ratio_at_r_s_is_the_slope_above_over_the_slope_below(tmp_path, steeper):
    slope = -15.0

    def v(r):  # continuous at r_s, `steeper` times the slope for r < r_s
        return 0.2 + slope * (r - RS) * (steeper if r < RS else 1.0)

    ratio, e = quantity(run(tmp_path, v, err=1e-4), "profile.gradient_ratio_at_r_s")
    assert ratio == pytest.approx(steeper, rel=1e-6) and e < 0.05


def test_eq1_residual_inside_and_beyond_the_papers_good_fit_range(tmp_path):
    vm = 0.30

    def v(r):  # eq. (1) exactly up to 23 mm, then 0.01 m/s above it
        return float(nakagawa(r, 0.029, vm, OMEGA)) + (0.01 if r > 0.023 else 0.0)

    res = run(tmp_path, v, vm=vm)
    inside, _ = quantity(res, "profile.eq1_rms_inside_over_vm")
    beyond, e = quantity(res, "profile.eq1_rms_beyond_over_vm")
    assert inside == pytest.approx(0.0, abs=1e-9)
    assert beyond == pytest.approx(0.01 / vm) and e > 0


def test_whole_tvp_comparison_and_the_profiles_rule(tmp_path):
    a = run(tmp_path, lambda r: -OMEGA * r, name="a")
    b = run(tmp_path, lambda r: -OMEGA * r + 0.05 * OMEGA * R, name="b", r_s=0.010)
    rms, e = tvp_rms_rel(a, b)
    assert rms == pytest.approx(0.05) and e > 0  # over the slices below the deeper surface (10 mm)
    claim = Claim(
        id="X.shape",
        text="t",
        source="Fig. 10",
        kind="profiles",
        quantity="profile.tvp_rms_rel",
        scenes=("a", "b"),
        reason="r",
        paper=0.1,
        sigmas=2.0,
    )
    assert evaluate(claim, {"a": [a], "b": [b]}).verdict == "pass"
    tight = Claim(**{**claim.__dict__, "paper": 0.04})
    assert evaluate(tight, {"a": [a], "b": [b]}).verdict == "fail"


def test_negative_spins_between_the_layers_and_their_share_of_the_samples(tmp_path):
    d = tmp_path / "n"
    (d / "analysis").mkdir(parents=True)
    (d / "scene.toml").write_text(dumps_toml(SCENE))
    (d / "run.json").write_text(json.dumps({"status": "ok", "engine": "liggghts"}))
    (d / "analysis" / "summary.json").write_text(json.dumps({"mean_particle_diameter_m": D, "r_s_m": RS}))
    lines = ["r_m,v_t_mps,v_t_err_mps,spin_radps,spin_err_radps,count"]
    for r in np.arange(0.04125, R, 0.0005):  # layers of 1,000 samples, troughs of 10 spinning backwards
        trough = abs((R - r) % D - 0.5 * D) < 0.0003
        spin, n = (-2 * OMEGA, 10) if trough else (8 * OMEGA, 1000)
        lines.append(f"{r},{-OMEGA * r},0.001,{spin},{0.5 * OMEGA},{n}")
    (d / "analysis" / "profile.csv").write_text("\n".join(lines) + "\n")
    res = result_of(d)
    low, e = quantity(res, "profile.negative_spin_min_over_omega")
    assert low == pytest.approx(-2.0) and e == pytest.approx(0.5)
    share, _ = quantity(res, "profile.negative_spin_sample_fraction")
    n_trough = sum(1 for line in lines[1:] if line.split(",")[5] == "10")
    n_layer = len(lines) - 1 - n_trough
    assert n_trough > 0 and share == pytest.approx(10 * n_trough / (10 * n_trough + 1000 * n_layer))
