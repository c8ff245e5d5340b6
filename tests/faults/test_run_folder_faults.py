"""Faults on one run folder: two runs, kill -9 of the parent, SIGTERM, hostile names, render.

Each test asserts what was kept and what was refused. Real LIGGGHTS, the small scene shortened.
"""

import os
import signal
import time

import pytest
from faultkit import last_step, record, short_small_toml, solvers_in, wait_for

pytestmark = pytest.mark.liggghts


def _running(folder):
    """The run has a solver and has passed step 0 (its log shows progress)."""
    return record(folder).get("status") == "running" and solvers_in(folder) and last_step(folder) > 0


def test_second_run_on_a_running_folder_is_refused_and_the_first_finishes(runs, scene_file, tmp_path):
    out = tmp_path / "run"
    first = runs.start("run", scene_file, "-o", out, "-q", "--no-analysis")
    wait_for(lambda: _running(out), what="the first run's solver")
    second = runs.run("run", scene_file, "-o", out, "-q", "--no-analysis")
    # Refused at once, in one line naming the folder and the holder; nothing of it in the folder.
    assert second.returncode == 2, second.stderr
    lines = second.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), second.stderr
    assert str(out) in lines[0] and f"pid {first.pid}" in lines[0]
    assert len(solvers_in(out)) == 1
    # The first run goes on undisturbed and is the only one in the folder.
    _, err = first.communicate(timeout=600)
    assert first.returncode == 0, err
    rec = record(out)
    assert rec["status"] == "ok" and len(rec["attempts"]) == 1
    assert sorted(p.name for p in out.glob("log*.liggghts")) == ["log.liggghts"]
    assert not list((out / "dumps").glob("superseded-*"))


def test_kill_9_of_the_parent_leaves_no_solver_and_the_folder_resumes(runs, scene_file, tmp_path):
    out = tmp_path / "run"
    parent = runs.start("run", scene_file, "-o", out, "-q", "--no-analysis")
    wait_for(lambda: _running(out), what="the solver")
    (solver,) = solvers_in(out)
    os.kill(parent.pid, signal.SIGKILL)
    parent.wait()
    # The solver dies with its parent (PR_SET_PDEATHSIG): within seconds, long before it would have
    # finished the run on its own.
    wait_for(lambda: not solvers_in(out), timeout_s=10, what="the orphaned solver to end")
    assert not os.path.exists(f"/proc/{solver}/cwd")
    assert last_step(out) < record(out)["derived"].get("total_steps", 10**9)
    # The record the dead parent left says running; nobody holds the lock, so it reads interrupted.
    from liggghts_drum.runfolder import RunFolder

    assert record(out)["status"] == "running" and RunFolder(out).status() == "interrupted"
    again = runs.run("run", scene_file, "-o", out, "-q", "--no-analysis")
    assert again.returncode == 0, again.stderr
    rec = record(out)
    assert rec["status"] == "ok" and len(rec["attempts"]) == 2
    assert rec["last_step"] == rec["total_steps"]
    # The solver wrote a restart as it died; the second attempt started there.
    assert rec["attempts"][1]["resumed_from_step"] > 0


def test_sigterm_records_interrupted_and_the_run_resumes_to_ok(runs, scene_file, tmp_path):
    out = tmp_path / "run"
    parent = runs.start("run", scene_file, "-o", out, "-q", "--no-analysis")
    wait_for(lambda: _running(out), what="the solver")
    parent.send_signal(signal.SIGTERM)
    _, err = parent.communicate(timeout=120)
    # A distinct exit status and one line saying how to resume, not the failure path's log tail.
    assert parent.returncode == 3, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("interrupted:") and "SIGTERM" in lines[0], err
    assert "run again to resume: " in lines[0] and str(out) in lines[0] and "log tail" not in err
    assert solvers_in(out) == []
    rec = record(out)
    assert rec["status"] == "interrupted" and rec["attempts"][0]["outcome"] == "interrupted"
    stopped_at = rec["last_step"]
    assert 0 < stopped_at < rec["total_steps"]
    again = runs.run("run", scene_file, "-o", out, "-q", "--no-analysis")
    assert again.returncode == 0, again.stderr
    rec = record(out)
    assert rec["status"] == "ok" and [a["outcome"] for a in rec["attempts"]] == ["interrupted", "ok"]
    # LIGGGHTS wrote a restart where it was stopped; the second attempt started there.
    assert rec["attempts"][1]["resumed_from_step"] == stopped_at
    assert "reason" not in rec


@pytest.mark.parametrize("name", ['quote"d', "carriage\rreturn", "ünïcødé ✓ 滚筒"])
def test_hostile_scene_names_run_and_resume(runs, tmp_path, name):
    scene = tmp_path / "hostile.toml"
    scene.write_text(short_small_toml(name), encoding="utf-8")
    out = tmp_path / "run"
    first = runs.run("run", scene, "-o", out, "-q", "--no-analysis", "--timeout-s", "1")
    # The identity reads back as written, whatever the name holds.
    from liggghts_drum.scene import load

    assert load(out / "scene.toml").name == name
    assert first.returncode == 3, first.stderr  # stopped by its time limit: interrupted, resumable
    again = runs.run("run", scene, "-o", out, "-q", "--no-analysis")
    assert again.returncode == 0, again.stderr
    rec = record(out)
    assert rec["status"] == "ok" and rec["scene"]["name"] == name and len(rec["attempts"]) == 2


def test_rejected_scene_leaves_no_identity_and_the_corrected_one_renders(runs, tmp_path):
    crowded = tmp_path / "crowded.toml"
    crowded.write_text(short_small_toml().replace("count = 300", "count = 30000"), encoding="utf-8")
    out = tmp_path / "deck"
    for cmd in ("render", "run"):
        r = runs.run(cmd, crowded, "-o", out, "-q") if cmd == "run" else runs.run(cmd, crowded, "-o", out)
        assert r.returncode == 2 and "particles.count" in r.stderr and len(r.stderr.strip().splitlines()) == 1
        assert not (out / "scene.toml").exists()
    good = tmp_path / "good.toml"
    good.write_text(short_small_toml(), encoding="utf-8")
    r = runs.run("render", good, "-o", out)
    assert r.returncode == 0, r.stderr
    assert (out / "scene.toml").exists() and (out / "in.liggghts").exists()


def test_render_into_a_finished_folder_is_refused_and_its_identity_stays(runs, scene_file, tmp_path):
    out = tmp_path / "run"
    assert runs.run("render", scene_file, "-o", out).returncode == 0
    (out / "run.json").write_text('{"status": "ok"}')  # as a finished run leaves it
    files = lambda: {p.name: p.read_bytes() for p in out.iterdir() if p.is_file() and p.name != ".lock"}  # noqa: E731
    kept = files()
    other = tmp_path / "other.toml"
    other.write_text(short_small_toml().replace("rpm = 10.0", "rpm = 20.0"), encoding="utf-8")
    for scene in (scene_file, other):
        r = runs.run("render", scene, "-o", out)
        assert r.returncode == 2, r.stdout + r.stderr
        assert r.stderr.startswith("error:") and len(r.stderr.strip().splitlines()) == 1
    assert files() == kept


def test_a_solver_left_running_by_an_older_runner_blocks_a_rerun(runs, scene_file, tmp_path):
    import shutil
    import subprocess

    out = tmp_path / "run"
    scene_file.write_text(short_small_toml().replace("revolutions = 0.2", "revolutions = 3.0"), encoding="utf-8")
    assert runs.run("render", scene_file, "-o", out).returncode == 0
    # As an older version left it: a solver reparented to init, no lock held.
    orphan = subprocess.Popen(
        [shutil.which("liggghts"), "-in", "in.liggghts", "-log", "log.liggghts", "-echo", "none"],
        cwd=out,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    runs.procs.append(orphan)
    wait_for(lambda: solvers_in(out), what="the stray solver")
    # This stray never ends: 2 s of grace, not the default 20 (a grace that is not a number is refused).
    bad = runs.run("run", scene_file, "-o", out, "-q", env={**os.environ, "LIGGGHTS_DRUM_STRAY_GRACE_S": "soon"})
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "LIGGGHTS_DRUM_STRAY_GRACE_S" in bad.stderr
    t0 = time.monotonic()
    r = runs.run(
        "run", scene_file, "-o", out, "-q", "--no-analysis", env={**os.environ, "LIGGGHTS_DRUM_STRAY_GRACE_S": "2"}
    )
    assert r.returncode == 2 and f"pid {orphan.pid}" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert 2.0 <= time.monotonic() - t0 < 20.0  # waited the grace it was given
    assert orphan.poll() is None and solvers_in(out) == [orphan.pid]  # refused, and the stray left alone
    assert "run.json" not in {p.name for p in out.iterdir()}
