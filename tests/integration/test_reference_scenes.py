"""Every reference scene renders and runs a few steps on the real binary with all its particles."""

from pathlib import Path

import numpy as np
import pytest

from liggghts_drum.liggghts.runner import run_liggghts, sphere_count
from liggghts_drum.scene import load

pytestmark = pytest.mark.liggghts
SCENES = sorted((Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes").glob("*.toml"))


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_reference_scene_runs_a_few_steps(path, tmp_path):
    scene = load(path)
    record = run_liggghts(scene, tmp_path, progress=False, stop_at_step=20)
    assert record["status"] == "stopped" and record["last_step"] == 20
    placed = np.loadtxt(tmp_path / "initial_placed.txt", skiprows=9, ndmin=2)
    assert len(placed) == sphere_count(scene)
    # LIGGGHTS holds the very state Python generated (6-digit dump precision).
    init = np.load(tmp_path / "initial.npz")
    ids = placed[:, 0].astype(int)
    pos = placed[np.argsort(ids)][:, 2 + (scene.particles.shape == "clump") : 5 + (scene.particles.shape == "clump")]
    assert np.abs(pos - init["sphere_pos_m"]).max() < 1e-6
