"""Class: SLURM edge cases a real cluster showed (issue 24 § 4).

- ``--mpi srun`` where the cluster's MpiDefault is none: Debian's OpenMPI needs ``--mpi=pmix``, so
  the launcher passes it (``LIGGGHTS_DRUM_SRUN_MPI`` names another plugin, empty for none).
- A point's attempt records the array task (``7_0``), not only the task's own job id.
- ``sweep --launcher slurm`` on a finished workspace says there is nothing to submit, exit 0.
"""

import json
import os
import sys

from proc import run

from liggghts_drum.liggghts.launcher import SRUN_MPI_ENV, Launcher


def _fake_bin(tmp_path, monkeypatch):
    fake = tmp_path / "bin"
    fake.mkdir()
    for name in ("srun", "liggghts"):
        (fake / name).write_text("#!/bin/sh\n")
        (fake / name).chmod(0o755)
    monkeypatch.setenv("PATH", f"{fake}:{os.environ['PATH']}")
    monkeypatch.setenv("LIGGGHTS_BIN", str(fake / "liggghts"))
    return fake


def test_srun_gets_the_pmix_plugin_unless_told_otherwise(tmp_path, monkeypatch):
    fake = _fake_bin(tmp_path, monkeypatch)
    monkeypatch.delenv(SRUN_MPI_ENV, raising=False)
    cmd = Launcher(np=4, mpirun="srun").command("in.liggghts", "log.liggghts")
    assert cmd[:4] == [str(fake / "srun"), "--ntasks", "4", "--mpi=pmix"]
    monkeypatch.setenv(SRUN_MPI_ENV, "pmi2")
    assert "--mpi=pmi2" in Launcher(np=2, mpirun="srun").command("in.liggghts", "log.liggghts")
    monkeypatch.setenv(SRUN_MPI_ENV, "")
    assert not any(a.startswith("--mpi") for a in Launcher(np=2, mpirun="srun").command("in.liggghts", "x"))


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
