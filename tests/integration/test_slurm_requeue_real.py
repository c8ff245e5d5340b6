"""``--requeue``: SLURM's SIGUSR1 stops a real LIGGGHTS point, the task requeues itself, and it resumes.

The array task runs in bash as SLURM would start it (its environment, a fake ``scontrol`` that
records its arguments); the signal goes to the task's shell, as ``--signal=B:USR1@S`` sends it.
"""

import json
import os
import signal
import subprocess
import time

import pytest

from liggghts_drum.sweep import parse_sweep
from liggghts_drum.sweep.slurm import write_slurm
from liggghts_drum.sweep.workspace import Workspace

pytestmark = pytest.mark.liggghts


def test_requeue_signal_stops_the_point_requeues_the_task_and_it_resumes(tmp_path, request):
    scenes = request.config.rootpath / "reference" / "third2010" / "scenes"
    sw = parse_sweep(
        {
            "sweep": {
                "name": "rq",
                "base": "small.toml",
                "workspace": str(tmp_path / "ws"),
                "set": {"run.revolutions": 0.3, "run.settle_s": 0.2, "run.restart_interval_s": 1.0},
            }
        },
        folder=scenes,
    )
    ws = Workspace(sw.workspace)
    ws.prepare(sw)
    digest = sw.points[0].digest
    point = ws.point_dir(digest)
    paths = write_slurm(ws, [digest], name="rq", requeue=True, time_limit="01:00:00")
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "scontrol").write_text(f'#!/bin/sh\necho "$@" >> {tmp_path / "scontrol.args"}\n')
    (bin_dir / "scontrol").chmod(0o755)
    env = dict(
        os.environ,
        PATH=f"{bin_dir}:{os.environ['PATH']}",
        SLURM_ARRAY_TASK_ID="0",
        SLURM_ARRAY_JOB_ID="77",
        SLURM_JOB_ID="78",
    )
    task = subprocess.Popen(["bash", str(paths["array"])], env=env, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    log = point / "log.liggghts"
    while time.monotonic() < deadline and not (log.exists() and "Step" in log.read_text(errors="replace")):
        time.sleep(0.2)
    time.sleep(1.0)  # into the rotation, past the settle
    assert task.poll() is None, "the point ended before the signal"
    task.send_signal(signal.SIGUSR1)
    _, err = task.communicate(timeout=120)
    run = json.loads((point / "run.json").read_text())
    assert task.returncode == 3, err + (point / "sweep.log").read_text()
    assert (tmp_path / "scontrol.args").read_text().split() == ["requeue", "77_0"]
    assert run["status"] == "stopped" and "SIGUSR1" in run["reason"]
    stopped_at = run["last_step"]
    assert 0 < stopped_at < run["total_steps"]
    assert (point / "restart" / f"restart.{stopped_at}.bin").exists()  # LIGGGHTS wrote it when stopped
    assert json.loads((point / "point.json").read_text())["status"] == "stopped"
    assert ws.status(digest)[0] == "interrupted"  # resumable, not failed
    sweep_log = (point / "sweep.log").read_text()
    assert f"stopped at step {stopped_at} of {run['total_steps']}; resume with: " in sweep_log
    assert "simulation failed" not in sweep_log and "log tail" not in sweep_log
    # the requeued task: same script, no signal; it resumes at the stop and finishes with its analysis
    again = subprocess.run(["bash", str(paths["array"])], env=env, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr + (point / "sweep.log").read_text()
    run = json.loads((point / "run.json").read_text())
    assert run["status"] == "ok" and [a["resumed_from_step"] for a in run["attempts"]] == [0, stopped_at]
    assert ws.status(digest)[0] == "done"
    assert (tmp_path / "scontrol.args").read_text().count("requeue") == 1  # not requeued again
