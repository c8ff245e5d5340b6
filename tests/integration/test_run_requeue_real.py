"""``run`` and SLURM's requeue signal: SIGUSR1 right after the start of a real LIGGGHTS run stops it
as planned (``stopped``, exit 3, the resume line), and running the command again finishes it.

Before LIGGGHTS starts, ``run``'s own handler (:func:`liggghts_drum.engines.requeue_stops`) takes
the signal; while it runs, the launcher forwards it. Either way nothing is lost.
"""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from liggghts_drum.cli import main
from liggghts_drum.liggghts import runner as liggghts_runner
from liggghts_drum.scene import derive, dumps_toml, load

pytestmark = pytest.mark.liggghts


def _scene_file(tmp_path, request):
    small = request.config.rootpath / "reference" / "third2010" / "scenes" / "small.toml"
    scene = load(small).replace(
        **{"run.revolutions": 0.1, "run.settle_s": 0.1, "run.restart_interval_s": 0.05, "run.dump_interval_s": 0.02}
    )
    path = tmp_path / "scene.in.toml"
    path.write_text(dumps_toml(scene))
    return path, derive(scene)


def _command(path, out):
    return [sys.executable, "-m", "liggghts_drum", "run", str(path), "-o", str(out), "-q", "--no-vtk"]


def test_sigusr1_right_after_start_records_stopped_and_the_run_resumes(tmp_path, request):
    path, d = _scene_file(tmp_path, request)
    out = tmp_path / "run"
    proc = subprocess.Popen(_command(path, out), stderr=subprocess.PIPE, text=True, cwd=request.config.rootpath)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (out / "scene.toml").exists() and proc.poll() is None:
        time.sleep(0.002)  # the folder's identity: written as the attempt is set up, before LIGGGHTS starts
    assert proc.poll() is None, "the run ended before the signal"
    proc.send_signal(signal.SIGUSR1)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 3, err
    rec = json.loads((out / "run.json").read_text())
    assert rec["status"] == "stopped" and "SIGUSR1" in rec["reason"]
    assert rec["findings"][0]["check"] == "requeue"
    stopped_at = rec["last_step"]
    assert 0 <= stopped_at < d.total_steps
    assert f"stopped at step {stopped_at} of {d.total_steps}; resume with: " in err
    again = subprocess.run(
        _command(path, out), capture_output=True, text=True, timeout=300, cwd=request.config.rootpath
    )
    assert again.returncode == 0, again.stderr
    rec = json.loads((out / "run.json").read_text())
    assert rec["status"] == "ok" and rec["last_step"] == d.total_steps
    assert [a["outcome"] for a in rec["attempts"]] == ["stopped", "ok"]
    assert rec["attempts"][1]["resumed_from_step"] == stopped_at
    assert (out / "analysis" / "summary.json").exists()


def test_sigusr1_before_liggghts_starts_never_launches_it_and_the_run_resumes(tmp_path, request, monkeypatch, caplog):
    path, d = _scene_file(tmp_path, request)
    out = tmp_path / "run"
    prepare = liggghts_runner.LiggghtsEngine.prepare

    def prepare_then_signal(self, *a, **k):
        job = prepare(self, *a, **k)
        os.kill(os.getpid(), signal.SIGUSR1)  # the deck is written, LIGGGHTS not started
        return job

    monkeypatch.setattr(liggghts_runner.LiggghtsEngine, "prepare", prepare_then_signal)
    argv = ["run", str(path), "-o", str(out), "-q", "--no-vtk"]
    assert main(argv) == 3
    rec = json.loads((out / "run.json").read_text())
    assert rec["status"] == "stopped" and rec["last_step"] == 0 and "SIGUSR1" in rec["reason"]
    assert not (out / "log.liggghts").exists()  # never launched
    assert f"stopped at step 0 of {d.total_steps}; resume with: " in caplog.text
    monkeypatch.setattr(liggghts_runner.LiggghtsEngine, "prepare", prepare)
    assert main(argv) == 0
    rec = json.loads((out / "run.json").read_text())
    assert rec["status"] == "ok" and rec["last_step"] == d.total_steps
    assert [(a["outcome"], a["resumed_from_step"]) for a in rec["attempts"]] == [("stopped", 0), ("ok", 0)]
