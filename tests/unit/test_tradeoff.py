"""tradeoff: error metrics, Pareto front, variants and choose_model on synthetic results."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from liggghts_drum.errors import InputError
from liggghts_drum.scene import derive, load
from liggghts_drum.selection import choose_model, scene_kind
from liggghts_drum.tradeoff.metrics import PointResult, agrees, compare, p_value
from liggghts_drum.tradeoff.report import markdown, pareto_front
from liggghts_drum.tradeoff.study import QUICK, Design, apply_overrides, build_variants, knob_overrides

SMALL = "reference/third2010/scenes/small.toml"


def point(v, err, *, r=None, spin=None, theta=(30.0, 0.3), wall=((0.9, 0.01), (0.1, 0.01)), count=None):
    r = np.arange(len(v)) * 0.5e-3 + 0.25e-3 if r is None else np.asarray(r)
    v = np.asarray(v, float)
    return PointResult(
        r_m=r,
        v_t=v,
        v_t_err=np.full(len(v), err),
        spin=np.asarray(spin if spin is not None else v * 10),
        spin_err=np.full(len(v), err * 10),
        count=np.asarray(count if count is not None else [100] * len(v), float),
        theta_deg=theta[0],
        theta_err_deg=theta[1],
        wall={"velocity_ratio": wall[0], "spin_ratio": wall[1]},
        omega_radps=1.047,
        wall_speed_mps=0.05,
        cost={},
    )


# ---- metrics -----------------------------------------------------------------------------------


def test_identical_profiles_have_zero_chi2_and_agree():
    a = point(np.linspace(-0.05, 0.1, 40), 0.002)
    m = compare(a, a)
    assert m["tvp"]["n"] == 40 and m["tvp"]["chi2"] == 0 and m["tvp"]["p"] == pytest.approx(1.0)
    assert all(agrees(m[q]) for q in m)


def test_a_shift_of_three_combined_sigmas_is_detected():
    v = np.linspace(-0.05, 0.1, 40)
    err = 0.002
    shift = 3 * math.sqrt(2) * err  # 3 combined sigmas
    m = compare(point(v + shift, err), point(v, err))
    assert m["tvp"]["chi2_red"] == pytest.approx(9.0)
    assert m["tvp"]["max_abs_z"] == pytest.approx(3.0)
    assert not agrees(m["tvp"])
    # widened error bars (tolerance 3) make the same difference acceptable
    assert agrees(m["tvp"], tolerance=3.5)
    assert m["tvp"]["rms_rel"] == pytest.approx(shift / 0.05)


def test_noise_at_the_stated_error_bars_agrees():
    rng = np.random.default_rng(3)
    v = np.linspace(-0.05, 0.1, 60)
    err = 0.003
    p = [
        compare(point(v + rng.normal(0, err, 60), err), point(v + rng.normal(0, err, 60), err))["tvp"]["p"]
        for _ in range(200)
    ]
    frac = np.mean(np.array(p) >= 0.05)
    assert 0.9 < frac < 0.99  # a calibrated test rejects ~5 % of true nulls


def test_bins_are_matched_by_radius_and_sparse_bins_dropped():
    ref = point([0.0, 0.01, 0.02, 0.03], 0.001, r=[0.25e-3, 0.75e-3, 1.25e-3, 1.75e-3])
    var = point([0.01, 0.02, 0.03, 9.0], 0.001, r=[0.75e-3, 1.25e-3, 1.75e-3, 2.25e-3])
    m = compare(var, ref)
    assert m["tvp"]["n"] == 3 and m["tvp"]["chi2"] == 0
    sparse = point([0.0, 0.01, 0.02, 0.5], 0.001, r=ref.r_m, count=[100, 100, 100, 1])
    assert compare(sparse, ref)["tvp"]["n"] == 3  # the 1-sample bin is below 5 % of the maximum


def test_theta_and_wall_use_their_own_errors():
    ref = point([0.0] * 5, 0.001, theta=(30.0, 0.3), wall=((0.9, 0.01), (0.1, 0.01)))
    var = point([0.0] * 5, 0.001, theta=(31.2, 0.4), wall=((0.9, 0.01), (0.1, 0.01)))
    m = compare(var, ref)
    assert m["theta"]["max_abs_z"] == pytest.approx(1.2 / 0.5)
    assert m["wall"]["chi2"] == 0 and m["wall"]["n"] == 2


def test_p_value_with_tolerance():
    assert p_value(9.0, 1) < 0.01
    assert p_value(9.0, 1, tolerance=3.0) == pytest.approx(p_value(1.0, 1))
    assert math.isnan(p_value(float("nan"), 3))


# ---- Pareto front ------------------------------------------------------------------------------


def test_pareto_front_marks_the_non_dominated_points():
    costs = [1.0, 2.0, 3.0, 2.5, 0.5, float("nan")]
    errs = [5.0, 2.0, 1.0, 3.0, 9.0, 0.1]
    assert pareto_front(costs, errs) == [True, True, True, False, True, False]


def test_pareto_front_ties_and_duplicates():
    assert pareto_front([1.0, 1.0], [2.0, 2.0]) == [True, True]  # neither strictly better
    assert pareto_front([1.0, 1.0], [2.0, 3.0]) == [True, False]


# ---- variants ----------------------------------------------------------------------------------


def test_variants_are_one_knob_at_a_time_and_unique():
    s = load(SMALL)
    vs = build_variants(s, QUICK)
    ref, rep = vs[0].scene, vs[1].scene
    assert vs[0].knob == "reference" and rep.run.dt_fraction == pytest.approx(1 / 50)
    assert ref.run.seed != rep.run.seed and ref.run.revolutions == 2 * rep.run.revolutions
    assert len({v.digest for v in vs}) == len(vs)
    kn = next(v for v in vs if v.name == "kn_x1/4").scene
    assert kn.contact.kn_npm == pytest.approx(s.contact.kn_npm / 4) and kn.contact.kt_npm == pytest.approx(
        s.contact.kt_npm / 4
    )
    assert kn.run.dt_fraction == rep.run.dt_fraction and kn.run.seed == rep.run.seed


def test_a_slice_keeps_the_fill_level():
    s = load(SMALL)
    sl = apply_overrides(s, knob_overrides(s, {"slice_dp": 8}))
    assert sl.drum.length_m == pytest.approx(8 * 0.004)
    assert derive(sl).fill_level == pytest.approx(derive(s).fill_level, rel=0.01)
    with pytest.raises(InputError):
        knob_overrides(s, {"no_such_knob": 1})


# ---- choose_model ------------------------------------------------------------------------------


def _row(name, knob, params, rate, chi2):
    r = {"variant": name, "knob": knob, "params": params, "status": "done", "particle_steps_per_cpu_s": rate}
    for q, (c, n) in chi2.items():
        r[f"{q}_chi2"], r[f"{q}_n"] = c, n
    return r


GOOD = {"tvp": (30.0, 30), "spin": (28.0, 30), "theta": (0.5, 1), "wall": (1.0, 2)}
BAD_TVP = {**GOOD, "tvp": (90.0, 30)}


def study_for(scene, rows):
    return {
        "kind": scene_kind(scene),
        "source": "synthetic",
        "rows": [_row("reference", "reference", {}, 5e6, {})] + rows,
    }


def test_choose_model_picks_the_cheapest_variant_within_tolerance():
    s = load(SMALL)  # dt/30 as written
    study = study_for(
        s,
        [
            _row("dt_1/20", "dt", {"dt_fraction": 1 / 20}, 5e6, GOOD),
            _row("dt_1/10", "dt", {"dt_fraction": 1 / 10}, 5e6, BAD_TVP),  # cheapest, but fails the TVP
            _row("combo", "combined", {"dt_fraction": 1 / 20, "kn_factor": 0.25}, 5e6, GOOD),
            _row("window", "window", {"revolutions": 0.5}, 5e6, GOOD),  # never selectable
        ],
    )
    new, ev = choose_model(s, 1.0, study)
    assert ev["chosen"] == "combo"
    assert new.run.dt_fraction == pytest.approx(1 / 20) and new.contact.kn_npm == pytest.approx(s.contact.kn_npm / 4)
    assert new.run.revolutions == s.run.revolutions
    assert ev["predicted_speedup"] == pytest.approx(
        (derive(s).n_particles / derive(s).dt_s) / (derive(new).n_particles / derive(new).dt_s)
    )
    rejected = {c["variant"]: c.get("rejected", "") for c in ev["candidates"]}
    assert "tvp" in rejected["dt_1/10"] and "window" not in rejected
    # a wider tolerance lets the cheaper dt_1/10 through (chi2/n = 3 -> 0.75 at tolerance 2)
    assert choose_model(s, 2.0, study)[1]["chosen"] == "dt_1/10"


def test_choose_model_keeps_the_scene_without_a_matching_study_or_a_cheaper_variant():
    s = load(SMALL)
    other = {
        **study_for(s, [_row("dt_1/20", "dt", {"dt_fraction": 1 / 20}, 5e6, GOOD)]),
        "kind": {**scene_kind(s), "shape": "clump"},
    }
    new, ev = choose_model(s, 1.0, [other])
    assert new is s and ev["chosen"] is None and "no tradeoff study" in ev["reason"]
    finer = study_for(s, [_row("dt_1/40", "dt", {"dt_fraction": 1 / 40}, 5e6, GOOD)])
    new, ev = choose_model(s, 1.0, finer)
    assert new is s and ev["chosen"] is None and "cheaper" in ev["reason"]


def test_choose_model_charges_the_measured_cost_per_particle_step():
    s = load(SMALL)
    study = study_for(
        s,
        [
            _row("mesh", "wall", {"facets": 120}, 1.25e6, GOOD),  # 4x dearer per step
            _row("dt_1/20", "dt", {"dt_fraction": 1 / 20}, 5e6, GOOD),
        ],
    )
    new, ev = choose_model(s, 1.0, study)
    assert ev["chosen"] == "dt_1/20"
    mesh = next(c for c in ev["candidates"] if c["variant"] == "mesh")
    assert mesh["predicted_speedup"] == pytest.approx(0.25)
    with pytest.raises(InputError):
        choose_model(s, 0.0, study)


def test_markdown_table_lists_every_variant():
    rows = [
        {"variant": "a", "knob": "dt", "status": "pending"},
        {
            "variant": "b",
            "knob": "dt",
            "status": "done",
            "cpu_s_per_sim_s": 2.0,
            "speedup_cpu": 3.0,
            "speedup_particle_steps": 3.1,
            "tvp_rms_rel": 0.01,
            "tvp_tol_needed": 0.8,
            "tvp_pareto": True,
            "tvp_agrees_calibrated": True,
        },
    ]
    md = markdown(rows)
    assert "| a | dt | pending" in md and "| **0.80** |" in md and md.count("| not spin, theta, wall |") == 1
    assert "| none |" in md  # no "agrees" key at all: no quantity within the block-error bars
    assert len([line for line in md.splitlines() if line.startswith("|")]) == 4


_ = Design


def test_profile_points_closer_than_a_diameter_count_as_fewer_independent_points():
    v = np.linspace(-0.05, 0.1, 40)
    a, b = point(v + 1.5 * math.sqrt(2) * 0.002, 0.002), point(v, 0.002)  # 1.5 combined sigmas
    a.diameter_m = b.diameter_m = 4e-3  # 8 slices of 0.5 mm per diameter
    m = compare(a, b)["tvp"]
    assert m["n"] == 40 and m["n_eff"] == pytest.approx(5.0)
    assert m["chi2_eff"] == pytest.approx(m["chi2_red"] * 5.0)
    assert m["p"] == pytest.approx(p_value(m["chi2_eff"], 5.0))
    # the same z's over 40 independent points would be a far stronger rejection
    assert p_value(m["chi2"], 40) < 1e-4 < m["p"] < 0.05


def test_choose_model_skips_or_flags_a_study_of_another_drum_size():
    s = load(SMALL)  # D/d_p = 15
    study = {**study_for(s, [_row("dt_1/20", "dt", {"dt_fraction": 1 / 20}, 5e6, GOOD)]), "d_over_dp": 33.3}
    new, ev = choose_model(s, 1.0, study)
    assert new is s and ev["chosen"] is None and "kind and size" in ev["reason"] and ev["studies_skipped"]
    new, ev = choose_model(s, 1.0, study, max_size_ratio=None)
    assert ev["chosen"] == "dt_1/20" and "another size" in ev["warning"]
    assert "warning" not in choose_model(s, 1.0, {**study, "d_over_dp": 15.0})[1]


def test_choose_model_widens_the_tolerance_by_the_study_calibration():
    s = load(SMALL)
    study = study_for(s, [_row("dt_1/10", "dt", {"dt_fraction": 1 / 10}, 5e6, BAD_TVP)])
    assert choose_model(s, 1.0, study)[1]["chosen"] is None
    assert choose_model(s, 1.0, {**study, "calibration": {"tvp": 2.0}})[1]["chosen"] == "dt_1/10"


def test_calibration_is_the_widening_the_replicates_need():
    from liggghts_drum.tradeoff.report import calibration

    rows = [
        {"knob": "replicate", "tvp_tol_needed": 0.6},
        {"knob": "replicate", "tvp_tol_needed": 1.3},
        {"knob": "dt", "tvp_tol_needed": 5.0},
        {"knob": "skin", "tvp_tol_needed": 1.1},
    ]
    cal = calibration(rows)
    assert cal["tvp"] == pytest.approx(1.3) and math.isnan(cal["spin"])
    from liggghts_drum.tradeoff.metrics import tolerance_needed

    m = {"chi2_eff": 3.841458820694124 * 4, "n_eff": 1}  # twice the 95 % bound in sigma
    assert tolerance_needed(m) == pytest.approx(2.0)


def test_choose_model_applies_the_variant_as_tested_and_no_periodic_slice_to_capped_ends():
    s = load(SMALL)  # dt/30, periodic
    study = {
        **study_for(
            s,
            [
                _row("kn_x1/16", "kn", {"kn_factor": 1 / 16}, 5e6, GOOD),
                _row("slice_2dp", "axial", {"slice_dp": 3.5}, 5e6, GOOD),
            ],
        ),
        "reference_settings": {"dt_fraction": 1 / 50, "end_caps": "periodic"},
    }
    new, ev = choose_model(s, 1.0, study)
    assert ev["chosen"] == "kn_x1/16"
    assert new.run.dt_fraction == pytest.approx(1 / 50)  # the reference's dt/t_col, as the variant ran
    assert ev["predicted_speedup"] == pytest.approx(4 * 30 / 50)
    capped = apply_overrides(s, {"drum.end_caps": "flat"})
    _, ev = choose_model(capped, 1.0, {**study, "kind": scene_kind(capped)})
    rej = {c["variant"]: c.get("rejected", "") for c in ev["candidates"]}
    assert "flat ends" in rej["slice_2dp"]


def test_a_published_study_keeps_each_variant_analysis_and_measures_new_quantities_from_it(tmp_path):
    import json as _json

    from liggghts_drum.scene import dumps_toml
    from liggghts_drum.scene import load as load_scene
    from liggghts_drum.tradeoff.cli import POINTS, publish, requantify

    scene = load_scene(Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes" / "f26_mu0.7.toml")
    src, rows = tmp_path / "study", []
    for name, digest, slip_factor in (("reference", "aaa", 0.63), ("slice_dt_1/10", "bbb", 0.60)):
        d = src / digest
        (d / "analysis").mkdir(parents=True)
        (d / "scene.toml").write_text(dumps_toml(scene))
        (d / "run.json").write_text(_json.dumps({"status": "ok", "engine": "liggghts", "cpu_s": 1.0}))
        (d / "analysis" / "summary.json").write_text(_json.dumps({"angle_of_repose_deg": 22.6}))
        omega = 10 * math.pi / 30
        (d / "analysis" / "profile.csv").write_text(
            "r_m,v_t_mps,v_t_err_mps,spin_radps,spin_err_radps,count\n"
            + "".join(f"{r},{-omega * r * slip_factor},0.001,6.0,0.1,50\n" for r in (0.0475, 0.048, 0.0485))
        )
        rows.append(
            {
                "variant": name,
                "knob": "reference" if name == "reference" else "combined",
                "digest": digest,
                "status": "done",
                "quantities": {},
            }
        )
    (src / "tradeoff.json").write_text(_json.dumps({"rows": rows}))
    dest = tmp_path / "docs"
    publish(src, dest)
    assert (dest / POINTS / "slice_dt_1_10" / "profile.csv").exists() and (
        dest / POINTS / "reference" / "record.json"
    ).exists()
    study = requantify(dest)
    got = {r["variant"]: r["quantities"]["profile.wall_layer_slip"][0] for r in study["rows"]}
    assert got["reference"] == pytest.approx(0.37) and got["slice_dt_1/10"] == pytest.approx(0.40)
    assert _json.loads((dest / "tradeoff.json").read_text())["rows"][1]["quantities"] == study["rows"][1]["quantities"]


def test_every_shipped_study_with_points_is_measured_by_the_current_claims(tmp_path):
    """The quantities of each shipped study that keeps its points are what the code measures now.

    A claim quantity added to values.toml must be measured again on the studies' own profiles
    (``tradeoff.cli.requantify``), or the planner reads "not measured by the study" and runs a point
    as written for want of a number it has; five of nine family studies lacked issue 22's.
    """
    import shutil

    from liggghts_drum import data
    from liggghts_drum.tradeoff.cli import POINTS, requantify

    studies = [f.parent for f in data.study_files() if (f.parent / POINTS).is_dir()]
    assert len(studies) >= 9  # the paper's family studies
    stale = {}
    for src in studies:
        shipped = json.loads((src / "tradeoff.json").read_text())
        copy = Path(shutil.copytree(src, tmp_path / src.name, ignore=shutil.ignore_patterns("figures")))
        now = requantify(copy)
        for a, b in zip(shipped["rows"], now["rows"]):
            if a["quantities"] != b["quantities"]:
                stale[f"{src.name}/{a['variant']}"] = sorted(set(b["quantities"]) ^ set(a["quantities"]))
    assert not stale, stale
