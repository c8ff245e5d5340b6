"""``--launcher slurm`` scripts and the sweep command line (no simulation runs)."""

import os
import subprocess
import sys

from test_sweep_pool import SCENES, fake_run_scene

from liggghts_drum.sweep import parse_sweep
from liggghts_drum.sweep.slurm import write_slurm
from liggghts_drum.sweep.workspace import Workspace

ROOT = SCENES.parents[2]


def cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "liggghts_drum", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd or ROOT,
        timeout=300,
    )


def write_sweep(tmp_path, body='[sweep.product]\n"contact.mu_p" = [0.3, 0.7]\n'):
    f = tmp_path / "s.toml"
    f.write_text(f'[sweep]\nname = "s"\nbase = "{SCENES / "small.toml"}"\nworkspace = "{tmp_path / "ws"}"\n' + body)
    return f


def test_slurm_scripts_pass_bash_n_and_name_the_right_commands(tmp_path):
    f = write_sweep(tmp_path)
    r = cli(
        "sweep", f, "--launcher", "slurm", "--np", "2", "--jobs", "8", "--slurm-partition", "short", "--sbatch=--mem=2G"
    )
    assert r.returncode == 0, r.stderr
    folder = tmp_path / "ws" / "slurm"
    array, collect, submit = (folder / n for n in ("array.sbatch", "collect.sbatch", "submit.sh"))
    for script in (array, collect, submit):
        assert subprocess.run(["bash", "-n", str(script)], capture_output=True).returncode == 0, script
    text = array.read_text()
    assert "#SBATCH --array=0-1%8" in text and "#SBATCH --ntasks=2" in text
    assert "#SBATCH --partition=short" in text and "#SBATCH --mem=2G" in text
    assert '-m liggghts_drum sweep --point "$WS/$POINT"' in text and sys.executable in text
    assert "-m liggghts_drum sweep --collect" in collect.read_text()
    assert "sbatch --parsable array.sbatch" in submit.read_text() and "afterany" in submit.read_text()
    points = (folder / "points.txt").read_text().split()
    assert len(points) == 2 and all((tmp_path / "ws" / p / "scene.toml").exists() for p in points)
    # --np 2 is in the scenes the tasks will run
    assert all("np = 2" in (tmp_path / "ws" / p / "scene.toml").read_text() for p in points)


def test_slurm_array_task_runs_its_point(tmp_path):
    """A task of the array (here: bash, task id 1) runs the point command on the right folder."""
    sw = parse_sweep(
        {
            "sweep": {
                "name": "s",
                "base": "scenes/small.toml",
                "workspace": str(tmp_path / "ws"),
                "product": {"contact.mu_p": [0.3, 0.7]},
            }
        },
        folder=SCENES.parent,
    )
    ws = Workspace(sw.workspace)
    ws.prepare(sw)
    for p in sw.points:  # done already, so the task returns at once without simulating
        fake_run_scene(p.scene, ws.point_dir(p.digest))
    paths = write_slurm(ws, [p.digest for p in sw.points], name="s")
    env = dict(os.environ, SLURM_ARRAY_TASK_ID="1")
    r = subprocess.run(["bash", str(paths["array"])], env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr + (ws.point_dir(sw.points[1].digest) / "sweep.log").read_text()
    r = subprocess.run(["bash", str(paths["collect"])], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert (ws.root / "summary.csv").read_text().count("\n") == 3


def test_bad_sweep_file_exits_2_with_one_line(tmp_path):
    f = write_sweep(tmp_path, '[sweep.product]\n"particles.mu_p" = [0.3]\n')
    r = cli("sweep", f)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1
    assert lines[0].startswith("error: sweep.product.particles.mu_p: ")
    assert "Traceback" not in r.stderr


def test_too_many_jobs_exit_2(tmp_path):
    r = cli("sweep", write_sweep(tmp_path), "--jobs", str((os.cpu_count() or 1) + 1), "--dry-run")
    assert r.returncode == 0  # a dry run launches nothing
    r = cli("sweep", write_sweep(tmp_path), "--jobs", "64", "--np", "64", "-q")
    assert r.returncode == 2 and r.stderr.startswith("error: --np") and "Traceback" not in r.stderr


def test_dry_run_lists_points(tmp_path):
    r = cli("sweep", write_sweep(tmp_path), "--dry-run", "-o", tmp_path / "other")
    assert r.returncode == 0 and r.stdout.count("pending") == 2 and "small_mu_p0.3" in r.stdout
    assert str(tmp_path / "other") in r.stdout  # -o (as README writes it) is the workspace
    assert not (tmp_path / "ws").exists() and not (tmp_path / "other").exists()
