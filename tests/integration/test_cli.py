"""The command line: exit statuses, one-line errors, no tracebacks."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "reference" / "third2010" / "scenes" / "small.toml"


def cli(*args, env=None, cwd=None):
    e = dict(os.environ, **(env or {}))
    return subprocess.run(
        [sys.executable, "-m", "liggghts_drum", *map(str, args)],
        capture_output=True,
        text=True,
        env=e,
        cwd=cwd,
        timeout=600,
    )


@pytest.mark.parametrize(
    "body,key",
    [
        ('[drum]\nrpm = "fast"\n[particles]\ncount = 10\n', "drum.rpm"),
        ("[drum]\nrpmm = 10\n[particles]\ncount = 10\n", "drum.rpmm"),
        ("[particles]\ncount = 10\nshape = 'cube'\n", "particles.shape"),
        ("[particles]\n", "particles.count"),
        ("[run]\nseed = 0\n[particles]\ncount = 10\n", "run.seed"),
    ],
)
def test_bad_scene_exits_2_with_one_line(tmp_path, body, key):
    scene = tmp_path / "bad.toml"
    scene.write_text(body)
    for cmd in ("render", "run"):
        r = cli(cmd, scene, "-o", tmp_path / f"out_{cmd}")
        assert r.returncode == 2
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"error: {key}: ")
        assert "Traceback" not in r.stderr


def test_bad_arguments_exit_2(tmp_path):
    r = cli("run", SMALL, "-o", tmp_path / "x", "--np", "zero")
    assert r.returncode == 2 and r.stderr.startswith("error: ") and "--np" in r.stderr
    r = cli("run", tmp_path / "missing.toml", "-o", tmp_path / "y")
    assert r.returncode == 2 and "error: scene file:" in r.stderr


def test_missing_binary_says_how_to_install(tmp_path):
    r = cli("run", SMALL, "-o", tmp_path / "z", "--no-analysis", env={"LIGGGHTS_BIN": "liggghts-not-here"})
    assert r.returncode == 2
    assert "apt-get install --no-install-recommends liggghts" in r.stderr and "Traceback" not in r.stderr


def test_render_writes_files(tmp_path):
    r = cli("render", SMALL, "-o", tmp_path / "deck")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "deck" / "in.liggghts").read_text().startswith('# LIGGGHTS deck for scene "small"')
    assert (tmp_path / "deck" / "scene.toml").exists() and (tmp_path / "deck" / "initial.data").exists()


@pytest.mark.liggghts
def test_failed_simulation_exits_1_with_folder_and_log_tail(tmp_path):
    scene = tmp_path / "blowup.toml"
    scene.write_text(
        SMALL.read_text().replace("[run]", "[contact]\neta_n = 0.0\neta_t = 0.0\n\n[run]\ndt_fraction = 1.0")
    )
    r = cli("run", scene, "-o", tmp_path / "run", "-q")
    assert r.returncode == 2 and "error: run.dt_fraction: 1.0" in r.stderr  # refused before launch (guards.py)
    r = cli("run", scene, "-o", tmp_path / "run", "-q", "--allow-inaccurate")
    assert r.returncode == 1
    assert "error: simulation failed:" in r.stderr and str(tmp_path / "run") in r.stderr
    assert "log tail:" in r.stderr and "Lost atoms" in r.stderr
    assert "Traceback" not in r.stderr
