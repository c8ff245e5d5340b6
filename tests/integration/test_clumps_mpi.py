"""Why clump scenes stay on one rank: LIGGGHTS 3.8 multisphere bodies deform at the rank boundary.

Issue 11 asked to lift the one-rank restriction if a 2-rank clump run held up. It does not. A
half-full small drum of 280 two-sphere clumps, 3,000 steps: on one rank every body keeps its exact
sphere separation (a + b, to the dump's 1e-8 m; the periodic axis unwrapped); on two ranks, bodies
near the plane the ranks split at (y = 0) come apart by up to 0.3 mm (8 % of a diameter) within
3,000 steps, the error growing. (A trajectory match is no test: a dense bed is chaotic, and the
two decompositions sum forces in another order.) This test runs the 2-rank case through the
launcher directly (``run`` refuses it) and asserts the deformation, so that a LIGGGHTS that fixes
it fails here and the restriction in ``liggghts/runner.py`` can go; the one-rank control asserts
the check itself is sound.
"""

import numpy as np
import pytest

from liggghts_drum.frames import read_frames
from liggghts_drum.liggghts.launcher import Launcher
from liggghts_drum.liggghts.runner import LiggghtsEngine, run_liggghts
from liggghts_drum.scene import load

pytestmark = pytest.mark.liggghts
STEPS = 3000


def _scene(root):
    return load(root / "reference" / "third2010" / "scenes" / "small.toml").replace(
        **{
            "particles.shape": "clump",
            "particles.count": 280,
            "particles.db_ratio": 0.5,
            "run.settle_s": 0.05,
            "run.dump_interval_s": 0.005,
        }
    )


def _worst_deformation(folder, length_m, n_bodies=280):
    """Per dump: the largest |sphere separation - (a + b)| over the bodies (periodic z unwrapped)."""
    worst = []
    for f in sorted(folder.glob("dumps/dump.*.txt"), key=lambda p: int(p.name.split(".")[1])):
        fr = read_frames(f)[0]
        mol, rad = np.asarray(fr["mol"]), np.asarray(fr["radius"])
        order = np.lexsort((-rad, mol))  # per body: big sphere, then small
        assert np.array_equal(mol[order][0::2], mol[order][1::2]) and len(mol) == 2 * n_bodies
        xyz = np.column_stack([np.asarray(fr[c]) for c in "xyz"])[order]
        dv = xyz[0::2] - xyz[1::2]
        dv[:, 2] -= length_m * np.round(dv[:, 2] / length_m)
        worst.append(float(np.abs(np.linalg.norm(dv, axis=1) - rad[order][0::2] - rad[order][1::2]).max()))
    return worst


def test_one_rank_keeps_every_body_rigid(tmp_path, request):
    scene = _scene(request.config.rootpath)
    run_liggghts(scene, tmp_path, progress=False, stop_at_step=STEPS)
    worst = _worst_deformation(tmp_path, scene.drum.length_m)
    assert len(worst) >= 10 and max(worst) < 5e-7, worst


def test_two_ranks_deform_bodies_at_the_boundary(tmp_path, request):
    scene = _scene(request.config.rootpath)
    paths = LiggghtsEngine().write_input(scene, tmp_path, end_step=STEPS)
    launcher = Launcher(np=2)
    outcome = launcher.run(launcher.command(paths["deck"].name, "log.liggghts"), tmp_path, tmp_path / "stdout.txt")
    assert outcome.code == 0
    assert "1 by 2 by 1 MPI processor grid" in (tmp_path / "log.liggghts").read_text()
    worst = _worst_deformation(tmp_path, scene.drum.length_m)
    # measured: 1.4e-6 m at step 1,160, 3.3e-4 m at step 2,784; one rank stays below 1e-7 m
    assert max(worst) > 1e-5, f"bodies stayed rigid on two ranks ({max(worst):.2e} m): lift the restriction?"
