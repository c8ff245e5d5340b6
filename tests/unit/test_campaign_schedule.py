"""The campaign's schedule (issue 26): longest first, two ranks only where a core would idle, the
ranks a point ran on not part of what it is, and the prediction beside the timing in the report."""

from pathlib import Path

import pytest

from liggghts_drum.campaign import reproduce
from liggghts_drum.campaign.planned import PlannedPoint
from liggghts_drum.campaign.reproduce import (
    RANK_EFFICIENCY,
    assign_ranks,
    point_wall_s,
    schedule_order,
    schedule_wall_s,
)
from liggghts_drum.overrides import apply_overrides, knob_overrides
from liggghts_drum.scene import load
from liggghts_drum.sweep.execute import plan_jobs

SCENES = Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes"
F26 = load(SCENES / "f26_mu0.7.toml")
CLUMPS = load(SCENES / "clumps_mu0.7.toml")
SLICE = apply_overrides(F26, knob_overrides(F26, {"slice_dp": 10.0, "dt_fraction": 0.1}))
EFF = RANK_EFFICIENCY[2]


def test_two_ranks_cost_cpu_by_the_measured_efficiency():
    assert point_wall_s(10.0, 1) == 10.0
    assert point_wall_s(10.0, 2) == pytest.approx(10.0 / (2 * EFF))
    assert 0.9 < EFF < 1.0  # measured on an idle machine: benchmarks/results/bench_liggghts.json


def test_order_is_longest_first_by_wall_on_its_ranks():
    assert schedule_order([1.0, 5.0, 3.0]) == [1, 2, 0]
    # 5 CPU s on two ranks is 2.6 s of wall: after the 3 s point
    assert schedule_order([1.0, 5.0, 3.0], [1, 2, 1]) == [2, 1, 0]


def test_mixed_ranks_schedule_waits_for_free_cores():
    # the 2-rank point starts first on both cores; the two 1-rank points after it, side by side
    assert schedule_wall_s([4.0, 1.0, 1.0], 2, [2, 1, 1]) == pytest.approx(4.0 / (2 * EFF) + 1.0)
    # one rank each: LPT, 4 | 1 + 1
    assert schedule_wall_s([4.0, 1.0, 1.0], 2) == pytest.approx(4.0)
    # ranks beyond the cores are capped (a 1-core machine runs it on one)
    assert schedule_wall_s([4.0], 1, [2]) == pytest.approx(4.0)


def test_auto_ranks_only_where_a_core_would_idle():
    # a long sphere point and two short ones: two ranks for the long one shorten the wall
    assert assign_ranks([4.0, 1.0, 1.0], [True, True, True], 2) == [2, 1, 1]
    # a balanced queue keeps both cores busy on one rank each: two ranks would only cost CPU
    assert assign_ranks([3.0, 3.0, 2.0, 2.0, 2.0, 2.0], [True] * 6, 2) == [1] * 6  # 7 | 7
    # a clump point (no MPI) is never given two
    assert assign_ranks([4.0, 1.0], [False, True], 2) == [1, 1]
    assert assign_ranks([4.0], [True], 1) == [1]


def test_mixed_rank_sweeps_run_as_many_points_as_the_smallest_fits():
    assert plan_jobs(None, 2, oversubscribe=False, cores=2, min_np=1) == 2
    assert plan_jobs(2, 2, oversubscribe=False, cores=2, min_np=1) == 2
    assert plan_jobs(None, 2, oversubscribe=False, cores=2) == 1  # uniform: as before


def _planned():
    return [
        PlannedPoint("f26_mu0.5", F26, SLICE, {"name": "slice_10dp+dt_1/10"}),
        PlannedPoint("f26_mu0.7", F26, F26, {"name": "as written"}),
        PlannedPoint("clumps_mu0.7", CLUMPS, CLUMPS, {"name": "as written"}),
    ]


@pytest.fixture
def captured(monkeypatch):
    """``reproduce.run`` with the sweep replaced by a recorder of what it was given."""
    import liggghts_drum.sweep as sweep_mod

    got = {}

    def fake_run_sweep(sweep, **kw):
        got["points"] = [(p.params["name"], p.scene.engine.np) for p in sweep.points]
        got["kw"] = kw
        return {"counts": {"done": len(sweep.points)}}

    monkeypatch.setattr(sweep_mod, "run_sweep", fake_run_sweep)
    return got


def test_run_queues_the_longest_point_first(tmp_path, captured):
    res = reproduce.run(_planned(), tmp_path / "ws", store=tmp_path / "store", progress=False, poll_s=0.05)
    # clumps (1.98 CPU h predicted) before f26 as written (0.87) before the slice (0.06)
    assert [n for n, _ in captured["points"]] == ["clumps_mu0.7", "f26_mu0.7", "f26_mu0.5"]
    assert res["order"] == ["clumps_mu0.7", "f26_mu0.7", "f26_mu0.5"]


def test_budget_keeps_the_cheapest_then_runs_them_longest_first(tmp_path, captured):
    res = reproduce.run(
        _planned(), tmp_path / "ws", store=tmp_path / "store", progress=False, poll_s=0.05, budget_cpu_h=1.0
    )
    assert res["over_budget"] == ["clumps_mu0.7"]
    assert [n for n, _ in captured["points"]] == ["f26_mu0.7", "f26_mu0.5"]


def test_np_auto_gives_a_lone_sphere_point_two_ranks_on_a_quiet_machine(tmp_path, captured, monkeypatch):
    monkeypatch.setattr(reproduce, "_outside_load", lambda cores: "")
    planned = [PlannedPoint("f26_mu0.7", F26, F26, {"name": "as written"})]
    reproduce.run(planned, tmp_path / "ws", store=tmp_path / "store", progress=False, poll_s=0.05, np="auto", cores=2)
    assert captured["points"] == [("f26_mu0.7", 2)]
    assert captured["kw"]["cores"] == 2


def test_np_auto_stays_on_one_rank_under_load_and_keeps_a_started_folder(tmp_path, captured, monkeypatch):
    planned = [PlannedPoint("f26_mu0.7", F26, F26, {"name": "as written"})]
    monkeypatch.setattr(reproduce, "_outside_load", lambda cores: "load average 6.0 on 2 cores")
    reproduce.run(planned, tmp_path / "ws", store=tmp_path / "store", progress=False, poll_s=0.05, np="auto", cores=2)
    assert captured["points"] == [("f26_mu0.7", 1)]
    # the one-rank folder exists now: a quiet machine later resumes it on one rank, not afresh on two
    monkeypatch.setattr(reproduce, "_outside_load", lambda cores: "")
    reproduce.run(planned, tmp_path / "ws", store=tmp_path / "store", progress=False, poll_s=0.05, np="auto", cores=2)
    assert captured["points"] == [("f26_mu0.7", 1)]


def test_explicit_np_puts_sphere_points_on_it_and_clumps_on_one(tmp_path, captured):
    reproduce.run(_planned(), tmp_path / "ws", store=tmp_path / "store", progress=False, poll_s=0.05, np=2)
    assert dict(captured["points"]) == {"clumps_mu0.7": 1, "f26_mu0.7": 2, "f26_mu0.5": 2}


def test_a_point_published_on_two_ranks_is_done_for_a_one_rank_plan(tmp_path):
    from liggghts_drum.campaign.store import matches, rank_free_digest

    class Pub:
        def __init__(self, scene):
            self.scene, self.digest, self.model = scene, scene.digest(), {"name": "as written"}

    two = F26.replace(**{"engine.np": 2})
    assert two.digest() != F26.digest() and rank_free_digest(two) == F26.digest()
    assert matches(Pub(two), F26) and matches(Pub(F26), two)
    assert not matches(Pub(two), F26.replace(**{"contact.mu_p": 0.5}))


def test_report_puts_the_prediction_beside_the_timing():
    from liggghts_drum.campaign.report.pages import predicted_vs_timed

    plan = {"cpu_h": 4.2, "wall_h": 2.1, "wall_h_np_auto": 1.9, "two_rank_points": ["base"], "points": 3}
    costs = {"cores": 2, "plans": {"default (adequate reduced models)": plan}, "timed": None}
    text = "\n".join(predicted_vs_timed(costs))
    assert "| predicted (the plan) | 4.20 | 2.10 |" in text and "two ranks: base" in text
    assert "| measured (empty store, end to end) | not yet timed | not yet timed |" in text
    costs["timed"] = {"cpu_h": 4.5, "wall_h": 2.4, "source": "benchmarks/results/issue26_timing.md"}
    text = "\n".join(predicted_vs_timed(costs))
    assert "| measured (empty store, end to end) | 4.5 | 2.4 | benchmarks/results/issue26_timing.md |" in text


def test_dry_run_prints_the_predicted_wall_and_under_pooled_the_default_beside(tmp_path, capsys):
    from liggghts_drum.cli import main

    store = tmp_path / "empty"
    store.mkdir()
    argv = ["reproduce", "--dry-run", "-o", str(tmp_path / "out"), "--store", str(store), "--np", "auto"]
    assert main([*argv, "--adequacy-rule", "pooled"]) == 0
    out = capsys.readouterr().out.splitlines()
    total, beside = out[-2], out[-1]
    assert "to run: 26" in total and "predicted wall" in total and "h on 2 cores, longest first" in total
    assert beside.startswith("the default rule (--adequacy-rule twins) plans")
    cpu = lambda line: float(line.split("~")[1].split(" CPU h")[0])  # noqa: E731
    assert cpu(total) < cpu(beside)  # the pooled gradient bound frees the clump and lifter beds
    with pytest.raises(SystemExit) as exc:
        main([*argv[:-1], "0"])
    assert exc.value.code == 2 and "--np: '0'" in capsys.readouterr().err
