"""Class: SLURM edge cases a real cluster showed (issue 24 § 4).

- ``--mpi srun`` where the cluster's MpiDefault is none: Debian's OpenMPI needs ``--mpi=pmix``, so
  the launcher passes it (``LIGGGHTS_DRUM_SRUN_MPI`` names another plugin, empty for none; tested in
  tests/unit/test_sweep_slurm.py beside the other srun test, with its fake srun).
- A point's attempt records the array task (``7_0``), not only the task's own job id.
- ``sweep --launcher slurm`` on a finished workspace says there is nothing to submit, exit 0.
"""

import json
import os
import sys

from proc import run


def _finished_workspace(tmp_path):
    from faultkit import short_small_toml

    (tmp_path / "scene.toml").write_text(short_small_toml(), encoding="utf-8")
    (tmp_path / "s.toml").write_text('[sweep]\nname = "fin"\nworkspace = "ws"\nbase = "scene.toml"\n')
    return tmp_path / "s.toml", tmp_path / "ws"


def test_a_point_records_its_array_task_and_a_finished_workspace_has_nothing_to_submit(tmp_path):
    sweep, ws = _finished_workspace(tmp_path)
    env = {**os.environ, "SLURM_JOB_ID": "8", "SLURM_ARRAY_JOB_ID": "7", "SLURM_ARRAY_TASK_ID": "0"}
    run([sys.executable, "-m", "liggghts_drum", "sweep", sweep, "-o", ws, "-q"], env=env, timeout=600)
    (point,) = [p for p in ws.iterdir() if (p / "point.json").exists()]
    # the pool's worker inherits the environment, as a SLURM task's does
    attempt = json.loads((point / "point.json").read_text())["attempts"][-1]
    assert attempt["slurm_job"] == "8" and attempt["slurm_task"] == "7_0"
    res = run([sys.executable, "-m", "liggghts_drum", "sweep", sweep, "-o", ws, "--launcher", "slurm"])
    assert "nothing to submit" in res.stderr and not (ws / "slurm" / "array.sbatch").exists()


def test_the_submit_line_is_shell_quoted(tmp_path):
    """A workspace path with shell characters (``&``, ``$``): the printed 'submit with:' line runs as copied.

    (Whitespace and quotes are refused in a SLURM workspace: they go into ``#SBATCH`` lines.)
    """
    import shlex

    from faultkit import short_small_toml

    (tmp_path / "scene.toml").write_text(short_small_toml(), encoding="utf-8")
    (tmp_path / "s.toml").write_text('[sweep]\nname = "q"\nworkspace = "ws"\nbase = "scene.toml"\n')
    ws = tmp_path / "a&b$c" / "ws"
    res = run([sys.executable, "-m", "liggghts_drum", "sweep", tmp_path / "s.toml", "-o", ws, "--launcher", "slurm"])
    (line,) = [ln for ln in res.stderr.splitlines() if "submit with:" in ln]
    argv = shlex.split(line.split("submit with:", 1)[1])
    assert argv == ["bash", str(ws / "slurm" / "submit.sh")]


_COUNTING_SOLVER = """
import signal, sys, time
n = []
signal.signal(signal.SIGTERM, lambda *a: n.append(1))
import os
open(sys.argv[1] + ".ready", "w").write(str(os.getpgid(0)))
t = time.time()
while time.time() - t < 3:
    time.sleep(0.05)
open(sys.argv[1], "w").write(str(len(n)))
"""

_LAUNCH = """
import sys
from pathlib import Path
from liggghts_drum.liggghts.launcher import Launcher
out = Path(sys.argv[1])
Launcher(np=1).run([sys.executable, "-c", sys.argv[2], str(out / "count")], out, out / "log")
"""


def test_scancel_reaches_the_solver_once(tmp_path):
    """In a SLURM job SIGTERM goes to every process: the launcher must not add a second one."""
    import signal as sig
    import subprocess

    from faultkit import wait_for

    for slurm, signal_solver_too in ((True, True), (False, False)):
        d = tmp_path / f"slurm{slurm}"
        d.mkdir()
        env = {**os.environ, **({"SLURM_JOB_ID": "9"} if slurm else {})}
        env.pop("SLURM_JOB_ID", None) if not slurm else None
        p = subprocess.Popen([sys.executable, "-c", _LAUNCH, str(d), _COUNTING_SOLVER], env=env)
        wait_for(lambda d=d: (d / "count.ready").exists() and (d / "count.ready").read_text(), 60, "the solver")
        os.kill(p.pid, sig.SIGTERM)  # to the launcher (the job's batch step)
        if signal_solver_too:  # and, as slurmd does, to the solver's own process group
            os.killpg(int((d / "count.ready").read_text()), sig.SIGTERM)
        p.wait(timeout=60)
        assert (d / "count").read_text() == "1", (slurm, (d / "count").read_text())


def test_a_point_log_has_a_heartbeat_line_per_tally(tmp_path, monkeypatch, caplog):
    """``sweep --point`` (a SLURM task's log, the pool's sweep.log) says the run is alive at each tally."""
    import logging

    from faultkit import short_small_toml

    from liggghts_drum import runfolder
    from liggghts_drum.scene import from_dict
    from liggghts_drum.sweep.execute import run_point

    monkeypatch.setattr(runfolder, "TALLY_EVERY_S", 0.3)
    import tomllib

    scene = from_dict(tomllib.loads(short_small_toml()))
    point = tmp_path / "pt"
    runfolder.RunFolder(point).claim(scene)
    with caplog.at_level(logging.INFO):  # the root only: the heartbeat logger is on because run_point says so
        assert run_point(point) == 0
    beats = [r.getMessage() for r in caplog.records if r.name == "liggghts_drum.heartbeat"]
    assert beats and all(b.startswith("heartbeat: pt step ") and "CPU s" in b for b in beats), beats
    runfolder.heartbeat(False)
