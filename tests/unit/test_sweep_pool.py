"""The local pool on synthetic points: the real point runner (locks, point.json) with a fake solver.

Run as a script (``python test_sweep_pool.py POINT_DIR``) this file is the point command: it replaces
``run_scene`` with a writer of a synthetic run folder, so no simulation runs. Seed 666 fails;
seed 777 sleeps long enough to be killed.
"""

import csv
import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from liggghts_drum.sweep import parse_sweep, run_sweep
from liggghts_drum.sweep.workspace import Workspace, flock

SCENES = Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes"
HERE = Path(__file__).resolve()


def fake_run_scene(scene, run_dir, *, timeout_s=None, progress=True, analyze=True, stop_at_step=None):
    from liggghts_drum.errors import RunFailure
    from liggghts_drum.io import write_json
    from liggghts_drum.runfolder import RunFolder

    run_dir = RunFolder.of(run_dir).path  # a sweep point passes its RunFolder down (lock and all)
    calls = run_dir / "calls.txt"
    calls.write_text(calls.read_text() + "x" if calls.exists() else "x")
    if scene.run.seed == 666:
        write_json(run_dir / "run.json", {"status": "failed", "reason": "synthetic blow-up"})
        raise RunFailure("synthetic blow-up", run_dir)
    write_json(run_dir / "run.json", {"status": "running"})
    (run_dir / "restart").mkdir(exist_ok=True)
    (run_dir / "restart" / "restart.10.bin").write_text("r")
    if scene.run.seed == 777 and not (run_dir / "resume-ok").exists():
        time.sleep(60)
    mu = scene.contact.mu_p
    summary = {
        "angle_of_repose_deg": 20 + 10 * mu,
        "angle_of_repose_err_deg": 0.3,
        "r_s_m": 0.005,
        "fill_level": 0.4,
        "n_frames": 50,
        "steady_from_step": 100,
        "regime": "rolling",
        "mellmann_mu_w_crit": 0.2,
        "inputs": {"rpm": scene.drum.rpm, "dumps": ["a", "b"]},
        "nakagawa": {"omega_fixed": {"r0_m": 0.02, "vm_mps": 0.1}},
        "wall": {
            "velocity_ratio": 0.5 + mu / 2,
            "velocity_ratio_err": 0.01,
            "spin_ratio": 0.1,
            "spin_ratio_err": 0.01,
            "velocity_ratio_rigid": 0.93,
        },
    }
    write_json(run_dir / "analysis" / "summary.json", summary)
    (run_dir / "analysis" / "profile.csv").write_text(
        "r_m,v_t_mps,v_t_err_mps,spin_radps,spin_err_radps,count\n"
        + "".join(f"{r / 1000:.4f},{0.1 - r / 100 * mu:.4f},0.001,1.0,0.1,10\n" for r in range(1, 28))
    )
    record = {
        "status": "ok",
        "cpu_s": 2.0,
        "wall_s": 2.5,
        "particle_steps": 1000,
        "engine": "liggghts",
        "derived": {"n_particles": 300},
        "analysis_summary": summary,
    }
    write_json(run_dir / "run.json", record)
    return record


def command(point_dir, timeout_s=None):
    return [sys.executable, str(HERE), str(point_dir)]


def make_sweep(tmp_path, seeds=(1, 2), mus=(0.3, 0.7)):
    data = {
        "sweep": {
            "name": "t",
            "base": "scenes/small.toml",
            "workspace": str(tmp_path / "ws"),
            "figures_x": "contact.mu_p",
            "product": {"contact.mu_p": list(mus), "run.seed": list(seeds)},
        }
    }
    return parse_sweep(data, folder=SCENES.parent)


def calls(ws, sw):
    out = {}
    for p in sw.points:
        f = ws.point_dir(p.digest) / "calls.txt"
        out[p.scene.name] = len(f.read_text()) if f.exists() else 0
    return out


def test_failing_point_is_recorded_and_the_rest_complete(tmp_path):
    sw = make_sweep(tmp_path, seeds=(1, 666))
    res = run_sweep(sw, jobs=2, cores=2, progress=False, command=command)
    ws = Workspace(sw.workspace)
    status = {e["name"]: (e["status"], e["reason"]) for e in res["index"]["points"]}
    assert status["small_mu_p0.3_seed666"] == ("failed", "synthetic blow-up")
    assert status["small_mu_p0.7_seed666"][0] == "failed"
    assert status["small_mu_p0.3_seed1"] == ("done", "") and status["small_mu_p0.7_seed1"] == ("done", "")
    point = json.loads((ws.point_dir(sw.points[1].digest) / "point.json").read_text())
    assert point["status"] == "failed" and point["attempts"][0]["outcome"] == "failed"
    # summary.csv: one row per point, parameters, summary quantities and cost
    rows = list(csv.DictReader(open(ws.root / "summary.csv")))
    assert len(rows) == 4
    done = [r for r in rows if r["status"] == "done"]
    assert {r["contact.mu_p"] for r in done} == {"0.3", "0.7"}
    assert float(done[0]["wall.velocity_ratio"]) > 0 and done[0]["cpu_s"] == "2" and done[0]["particle_steps"] == "1000"
    assert float(done[0]["point_cpu_s"]) > 0 and "inputs.dumps" not in rows[0]
    assert rows[1]["reason"] == "synthetic blow-up"
    assert (ws.root / "figures" / "t_wall.png").exists() and (ws.root / "figures" / "t_tvp.png").exists()
    # Re-running skips done points and (by default) failed ones; --retry-failed runs them again.
    before = calls(ws, sw)
    run_sweep(sw, jobs=2, cores=2, progress=False, command=command)
    assert calls(ws, sw) == before
    run_sweep(sw, jobs=2, cores=2, progress=False, command=command, retry_failed=True)
    after = calls(ws, sw)
    assert [after[n] - before[n] for n in after] == [0, 1, 0, 1]


def test_interrupted_point_resumes_and_finished_points_are_not_redone(tmp_path):
    sw = make_sweep(tmp_path, seeds=(1, 777), mus=(0.5,))
    ws = Workspace(sw.workspace)
    ws.prepare(sw)
    slow = ws.point_dir(sw.points[1].digest)
    # Kill the slow point's runner mid-run: it leaves run.json "running" and a restart file.
    proc = subprocess.Popen(command(slow), cwd=slow)
    for _ in range(200):
        if (slow / "restart" / "restart.10.bin").exists():
            break
        time.sleep(0.05)
    assert ws.status(sw.points[1].digest)[0] == "running"  # its runner holds the lock
    proc.kill()
    proc.wait()
    assert ws.status(sw.points[1].digest)[0] == "interrupted"
    (slow / "resume-ok").write_text("")
    res = run_sweep(sw, jobs=1, cores=2, progress=False, command=command)
    assert [e["status"] for e in res["index"]["points"]] == ["done", "done"]
    first = calls(ws, sw)
    res = run_sweep(sw, jobs=1, cores=2, progress=False, command=command)
    assert calls(ws, sw) == first  # nothing redone
    point = json.loads((slow / "point.json").read_text())
    assert len(point["attempts"]) == 2 and "outcome" not in point["attempts"][0]  # killed: no outcome
    assert point["attempts"][1]["outcome"] == "ok" and calls(ws, sw)["small_mu_p0.5_seed777"] == 2


def test_a_point_locked_by_another_sweep_is_not_run_twice(tmp_path):
    sw = make_sweep(tmp_path, seeds=(1,), mus=(0.5,))
    ws = Workspace(sw.workspace)
    ws.prepare(sw)
    d = ws.point_dir(sw.points[0].digest)
    with flock(d / ".lock"):
        assert ws.status(sw.points[0].digest)[0] == "running"
        proc = subprocess.Popen(command(d), cwd=d)
        time.sleep(1.0)
        assert proc.poll() is None and not (d / "calls.txt").exists()  # waiting for the lock
        fake_run_scene(sw.points[0].scene, d)  # "the other sweep" finishes the point
    assert proc.wait(timeout=30) == 0
    assert (d / "calls.txt").read_text() == "x"  # the waiting runner found it done


def test_index_is_merged_by_two_sweeps(tmp_path):
    a = make_sweep(tmp_path, seeds=(1,), mus=(0.3,))
    b = make_sweep(tmp_path, seeds=(2,), mus=(0.3,))
    ws = Workspace(a.workspace)
    ws.prepare(a)
    ws.prepare(b)
    index = ws.read_index()
    assert len(index["points"]) == 2 and {e["status"] for e in index["points"]} == {"pending"}
    assert (ws.root / "points.csv").read_text().count("\n") == 3


@pytest.mark.parametrize("state", ["pending", "done", "failed", "interrupted"])
def test_status_from_files(tmp_path, state):
    sw = make_sweep(tmp_path, seeds=(1,), mus=(0.3,))
    ws = Workspace(sw.workspace)
    ws.prepare(sw)
    p = sw.points[0]
    d = ws.point_dir(p.digest)
    assert (d / "scene.toml").exists()
    if state == "done":
        fake_run_scene(p.scene, d)
    elif state == "failed":
        (d / "point.json").write_text(json.dumps({"status": "failed", "reason": "boom"}))
    elif state == "interrupted":
        (d / "run.json").write_text(json.dumps({"status": "running"}))
    assert ws.status(p.digest)[0] == state


if __name__ == "__main__":
    import liggghts_drum.workflow as workflow
    from liggghts_drum.sweep.execute import run_point

    workflow.run_scene = fake_run_scene
    sys.exit(run_point(sys.argv[1]))


def test_a_point_another_driver_started_after_the_plan_is_put_last_and_one_it_finished_skipped(tmp_path):
    """Two drivers of one workspace: the launch looks at the folders again (both had waited on one lock)."""
    from liggghts_drum.sweep.execute import _next_job

    sw = make_sweep(tmp_path, seeds=(1,), mus=(0.3, 0.5, 0.7))
    ws = Workspace(sw.workspace)
    ws.prepare(sw)
    a, b, c = (p.digest for p in sw.points)
    queue = [type("J", (), {"digest": dg})() for dg in (a, b, c)]
    outcome: dict = {}
    fake_run_scene(sw.points[1].scene, ws.point_dir(b))  # the other driver finished b
    with flock(ws.point_dir(a) / ".lock"):  # ... and is running a
        assert _next_job(queue, ws, outcome, False) is None  # a goes last
        assert [j.digest for j in queue] == [b, c, a]
        assert _next_job(queue, ws, outcome, False) is None and outcome[b][0] == "done"  # b skipped
        assert _next_job(queue, ws, outcome, False).digest == c
        # only points others run are left: take one (its runner waits for the lock, as before)
        assert _next_job(queue, ws, outcome, False).digest == a and queue == []
