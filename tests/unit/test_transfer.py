"""Evidence that transfers (issue 21): the groups, the bias model, and model selection outside the families.

Synthetic studies with a known bias law test the fit, its interval and its leave-one-out coverage;
selection is tested on both sides of every refusal (outside the measured range, conditions the study
held fixed, a label need, no evidence) and on the rule that a family study still wins where it exists.
"""

import copy
import json
import math

import numpy as np
import pytest

from liggghts_drum import biasmodel, data, groups
from liggghts_drum.errors import InputError
from liggghts_drum.scene import load
from liggghts_drum.selection import choose, load_study, parse_accuracy, user_study_files
from liggghts_drum.tradeoff import transfer

PAPER = data.scenes_dir()


# --- groups -------------------------------------------------------------------------------------------


def test_groups_of_the_paper_base_case():
    g = groups.of_scene(load(PAPER / "base.toml"))
    assert g["d_over_dp"] == pytest.approx(100 / 3)
    assert g["length_over_dp"] == pytest.approx(152 / 3)
    # Fr = Omega^2 R / g at 10 rpm, R = 50 mm
    assert g["froude"] == pytest.approx((10 * 2 * math.pi / 60) ** 2 * 0.05 / 9.81)
    assert (g["mu_p"], g["mu_w"], g["lifters"], g["clump"], g["db_ratio"]) == (0.7, 0.7, 0.0, 0.0, 1.0)
    assert g["stiffness"] == pytest.approx(2000 / (2500 * 9.81 * 0.003**2))


def test_wall_friction_is_its_own_group():
    g = groups.of_scene(load(PAPER / "clumps_mu0.7.toml").replace(**{"drum.mu_wall": 0.3}))
    assert (g["mu_p"], g["mu_w"], g["clump"]) == (0.7, 0.3, 1.0)


@pytest.mark.parametrize(
    "given",
    [
        {"d_over_dp": 20, "froude": 0.05, "fill": 0.3},
        {"d_over_dp": 50, "froude": 0.02, "fill": 0.3, "length_over_dp": 14, "mu_p": 0.3, "mu_w": 0.6},
        {"d_over_dp": 21, "froude": 0.008, "fill": 0.25, "db_ratio": 0.4},
    ],
)
def test_scene_of_groups_gives_those_groups_back(given):
    g = groups.of_scene(groups.scene_of("p", **given))
    for key, v in given.items():
        if key == "d_over_dp" and "db_ratio" in given:  # D/d_p of a clump is over its big sphere
            assert g[key] > v
            continue
        assert g[key] == pytest.approx(v, rel=2e-3)  # the rpm is kept to 4 figures


def test_committed_transfer_scenes_are_the_points_groups():
    for pt in transfer.spec():
        assert load(transfer.scene_file(pt.name)).digest() == pt.scene().digest(), pt.name


# --- the bias model on synthetic points ------------------------------------------------------------------


def _study(name, g, bias_theta, err=0.05, role="fit", tvp=(0.03, 0.02), cpu=(1000.0, 80.0)):
    """A family study whose two twins sit at ``bias_theta`` from the reference's θ."""
    ref = {"summary.angle_of_repose_deg": [30.0, err], "summary.wall.velocity_ratio": [0.9, 0.001]}
    row = lambda v, seed: {  # noqa: E731
        "variant": "slice_10dp+dt_1/10" + seed,
        "knob": "combined",
        "params": dict(biasmodel.KNOB),
        "status": "done",
        "cpu_s": cpu[1],
        "particle_steps": 1e8,
        "tvp_rms_rel": tvp[0],
        "tvp_sigma_rel": tvp[1],
        "quantities": {"summary.angle_of_repose_deg": [30.0 + v, err], "summary.wall.velocity_ratio": [0.9, 0.001]},
    }
    return {
        "scene": name,
        "source": f"synthetic/{name}/tradeoff.json",
        "design": "family",
        "kind": {"shape": "sphere", "lifters": False, "fill": "low", "low_wall_friction": False},
        "d_over_dp": g["d_over_dp"],
        "groups": g,
        "transfer_role": role,
        "rows": [
            {
                "variant": "reference",
                "knob": "reference",
                "status": "done",
                "cpu_s": cpu[0],
                "particle_steps": 1e9,
                "quantities": ref,
            },
            row(bias_theta, ""),
            row(bias_theta, "_seed2"),
        ],
    }


def _groups(length_over_dp, d_over_dp=25.0, **kw):
    base = groups.of_scene(load(PAPER / "small.toml"))
    return {**base, "length_over_dp": length_over_dp, "d_over_dp": d_over_dp, "fill": 0.3, **kw}


def test_point_of_a_study_is_mean_twin_minus_reference():
    st = _study("a", _groups(20), 0.4, err=0.1)
    p = biasmodel.point_of(st)
    b, s = p.bias["summary.angle_of_repose_deg"]
    assert b == pytest.approx(0.4)
    assert s == pytest.approx(math.sqrt(2 * 0.1**2 / 4 + 0.1**2))  # mean of two twins, and the reference's
    assert p.bias["tvp_bias_rel"][0] == pytest.approx(math.sqrt(0.03**2 - 0.02**2))
    assert p.cpu_per_particle_step == pytest.approx((80 / 1e8) / (1000 / 1e9))


def test_point_of_refuses_what_is_not_a_measured_point():
    st = _study("a", _groups(20), 0.4)
    assert biasmodel.point_of({**st, "groups": None}) is None
    assert biasmodel.point_of({**st, "design": "base"}) is None
    assert biasmodel.point_of({**st, "rows": st["rows"][:1]}) is None  # no twins


def _law(length_over_dp):  # a bias that grows with the ends' share, as the slice's should
    return 0.05 + 3.0 / length_over_dp


def test_fit_recovers_a_known_law_and_its_interval_holds_out_of_sample():
    rng = np.random.default_rng(3)
    lengths = np.linspace(12, 60, 30)
    pts = [
        biasmodel.point_of(_study(f"p{i}", _groups(L), _law(L) + rng.normal(0, 0.05), err=0.05 * math.sqrt(2 / 3)))
        for i, L in enumerate(lengths)
    ]
    f = biasmodel.fit(pts, "summary.angle_of_repose_deg", ("end",))
    assert f.beta[0] == pytest.approx(0.05, abs=0.06) and f.beta[1] == pytest.approx(3.0, abs=0.8)
    assert f.tau < 0.05  # no scatter beyond the stated errors
    assert biasmodel.best_form(pts, "summary.angle_of_repose_deg") == ("end",)
    # out of sample: fresh points from the same law fall in the 90 % interval about 90 % of the time
    hits = 0
    for L in rng.uniform(12, 60, 200):
        mean, sd = f.predict(_groups(L))
        hits += abs(_law(L) + rng.normal(0, 0.05) - mean) <= f.half_width(sd, 0.05**2)
    assert 0.8 <= hits / 200 <= 0.98
    loo = biasmodel.validate(pts, "summary.angle_of_repose_deg")
    assert len(loo) == 30 and 0.75 <= sum(r["covered"] for r in loo) / 30 <= 1.0


def test_fit_finds_the_scatter_its_errors_do_not_explain():
    rng = np.random.default_rng(5)
    pts = [biasmodel.point_of(_study(f"p{i}", _groups(20 + i), rng.normal(0.2, 0.3), err=0.01)) for i in range(25)]
    f = biasmodel.fit(pts, "summary.angle_of_repose_deg", ())
    assert 0.15 < f.tau < 0.5
    assert biasmodel.best_form(pts, "summary.angle_of_repose_deg") == ()  # no feature pays for itself


def test_a_bias_of_two_groups_without_the_end_term_is_found():
    # test set 1's miss: a fast drum with a slippery wall; "end + one" could not express it
    rng = np.random.default_rng(11)
    pts = []
    for i in range(24):
        fr, mu_w = float(np.exp(rng.uniform(np.log(0.005), np.log(0.1)))), float(rng.uniform(0.3, 0.7))
        law = -0.8 * math.log(fr / 0.005) + 2.0 * (mu_w - 0.5)
        g = _groups(float(rng.uniform(14, 50)), froude=fr, mu_w=mu_w)
        pts.append(biasmodel.point_of(_study(f"p{i}", g, law + rng.normal(0, 0.05), err=0.05)))
    assert ("froude", "mu_w") in biasmodel.FORMS
    assert biasmodel.best_form(pts, "summary.angle_of_repose_deg") == ("froude", "mu_w")
    f = biasmodel.fit(pts, "summary.angle_of_repose_deg", ("froude", "mu_w"))
    assert f.beta[1] == pytest.approx(-0.8, abs=0.1) and f.beta[2] == pytest.approx(2.0, abs=0.4)
    model = biasmodel.BiasModel(pts, fits={"summary.angle_of_repose_deg": f})
    assert model.interpolated(pts[0].groups) == ["froude", "mu_w"]  # each feature names its group


def test_too_few_points_give_no_fit():
    pts = [biasmodel.point_of(_study("a", _groups(20), 0.1))]
    assert biasmodel.fit(pts, "summary.angle_of_repose_deg", ("end",)) is None


def test_test_points_are_never_fitted():
    studies = [_study(f"p{i}", _groups(20 + 2 * i), 0.1) for i in range(6)]
    studies.append(_study("held", _groups(25), 5.0, role="test"))
    m = biasmodel.BiasModel.from_studies(studies)
    assert "held" not in [p.name for p in m.points]
    assert m.predict(_groups(25))["summary.angle_of_repose_deg"].mean == pytest.approx(0.1, abs=1e-6)


def test_ranges_and_outside():
    studies = [_study(f"p{i}", _groups(20 + 10 * i, d_over_dp=20 + 5 * i), 0.1) for i in range(4)]
    m = biasmodel.BiasModel.from_studies(studies)
    assert m.ranges()["length_over_dp"] == (20, 50)
    assert m.outside(_groups(30, d_over_dp=25)) == []
    (bad,) = m.outside(_groups(30, d_over_dp=80))
    assert bad.startswith("d_over_dp = 80") and "20..35" in bad


# --- selection outside the families --------------------------------------------------------------------------


def _transfer_studies():
    """Synthetic transfer points around small.toml's groups: L 20..60 d_p, D/d_p 15..30."""
    return [_study(f"t{i}", _groups(20 + 8 * i, d_over_dp=15 + 3 * i), 0.05 + 0.01 * i) for i in range(6)]


def _user_scene(**over):
    """small.toml with end caps, long enough for the slice to pay, D/d_p 22 (a kind no family study has)."""
    s = load(PAPER / "small.toml").replace(
        **{"drum.end_caps": "flat", "drum.length_m": 0.004 * 40, "particles.count": None, "particles.fill_level": 0.3}
    )
    return s.replace(**over) if over else s


def test_bias_model_chooses_the_slice_with_its_evidence():
    scene = _user_scene()
    needs = parse_accuracy("theta_deg=1.5,wall=0.05,tvp=0.1")
    chosen, m = choose(scene, needs, _transfer_studies(), transfer=True)
    assert m["name"] == "slice_10dp+dt_1/10" and m["evidence"] == "transfer"
    assert chosen.drum.end_caps == "periodic" and chosen.run.dt_fraction == 0.1
    a = m["adequacy"]["accuracy.theta_deg"]
    assert a["adequate"] and a["interval"][0] <= a["bias"] <= a["interval"][1] and a["bound"] <= 0.5
    assert m["nearest"] and m["fitting_set"] == [f"t{i}" for i in range(6)]
    assert m["predicted_speedup"] > 5
    # without transfer (the campaign, the slip map): as written, as before
    same, m2 = choose(scene, needs, _transfer_studies(), transfer=False)
    assert same.digest() == scene.digest() and m2["name"] == "as written"


def test_the_cheaper_knob_that_is_adequate_wins():
    """Slice + dt off by 2 degrees in θ, dt alone by 0.05: dt_1/10 is chosen, ~3x cheaper."""
    studies = []
    for st in _transfer_studies():
        st["rows"] = [r for r in st["rows"] if r["knob"] == "reference"] + [
            {**r, "quantities": {**r["quantities"], "summary.angle_of_repose_deg": [32.0, 0.05]}}
            for r in st["rows"]
            if r["knob"] == "combined"
        ]
        dt = copy.deepcopy(st["rows"][1])
        dt.update(variant="dt_1/10", knob="dt", params={"dt_fraction": 0.1}, cpu_s=300.0, particle_steps=3.3e8)
        dt["quantities"]["summary.angle_of_repose_deg"] = [30.05, 0.05]
        st["rows"].append(dt)
        studies.append(st)
    scene = _user_scene()
    chosen, m = choose(scene, parse_accuracy("theta_deg=1.5"), studies, transfer=True)
    assert m["name"] == "dt_1/10" and chosen.drum.end_caps == "flat" and chosen.run.dt_fraction == 0.1
    assert 2.5 < m["predicted_speedup"] < 3.5
    assert "not adequate" in m["knobs"]["slice_10dp+dt_1/10"]["why"]


def test_outside_the_measured_range_is_refused_naming_the_group():
    scene = _user_scene(**{"drum.diameter_m": 0.004 * 60})  # D/d_p 60, measured 15..30
    chosen, m = choose(scene, parse_accuracy("theta_deg=1.5"), _transfer_studies(), transfer=True)
    assert chosen.digest() == scene.digest() and m["name"] == "as written"
    assert any(o.startswith("d_over_dp = 60") and "15..30" in o for o in m["outside"])
    assert "outside the transfer study's range" in m["why"]


@pytest.mark.parametrize(
    "over, word",
    [
        ({"drum.wall": "mesh"}, "drum.wall"),
        ({"run.dt_fraction": 0.05}, "dt_fraction"),
        ({"engine.name": "numpy"}, "engine"),
    ],
)
def test_conditions_the_study_held_fixed_are_refused(over, word):
    scene = _user_scene(**over)
    _, m = choose(scene, parse_accuracy("theta_deg=1.5"), _transfer_studies(), transfer=True)
    assert m["name"] == "as written" and any(word in o for o in m["outside"])


def test_a_need_the_bias_model_does_not_predict_keeps_the_scene():
    scene = _user_scene()
    _, m = choose(scene, parse_accuracy("spin=1"), _transfer_studies(), transfer=True)  # synthetic: no spin
    assert m["name"] == "as written" and "not predicted" in m["why"]


def test_an_accuracy_tighter_than_the_interval_keeps_the_scene():
    _, m = choose(_user_scene(), parse_accuracy("theta_deg=0.01"), _transfer_studies(), transfer=True)
    assert m["name"] == "as written" and "not adequate" in m["why"]


def test_no_evidence_at_all_runs_as_written():
    scene = _user_scene()
    chosen, m = choose(scene, parse_accuracy("theta_deg=1.5"), [], transfer=True)
    assert chosen.digest() == scene.digest() and m["name"] == "as written"


def test_a_family_study_of_the_kind_and_size_still_wins():
    scene = _user_scene()
    fam = _study("fam", groups.of_scene(scene), 3.0)  # its twins: 3 degrees off, so not adequate
    fam.pop("transfer_role")
    fam["kind"] = __import__("liggghts_drum.selection", fromlist=["scene_kind"]).scene_kind(scene)
    fam["d_over_dp"] = groups.of_scene(scene)["d_over_dp"]
    _, m = choose(scene, parse_accuracy("theta_deg=1.5"), [fam, *_transfer_studies()], transfer=True)
    assert m["name"] == "as written" and m.get("evidence") != "transfer"
    assert any(r["study"].startswith("synthetic/fam") for r in m["rejected"])


@pytest.mark.parametrize("group, factor", [("length_over_dp", 1.8), ("froude", 3.3), ("length_over_dp", 1.2)])
def test_a_family_study_reaches_only_drums_of_its_length_and_froude_number(group, factor):
    # T2_D26 (test set 2): the paper's 51 d_p, Fr 0.0056 study, taken on D/d_p alone, let the slice
    # through for a 28 d_p drum at Fr 0.018, and it read theta 1.86 deg off against 0.35 allowed
    scene = _user_scene()
    g = groups.of_scene(scene)
    fam = _study("fam", {**g, group: g[group] * factor}, 0.0)  # twins: no bias at all, adequate
    fam.pop("transfer_role")
    fam["kind"] = __import__("liggghts_drum.selection", fromlist=["scene_kind"]).scene_kind(scene)
    fam["d_over_dp"] = g["d_over_dp"]
    _, m = choose(scene, parse_accuracy("theta_deg=1.5"), [fam], transfer=True)
    if factor > 1.5:
        assert m["name"] == "as written" and not m["family_evidence"]
        assert any("study drum differs" in r["why"] and r["study"].startswith("synthetic/fam") for r in m["rejected"])
    else:
        assert m["name"] != "as written" and m["family_evidence"]


def test_transfer_points_are_not_family_evidence():
    scene = _user_scene()
    pt = _study("pt", groups.of_scene(scene), 3.0)
    pt["kind"] = __import__("liggghts_drum.selection", fromlist=["scene_kind"]).scene_kind(scene)
    _, m = choose(scene, parse_accuracy("theta_deg=1.5"), [pt], transfer=False)
    assert m["name"] == "as written" and m["rejected"] == []


# --- users' own studies ------------------------------------------------------------------------------------


def test_user_study_folders(tmp_path, monkeypatch):
    good = tmp_path / "mine" / "drum150"
    good.mkdir(parents=True)
    (good / "tradeoff.json").write_text(json.dumps(_study("u", _groups(30), 0.1)))
    assert user_study_files([tmp_path / "mine"]) == [good / "tradeoff.json"]
    monkeypatch.setenv("LIGGGHTS_DRUM_STUDIES", str(tmp_path / "mine"))
    assert user_study_files() == [good / "tradeoff.json"]
    with pytest.raises(InputError, match="does not exist"):
        user_study_files([tmp_path / "nowhere"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="holding tradeoff.json"):
        user_study_files([tmp_path / "empty"])


@pytest.mark.parametrize("text", ["{not json", "[1, 2]", '{"rows": []}'])
def test_a_broken_study_is_one_line_naming_the_file(tmp_path, text):
    f = tmp_path / "tradeoff.json"
    f.write_text(text)
    with pytest.raises(InputError) as exc:
        load_study(f)
    assert str(f) in exc.value.one_line() and "\n" not in exc.value.one_line()


def test_shipped_studies_carry_their_groups_and_transfer_points_their_role():
    for f in data.study_files():
        st = load_study(f)
        if st.get("design") != "family":
            continue
        assert "groups" in st, f
        if f.parent.parent.name == data.TRANSFER:
            assert st.get("transfer_role") in biasmodel.ROLES, f
        else:
            assert "transfer_role" not in st, f


def test_ensure_groups_adds_them_once(tmp_path):
    src = data.studies_dir() / "slip_family"
    dst = tmp_path / "slip_family"
    (dst / "points" / "reference").mkdir(parents=True)
    st = copy.deepcopy(load_study(src))
    st.pop("groups")
    (dst / "tradeoff.json").write_text(json.dumps(st))
    ref = src / "points" / "reference" / "scene.toml"
    (dst / "points" / "reference" / "scene.toml").write_text(ref.read_text())
    assert transfer.ensure_groups(dst / "tradeoff.json", "test")
    again = json.loads((dst / "tradeoff.json").read_text())
    assert again["groups"] == load_study(src)["groups"] and again["transfer_role"] == "test"
    assert not transfer.ensure_groups(dst / "tradeoff.json", "test")


# --- studies on demand -------------------------------------------------------------------------------------


def test_plan_studies_groups_by_kind_and_size_and_counts_the_break_even():
    from liggghts_drum.selection import plan_studies, predicted_cost

    a = _user_scene(**{"contact.mu_p": 0.6})
    b = _user_scene(**{"contact.mu_p": 0.8})
    low = _user_scene(**{"contact.mu_p": 0.4})  # low wall friction: another kind
    far = _user_scene(**{"drum.diameter_m": 0.004 * 40})  # D/d_p 40 against 15: another size
    models = [{"name": "as written", "family_evidence": False}] * 4
    plans = plan_studies([a, b, low, far], models)
    by_rep = {p.scene.name: p for p in plans}
    assert len(plans) == 3
    pair = next(p for p in plans if len(p.points) == 2)
    assert set(pair.points) == {a.name, b.name}
    assert pair.as_written == pytest.approx(predicted_cost(a) + predicted_cost(b))
    assert pair.pays  # two runs of a kind: the study's as-written run is one of them
    assert not next(p for p in plans if p.points == (low.name,)).pays  # one run never pays
    assert far.name in by_rep or any(far.name in p.points for p in plans)
    # a point with family evidence, or reduced already, or periodic, is not planned
    assert plan_studies([a], [{"name": "as written", "family_evidence": True}]) == []
    assert plan_studies([a], [{"name": "slice_10dp+dt_1/10"}]) == []
    assert plan_studies([load(PAPER / "small.toml")], models[:1]) == []


def test_sweep_dry_run_prints_the_studies_on_demand_and_writes_nothing(tmp_path):
    import sys

    from proc import run

    (tmp_path / "base.toml").write_text(
        'name = "od"\n[drum]\ndiameter_m = 0.06\nlength_m = 0.12\nend_caps = "flat"\n'
        "[particles]\nfill_level = 0.25\ndiameter_m = 0.004\n[run]\nrevolutions = 3.0\n"
    )
    (tmp_path / "s.toml").write_text(
        '[sweep]\nname = "od"\nworkspace = "ws"\nbase = "base.toml"\n[sweep.product]\n"contact.mu_p" = [0.6, 0.8]\n'
    )
    res = run(
        [sys.executable, "-m", "liggghts_drum", "sweep", tmp_path / "s.toml", "-o", tmp_path / "ws"]
        + ["--accuracy", "wall=0.05", "--dry-run"],
        cwd=tmp_path,
    )
    (line,) = [ln for ln in res.stdout.splitlines() if ln.startswith("study on demand:")]
    assert "for 2 point(s)" in line and "would run first" in line
    assert not (tmp_path / "ws" / "studies").exists() and not (tmp_path / "ws" / "studies_work").exists()


def test_the_evidence_run_json_gets_names_bias_interval_nearest_and_groups(tmp_path):
    """What ``run --accuracy`` writes before the run (model_selection.json, copied into run.json)."""
    from liggghts_drum.selection import select_model
    from liggghts_drum.workflow import MODEL_SELECTION, record_model_selection

    scene = _user_scene()
    chosen, ev = select_model(scene, None, "theta_deg=1.5,wall=0.05", studies=_transfer_studies())
    record_model_selection(tmp_path / "run", chosen, ev)
    saved = json.loads((tmp_path / "run" / MODEL_SELECTION).read_text())
    assert saved["name"] == "slice_10dp+dt_1/10" and saved["evidence"] == "transfer"
    for need in ("accuracy.theta_deg", "accuracy.wall"):
        a = saved["adequacy"][need]
        assert {"bias", "interval", "bound", "confidence", "features"} <= set(a) and a["confidence"] == 0.9
    assert [n["point"] for n in saved["nearest"]] and all("distance" in n for n in saved["nearest"])
    assert isinstance(saved["interpolated"], list) and saved["groups"]["d_over_dp"] == pytest.approx(15.0)
    assert load(tmp_path / "run" / "scene.toml").digest() == chosen.digest()


def test_calibration_widens_intervals_whose_errors_understate_the_scatter():
    """Points scattered 5x their stated errors around a law with one extra outlier class: c > 1."""
    rng = np.random.default_rng(11)
    pts = []
    for i in range(24):
        spread = 0.5 if i % 4 == 0 else 0.05  # a quarter of the drums scatter ten times more
        pts.append(biasmodel.point_of(_study(f"p{i}", _groups(20 + 2 * i), rng.normal(0.1, spread), err=0.01)))
    c = biasmodel.calibrate(pts, "summary.angle_of_repose_deg", ())
    assert c > 1.2
    f = biasmodel.fit_calibrated(pts, "summary.angle_of_repose_deg", [()])
    assert f.scale == pytest.approx(c)
    # well-described points need no widening
    calm = [biasmodel.point_of(_study(f"q{i}", _groups(20 + i), rng.normal(0.1, 0.05), err=0.05)) for i in range(24)]
    assert biasmodel.calibrate(calm, "summary.angle_of_repose_deg", ()) == pytest.approx(1.0, abs=0.5)
