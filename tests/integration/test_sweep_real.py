"""The sweep on the real binary: killed mid-way and re-run; a failing point among good ones.

Small points (the 300-sphere drum, a quarter revolution, ~3 s each) so the whole file stays near
half a minute on two shared cores.
"""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.liggghts

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "reference" / "third2010" / "scenes" / "small.toml"


def sweep_file(tmp_path, seeds, extra=""):
    f = tmp_path / "s.toml"
    f.write_text(
        f'[sweep]\nname = "it"\nbase = "{SMALL}"\nworkspace = "{tmp_path / "ws"}"\n'
        '[sweep.set]\n"run.revolutions" = 0.25\n"run.restart_interval_s" = 0.2\n'
        '"run.dump_interval_s" = 0.02\n'
        f'[sweep.product]\n"run.seed" = {list(seeds)}\n' + extra
    )
    return f


def run(*args, env=None, **kw):
    return subprocess.run(
        [sys.executable, "-m", "liggghts_drum", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=600,
        env=dict(os.environ, **(env or {})),
        **kw,
    )


def points(ws):
    return {e["name"]: e for e in json.loads((ws / "sweep.json").read_text())["points"]}


def _steps(folder, pattern):
    return sorted(int(p.name.split(".")[1]) for p in folder.glob(pattern))


def _past_a_restart(folder):
    """A restart file exists and the run has dumped after it (so the restart is complete)."""
    restarts = _steps(folder / "restart", "restart.*.bin")
    return bool(restarts) and _steps(folder / "dumps", "dump.*.txt")[-1:] > [restarts[0] + 1000]


def test_killed_sweep_resumes_without_redoing_finished_points(tmp_path):
    f = sweep_file(tmp_path, [1, 2, 3])
    ws = tmp_path / "ws"
    proc = subprocess.Popen(
        [sys.executable, "-m", "liggghts_drum", "sweep", str(f), "--jobs", "1", "-q"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    # Wait until one point is done and the next one has started, then kill the whole sweep.
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        done = list(ws.glob("*/analysis/summary.json"))
        started = [p for p in ws.glob("*/run.json") if json.loads(p.read_text()).get("status") == "running"]
        if done and started and any(_past_a_restart(p.parent) for p in started):
            break
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert len(done) == 1
    finished = done[0].parents[1]
    before = (finished / "run.json").read_text()
    killed = started[0].parent
    assert json.loads((killed / "run.json").read_text())["status"] == "running"
    r = run("sweep", f, "--jobs", "1", "-q")
    assert r.returncode == 0, r.stdout + r.stderr
    assert (finished / "run.json").read_text() == before  # not run again
    rec = json.loads((killed / "run.json").read_text())
    assert rec["status"] == "ok" and len(rec["attempts"]) == 2 and rec["attempts"][1]["resumed_from_step"] > 0
    assert {e["status"] for e in points(ws).values()} == {"done"}
    rows = list(csv.DictReader(open(ws / "summary.csv")))
    assert len(rows) == 3 and all(r["angle_of_repose_deg"] or r["regime"] for r in rows)
    assert all(float(r["cpu_s"]) > 0 and int(r["particle_steps"]) > 0 for r in rows)


def test_failing_point_is_recorded_and_the_others_complete(tmp_path):
    # A LIGGGHTS wrapper that fails the seed-666 point like a crashed run and runs the others.
    wrapper = tmp_path / "liggghts-wrapper"
    wrapper.write_text(
        "#!/usr/bin/env bash\n"
        "if [ -f scene.toml ] && grep -q '^seed = 666$' scene.toml; then\n"
        "  echo 'ERROR: synthetic failure (Lost atoms)'; exit 1; fi\n"
        'exec liggghts "$@"\n'
    )
    wrapper.chmod(0o755)
    f = sweep_file(tmp_path, [1, 666, 2])
    r = run("sweep", f, "--jobs", "2", "-q", env={"LIGGGHTS_BIN": str(wrapper)})
    assert r.returncode == 1, r.stdout + r.stderr
    pts = points(tmp_path / "ws")
    assert pts["small_seed666"]["status"] == "failed" and pts["small_seed666"]["reason"]
    assert pts["small_seed1"]["status"] == "done" and pts["small_seed2"]["status"] == "done"
    assert "failed: small_seed666" in r.stdout
    folder = tmp_path / "ws" / pts["small_seed666"]["digest"]
    assert json.loads((folder / "point.json").read_text())["status"] == "failed"
    assert (folder / "sweep.log").read_text().strip()
    # Re-running does not retry the failed point and does not touch the others.
    r2 = run("sweep", f, "--jobs", "2", "-q", env={"LIGGGHTS_BIN": str(wrapper)})
    assert r2.returncode == 1 and len(json.loads((folder / "point.json").read_text())["attempts"]) == 1
