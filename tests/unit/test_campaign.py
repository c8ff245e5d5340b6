"""The campaign layer: adequacy from claim tolerances, the results store, the plan, claim verdicts."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from liggghts_drum.campaign import adequacy
from liggghts_drum.campaign.reproduce import _margin, campaign_rows, plan
from liggghts_drum.campaign.store import as_run_folder, is_published, load_store, publish, read_point, write_point
from liggghts_drum.check import Claim, load_claims
from liggghts_drum.errors import InputError
from liggghts_drum.scene import dumps_toml, load
from liggghts_drum.selection import scene_kind

REF = Path(__file__).resolve().parents[2] / "reference" / "third2010"
F26 = load(REF / "scenes" / "f26_mu0.7.toml")


def _claim(**kw) -> Claim:
    base = dict(
        id="c",
        text="t",
        source="Fig. 5",
        kind="value",
        quantity="summary.angle_of_repose_deg",
        scenes=("f26_mu0.7",),
        reason="r",
        paper=25.0,
        tol=1.5,
    )
    base.update(kw)
    return Claim(**base)


def _study(scene, rows_q: dict[str, dict], *, params=None, cpu=(100.0, 10.0, 10.0)) -> dict:
    """A fake tradeoff.json: reference + two twins of one reduced model, with claim quantities."""
    params = params or {"slice_dp": 10.0, "dt_fraction": 0.1}
    rows = [
        {
            "variant": "reference",
            "knob": "reference",
            "status": "done",
            "params": {},
            "cpu_s": cpu[0],
            "particle_steps": 1e9,
            "quantities": rows_q["reference"],
        }
    ]
    for i, name in enumerate(("slice_10dp+dt_1/10", "slice_10dp+dt_1/10_seed2")):
        rows.append(
            {
                "variant": name,
                "knob": "combined",
                "status": "done",
                "params": params,
                "cpu_s": cpu[i + 1],
                "particle_steps": 1e8,
                "quantities": rows_q[name],
            }
        )
    return {
        "source": "docs/tradeoff/fake/tradeoff.json",
        "kind": scene_kind(scene),
        "d_over_dp": scene.drum.diameter_m / 0.003,
        "rows": rows,
    }


def _q(theta, err=0.05, regime="slipping"):
    return {"summary.angle_of_repose_deg": [theta, err], "summary.regime": [regime, 0.0]}


# ---- adequacy ---------------------------------------------------------------------------------------


def test_claim_tolerance_comes_from_the_claim_or_the_quantity_resolution():
    assert adequacy.claim_tolerance(_claim(tol=2.0)) == 2.0
    assert adequacy.claim_tolerance(_claim(kind="spread", paper=0.05, relation="<=", tol=0.0)) == 0.05
    trend = _claim(
        kind="trend", quantity="summary.wall.velocity_ratio", tol=0.0, x="contact.mu_p", direction="increasing"
    )
    assert adequacy.claim_tolerance(trend) == adequacy.RESOLUTION["summary.wall.velocity_ratio"]
    assert adequacy.claim_tolerance(_claim(kind="equals", quantity="summary.regime", paper="sliding")) is None


def test_model_is_adequate_only_when_bias_plus_error_is_below_the_fraction_of_the_tolerance():
    # bias 0.3 deg and 0.35 deg, errors ~0.07: bound ~0.42; tolerance 1.5 -> limit 0.5 at 1/3
    study = _study(F26, {"reference": _q(22.6), "slice_10dp+dt_1/10": _q(22.9), "slice_10dp+dt_1/10_seed2": _q(22.95)})
    cand = adequacy.candidates([study])
    assert len(cand) == 1 and cand[0].twins == ["slice_10dp+dt_1/10", "slice_10dp+dt_1/10_seed2"]
    bound = cand[0].bound("summary.angle_of_repose_deg")
    assert bound == pytest.approx(0.35 + math.hypot(0.05, 0.05))
    needs = [adequacy.Need("M.theta", "summary.angle_of_repose_deg", 1.5, "tol")]
    ok, detail = adequacy.judge(cand[0], needs, 1 / 3)
    assert ok and detail["M.theta"]["limit"] == pytest.approx(0.5)
    ok, detail = adequacy.judge(cand[0], [adequacy.Need("x", "summary.angle_of_repose_deg", 1.0, "tol")], 1 / 3)
    assert not ok and ">" in detail["x"]["why"]
    # a quantity the study did not measure is never adequate
    ok, detail = adequacy.judge(cand[0], [adequacy.Need("y", "summary.fill_level", 0.02, "tol")], 1 / 3)
    assert not ok and detail["y"]["why"] == "not measured by the study"


def test_an_ordering_claim_accepts_a_model_provisionally_below_the_quantity_resolution():
    # bound ~0.42 deg: above 1/3 of the 1 deg resolution, below the resolution itself
    study = _study(F26, {"reference": _q(22.6), "slice_10dp+dt_1/10": _q(22.9), "slice_10dp+dt_1/10_seed2": _q(22.95)})
    cand = adequacy.candidates([study])[0]
    trend = adequacy.Need("F.trend", "summary.angle_of_repose_deg", 1.0, "resolution")
    ok, detail = adequacy.judge(cand, [trend], 1 / 3)
    assert ok and detail["F.trend"]["provisional"] and "after the run" in detail["F.trend"]["why"]
    # a claim with its own tolerance of the same size is not provisional, and rejects it
    ok, detail = adequacy.judge(cand, [adequacy.Need("F.value", "summary.angle_of_repose_deg", 1.0, "tol")], 1 / 3)
    assert not ok and not detail["F.value"]["provisional"]
    # a bound above the resolution: rejected even provisionally
    ok, _ = adequacy.judge(cand, [adequacy.Need("F.trend", "summary.angle_of_repose_deg", 0.3, "resolution")], 1 / 3)
    assert not ok


def test_label_claims_need_the_same_label_in_every_twin():
    study = _study(
        F26,
        {"reference": _q(22.6), "slice_10dp+dt_1/10": _q(22.6), "slice_10dp+dt_1/10_seed2": _q(22.6, regime="rolling")},
    )
    cand = adequacy.candidates([study])[0]
    ok, _ = adequacy.judge(cand, [adequacy.Need("r", "summary.regime", None, "label")], 1 / 3)
    assert not ok


def test_choose_takes_the_adequate_model_and_records_its_evidence():
    study = _study(F26, {"reference": _q(22.6), "slice_10dp+dt_1/10": _q(22.7), "slice_10dp+dt_1/10_seed2": _q(22.5)})
    needs = [adequacy.Need("M.theta", "summary.angle_of_repose_deg", 2.0, "tol")]
    scene, model = adequacy.choose(F26, needs, [study])
    assert model["name"] == "slice_10dp+dt_1/10"
    assert scene.drum.end_caps == "periodic" and scene.run.dt_fraction == pytest.approx(0.1)
    assert scene.name == F26.name  # the point keeps its name: its folder is the paper point's
    assert model["predicted_speedup"] > 10
    assert model["adequacy"]["M.theta"]["adequate"]
    # too tight a fraction: as written, with the reason
    scene2, model2 = adequacy.choose(F26, needs, [study], fraction=0.05)
    assert scene2 == F26 and model2["name"] == "as written" and model2["rejected"]


def test_choose_ignores_studies_of_another_kind_of_scene():
    lifters = load(REF / "scenes" / "f26_mu0.7_lifters.toml")
    study = _study(
        lifters, {"reference": _q(22.6), "slice_10dp+dt_1/10": _q(22.6), "slice_10dp+dt_1/10_seed2": _q(22.6)}
    )
    scene, model = adequacy.choose(F26, [adequacy.Need("M.theta", "summary.angle_of_repose_deg", 2.0, "tol")], [study])
    assert scene == F26 and model["name"] == "as written" and model["why"] == "no study of this kind of scene"


def test_clump_shape_class_separates_compact_and_elongated_clumps():
    c = load(REF / "scenes" / "clumps_mu0.7.toml")
    assert scene_kind(c)["clump_class"] == "compact"
    assert scene_kind(c.replace(**{"particles.db_ratio": 0.2}))["clump_class"] == "elongated"
    assert "clump_class" not in scene_kind(F26)


def test_parse_accuracy_in_physical_units_and_its_errors():
    needs = adequacy.parse_accuracy("tvp=0.02,theta_deg=0.5,wall=0.01")
    assert [(n.quantity, n.tolerance) for n in needs] == [
        ("tvp_bias_rel", 0.02),
        ("summary.angle_of_repose_deg", 0.5),
        ("summary.wall.velocity_ratio", 0.01),
    ]
    for bad in ("speed=1", "tvp=abc", "tvp=-1", ""):
        with pytest.raises(InputError):
            adequacy.parse_accuracy(bad)


# ---- the store --------------------------------------------------------------------------------------


def _fake_run(folder: Path, scene, *, theta=22.6, wall=0.59) -> Path:
    (folder / "analysis").mkdir(parents=True)
    (folder / "scene.toml").write_text(dumps_toml(scene))
    (folder / "run.json").write_text(
        json.dumps(
            {
                "status": "ok",
                "engine": "liggghts",
                "np": 1,
                "cpu_s": 12.5,
                "wall_s": 13.0,
                "particle_steps": 1e8,
                "host": "secret-host",
                "user": "me",
                "command": [str(folder.resolve() / "in.liggghts")],
                "derived": {"omega_radps": 1.047},
                "liggghts_version": "3.8.0",
            }
        )
    )
    (folder / "analysis" / "summary.json").write_text(
        json.dumps(
            {
                "angle_of_repose_deg": theta,
                "angle_of_repose_err_deg": 0.1,
                "averaged": True,
                "inputs": {"dumps": f"925 files {folder.resolve()}/dumps/dump.*.txt"},
                "wall": {"velocity_ratio": wall, "velocity_ratio_err": 0.003, "velocity_ratio_rigid": 0.97},
            }
        )
    )
    (folder / "analysis" / "profile.csv").write_text(
        "r_m,v_t_mps,v_t_err_mps,spin_radps,spin_err_radps,count\n0.01,0.1,0.01,1,0.1,100\n"
    )
    (folder / "analysis" / "fig3_tvp.png").write_bytes(b"\x89PNG fake")
    return folder


def test_publish_keeps_the_analysis_without_machine_paths(tmp_path):
    run = _fake_run(tmp_path / "run", F26)
    dest = publish(run, tmp_path / "store", "f26_mu0.7", paper_scene=F26)
    text = (dest / "record.json").read_text() + (dest / "summary.json").read_text()
    assert str(tmp_path) not in text and "secret-host" not in text
    rec = json.loads((dest / "record.json").read_text())
    assert rec["scene_digest"] == F26.digest() == rec["paper_digest"]
    assert rec["model"]["name"] == "as written" and rec["cost"]["cpu_s"] == 12.5
    assert (dest / "figures" / "fig3_tvp.png").exists() and (dest / "profile.csv").exists()
    assert set(load_store(tmp_path / "store")) == {"f26_mu0.7"}


def test_done_rule_is_the_digest_of_the_scene_as_run(tmp_path):
    publish(_fake_run(tmp_path / "run", F26), tmp_path / "store", "f26_mu0.7", paper_scene=F26)
    assert is_published(tmp_path / "store", "f26_mu0.7", F26)
    other = F26.replace(**{"run.seed": 99991})
    assert not is_published(tmp_path / "store", "f26_mu0.7", other)
    assert not is_published(tmp_path / "store", "f26_mu0.5", F26)


def test_a_tampered_published_scene_is_not_trusted(tmp_path):
    dest = publish(_fake_run(tmp_path / "run", F26), tmp_path / "store", "f26_mu0.7", paper_scene=F26)
    (dest / "scene.toml").write_text(dumps_toml(F26.replace(**{"contact.mu_p": 0.3})))
    assert read_point(dest) is None and not is_published(tmp_path / "store", "f26_mu0.7", F26)


def test_republishing_replaces_a_point_as_a_whole(tmp_path):
    publish(_fake_run(tmp_path / "a", F26, theta=20.0), tmp_path / "store", "f26_mu0.7", paper_scene=F26)
    publish(_fake_run(tmp_path / "b", F26, theta=21.0), tmp_path / "store", "f26_mu0.7", paper_scene=F26)
    pub = load_store(tmp_path / "store")["f26_mu0.7"]
    assert pub.summary["angle_of_repose_deg"] == 21.0
    assert not any(p.name.startswith(".") for p in (tmp_path / "store").iterdir())


def test_a_published_point_reads_back_as_a_run_folder(tmp_path):
    publish(_fake_run(tmp_path / "run", F26), tmp_path / "store", "f26_mu0.7", paper_scene=F26)
    view = as_run_folder(load_store(tmp_path / "store")["f26_mu0.7"], tmp_path / "view")
    run = json.loads((view / "run.json").read_text())
    assert run["status"] == "ok" and run["cpu_s"] == 12.5
    assert load(view / "scene.toml").digest() == F26.digest()
    assert (view / "analysis" / "summary.json").exists() and (view / "analysis" / "profile.csv").exists()


# ---- the plan and the verdicts ---------------------------------------------------------------------


def test_plan_counts_a_published_point_as_done_and_a_changed_one_as_to_run(tmp_path):
    store = tmp_path / "store"
    publish(_fake_run(tmp_path / "run", F26), store, "f26_mu0.7", paper_scene=F26)
    planned = {pp.name: pp for pp in plan(REF, store=store, studies=[])}
    assert planned["f26_mu0.7"].done and planned["f26_mu0.7"].model["name"] == "as written"
    assert not planned["f26_mu0.5"].done
    # the same point published from a scene the paper does not state any more: not done
    write_point(
        store,
        "f26_mu0.5",
        scene=F26.replace(**{"name": "f26_mu0.5"}),
        summary={},
        record={"paper_digest": "0" * 12, "model": {"name": "as written"}},
        profile=None,
        figures=[],
    )
    assert not {pp.name: pp for pp in plan(REF, store=store, studies=[])}["f26_mu0.5"].done


def test_margin_is_the_distance_from_the_verdict_boundary():
    c = _claim(paper=25.0, tol=2.0)
    assert _margin(c, {"f26_mu0.7": (24.0, 0.1, 1)}) == pytest.approx(2.0 + 0.2 - 1.0)
    mx = _claim(kind="max", quantity="summary.wall.slip", paper=0.05, tol=0.0)
    assert _margin(mx, {"f26_mu0.7": (0.03, 0.0, 1)}) == pytest.approx(0.02)


def test_a_verdict_closer_to_its_threshold_than_the_model_bias_is_undecided(tmp_path):
    store = tmp_path / "store"
    run = _fake_run(tmp_path / "run", F26, theta=23.05)  # M.theta: 25 +- 2 -> margin 0.05 + 2 sigma
    model = {"name": "slice_10dp+dt_1/10", "adequacy": {"M.theta": {"bound": 0.4, "bias": 0.3}}}
    publish(run, store, "f26_mu0.7", paper_scene=F26, model=model)
    rows = {r["id"]: r for r in campaign_rows(store, REF)}
    assert rows["M.theta"]["verdict"] == "undecided"
    assert rows["M.theta"]["model"] == {"f26_mu0.7": "slice_10dp+dt_1/10"}
    # the same number from the scene as written is decided
    publish(run, store, "f26_mu0.7", paper_scene=F26)
    rows = {r["id"]: r for r in campaign_rows(store, REF)}
    assert rows["M.theta"]["verdict"] == "pass"
    assert rows["T2.d_p"]["verdict"] == "not run"  # base is not in this store


def test_a_point_whose_reduced_model_left_a_claim_undecided_is_escalated_to_the_scene_as_written(tmp_path):
    store = tmp_path / "store"
    slice_ = F26.replace(
        **{"drum.length_m": 0.03, "drum.end_caps": "periodic", "particles.count": 2214, "run.dt_fraction": 0.1}
    )
    model = {"name": "slice_10dp+dt_1/10", "adequacy": {"M.theta": {"bound": 0.4, "bias": 0.3}}}
    publish(_fake_run(tmp_path / "slice", slice_, theta=23.05), store, "f26_mu0.7", paper_scene=F26, model=model)
    run = _fake_run(tmp_path / "run", F26, theta=23.05)
    rows = campaign_rows(store, REF)
    assert {r["id"]: r for r in rows}["M.theta"]["escalate"] == ["f26_mu0.7"]
    # a study that measured every quantity of the point's claims with no bias: the slice is chosen...
    claims = load_claims(REF / "values.toml")
    qs = {n.quantity: [0.5, 0.0] for n in adequacy.needs_of(claims, "f26_mu0.7")}
    qs["summary.regime"] = ["slipping", 0.0]
    study = _study(F26, {"reference": qs, "slice_10dp+dt_1/10": qs, "slice_10dp+dt_1/10_seed2": qs})
    assert {p.name: p for p in plan(REF, store=tmp_path / "empty", studies=[study])}["f26_mu0.7"].model[
        "name"
    ] == "slice_10dp+dt_1/10"
    # ... but not where its published verdict was within its bound
    pp = {p.name: p for p in plan(REF, store=store, studies=[study])}["f26_mu0.7"]
    assert pp.scene == F26 and not pp.done and pp.model["name"] == "as written"
    assert pp.model["escalated_from"] == "slice_10dp+dt_1/10" and "M.theta" in pp.model["why"]
    # once the scene as written is published the claim is decided and nothing is escalated
    publish(run, store, "f26_mu0.7", paper_scene=F26)
    assert not any(r["escalate"] for r in campaign_rows(store, REF))
    assert {p.name: p for p in plan(REF, store=store, studies=[study])}["f26_mu0.7"].done


def test_input_claims_of_a_reduced_model_are_read_from_the_paper_scene(tmp_path):
    store = tmp_path / "store"
    base = load(REF / "scenes" / "base.toml")
    reduced = base.replace(
        **{"drum.length_m": 0.03, "drum.end_caps": "periodic", "particles.count": 3825, "run.dt_fraction": 0.1}
    )
    publish(
        _fake_run(tmp_path / "run", reduced),
        store,
        "base",
        paper_scene=base,
        model={"name": "slice_10dp+dt_1/10", "adequacy": {}},
    )
    rows = {r["id"]: r for r in campaign_rows(store, REF)}
    for cid in ("T2.L", "S2.dt", "S3.band", "T2.N"):
        assert rows[cid]["kind"] == "input" and rows[cid]["verdict"] == "pass", rows[cid]


def test_every_claim_of_values_toml_is_classified():
    claims = load_claims(REF / "values.toml")
    from liggghts_drum.check import is_input_claim

    kinds = [is_input_claim(c) for c in claims]
    assert 15 <= sum(kinds) <= 22 and len(kinds) - sum(kinds) >= 30


def test_adopt_publishes_a_run_made_elsewhere_as_its_point_and_refuses_a_stranger(tmp_path):
    from liggghts_drum.campaign.reproduce import adopt

    store = tmp_path / "store"
    planned = plan(REF, store=store, studies=[])
    ref = _fake_run(tmp_path / "study_ref", F26)
    assert adopt([ref], planned, store, dry_run=True) == ["f26_mu0.7"] and not store.exists()  # named, not published
    assert adopt([ref], planned, store) == ["f26_mu0.7"]
    pub = read_point(store / "f26_mu0.7")
    assert pub.record["model"]["name"] == "as written" and "study_ref" in pub.record["model"]["why"]
    assert {pp.name: pp for pp in plan(REF, store=store, studies=[])}["f26_mu0.7"].done
    stranger = _fake_run(tmp_path / "other", F26.replace(**{"drum.rpm": 13.0}))
    with pytest.raises(InputError, match="none of them"):
        adopt([stranger], planned, store)


def test_longest_first_schedule_of_one_rank_points():
    from liggghts_drum.campaign.reproduce import schedule_wall_s

    assert schedule_wall_s([3.0, 3.0, 2.0, 2.0, 2.0], 2) == pytest.approx(7.0)  # 3+2+2 | 3+2
    assert schedule_wall_s([5.0, 1.0], 4) == 5.0 and schedule_wall_s([], 2) == 0.0
    assert schedule_wall_s([1.0, 2.0, 3.0], 1) == 6.0


def test_evidence_for_what_a_claim_read_before_does_not_decide_it_and_refresh_brings_the_new(tmp_path):
    from liggghts_drum.campaign.store import refresh_model

    store = tmp_path / "store"
    slice_ = F26.replace(
        **{"drum.length_m": 0.03, "drum.end_caps": "periodic", "particles.count": 2214, "run.dt_fraction": 0.1}
    )
    stale = {
        "name": "slice_10dp+dt_1/10",
        "params": {"slice_dp": 10.0},
        "adequacy": {"M.theta": {"quantity": "summary.something_else", "bound": 0.01, "bias": 0.0}},
    }
    publish(_fake_run(tmp_path / "slice", slice_, theta=23.05), store, "f26_mu0.7", paper_scene=F26, model=stale)
    assert {r["id"]: r for r in campaign_rows(store, REF)}["M.theta"]["bound"] == {"f26_mu0.7": math.inf}
    new = {**stale, "adequacy": {"M.theta": {"quantity": "summary.angle_of_repose_deg", "bound": 0.01, "bias": 0.0}}}
    assert refresh_model(store, "f26_mu0.7", new) and not refresh_model(store, "f26_mu0.7", new)
    assert {r["id"]: r for r in campaign_rows(store, REF)}["M.theta"]["bound"] == {"f26_mu0.7": 0.01}
    # another model's evidence never lands on this point
    assert not refresh_model(store, "f26_mu0.7", {**new, "name": "dt_1/10", "params": {"dt_fraction": 0.1}})


def test_a_trend_step_is_undecided_only_where_the_two_points_biases_could_close_it(tmp_path):
    from liggghts_drum.sweep.spec import load_sweep

    store = tmp_path / "store"
    scenes = {p.scene.name: p.scene for p in load_sweep(REF / "paper.toml").points}
    model = {
        "name": "slice_10dp+dt_1/10",
        "adequacy": {"F9.transition": {"quantity": "summary.wall.velocity_ratio", "bound": 0.016, "bias": -0.006}},
    }
    ratios = {
        "fill_n4500": 0.40,
        "fill_n8000": 0.50,
        "f26_mu0.7": 0.59,
        "fill_n14000": 0.72,
        "fill_n16500": 0.895,
        "base": 0.92,
    }
    for name, vr in ratios.items():
        reduced = name in ("fill_n8000", "fill_n16500")
        sc = scenes[name].replace(**{"drum.end_caps": "periodic", "drum.length_m": 0.03}) if reduced else scenes[name]
        publish(
            _fake_run(tmp_path / name, sc, wall=vr),
            store,
            name,
            paper_scene=scenes[name],
            model=model if reduced else None,
        )
    row = {r["id"]: r for r in campaign_rows(store, REF)}["F9.transition"]
    # 16500 -> 19380 is 0.025 apart: more than the 0.016 one reduced point could do -> decided
    assert row["verdict"] == "pass" and row["escalate"] == []
    # the check is reported: the step closest to what the biases could do, against their bound
    assert row["bias_check"] == "closest step 0.025 (fill_n16500 to base) against the models' bias bound 0.016"
    # a bound of 0.03 on fill_n16500 could close that step: undecided, and only that point escalates
    wide = {**model, "adequacy": {"F9.transition": {**model["adequacy"]["F9.transition"], "bound": 0.03}}}
    sc = scenes["fill_n16500"].replace(**{"drum.end_caps": "periodic", "drum.length_m": 0.03})
    publish(
        _fake_run(tmp_path / "wide", sc, wall=0.895),
        store,
        "fill_n16500",
        paper_scene=scenes["fill_n16500"],
        model=wide,
    )
    row = {r["id"]: r for r in campaign_rows(store, REF)}["F9.transition"]
    assert row["verdict"] == "undecided" and row["escalate"] == ["fill_n16500"]


def test_planner_rates_come_from_what_the_store_measured(tmp_path):
    from liggghts_drum.campaign.reproduce import RATE, calibrated_rates
    from liggghts_drum.scene import derive

    store = tmp_path / "store"
    assert calibrated_rates(store) == RATE
    run = _fake_run(tmp_path / "run", F26)  # cpu_s 12.5
    publish(run, store, "f26_mu0.7", paper_scene=F26)
    d = derive(F26)
    rates = calibrated_rates(store)
    assert rates["sphere"] == pytest.approx(d.total_steps * d.n_particles / 12.5) and rates["clump"] == RATE["clump"]
    pp = {p.name: p for p in plan(REF, store=store, studies=[])}["f26_mu0.5"]
    assert pp.predicted_cpu_s == pytest.approx(12.5, rel=0.05)  # same size of run as f26_mu0.7


def test_point_filter_names_a_point_of_the_paper(tmp_path):
    from liggghts_drum.campaign.reproduce import command

    with pytest.raises(InputError, match="a point of the paper"):
        command(str(REF), output=str(tmp_path / "out"), store=str(tmp_path / "store"), dry_run=True, only=("nope",))
    assert (
        command(
            str(REF), output=str(tmp_path / "out"), store=str(tmp_path / "store"), dry_run=True, only=("f26_mu0.5",)
        )
        == 0
    )
