"""Class: a blown-up state is a failed run, never a traceback (issue 24 § 0).

A numpy run whose state leaves every bound between two of its checks (positions at 1e300 m) used to
reach scipy's KD-tree, which raises an unrelated ``ValueError`` ("floating point overflow") from
``query_pairs``; ``crosscheck --quick`` then crashed in its stability scan instead of recording the
run as unstable. The state is now tested where it is used (the neighbour-list build) and the failure
reaches the user as :class:`RunFailure` naming the step, the crosscheck as an ``unstable`` record.
"""

import numpy as np
import pytest
from faultkit import SMALL

from liggghts_drum.crosscheck.common import record_numpy
from liggghts_drum.crosscheck.failure import frame_failure
from liggghts_drum.engine.neighbours import NeighbourList
from liggghts_drum.engine.runner import build, newest_restart, run
from liggghts_drum.errors import BlowUp, RunFailure
from liggghts_drum.frames import Frame
from liggghts_drum.scene import load


@pytest.mark.parametrize("bad", [np.inf, np.nan, 1e300])
def test_neighbour_build_refuses_a_blown_up_state(bad):
    nl = NeighbourList(0.001, np.arange(4), bound=1.0)
    pos = np.zeros((4, 3))
    pos[:, 0] = [0.0, 0.003, 0.006, 0.009]
    pos[2, 2] = bad
    with pytest.raises(BlowUp, match="blew up|beyond any drum"):
        nl.build(pos, np.full(4, 0.0015))


def test_a_sane_state_builds_as_before():
    nl = NeighbourList(0.001, np.arange(3), bound=1.0)
    pos = np.array([[0.0, 0.0, 0.0], [0.0029, 0.0, 0.0], [0.5, 0.0, 0.0]])
    nl.build(pos, np.full(3, 0.0015))
    assert (nl.i.tolist(), nl.j.tolist()) == ([0], [1])


def _short(tmp_path):
    return load(SMALL).replace(**{"run.revolutions": 0.05, "run.settle_s": 0.02, "run.restart_interval_s": 0.01})


def test_numpy_run_blown_up_between_checks_fails_naming_the_step(tmp_path):
    """A restart whose state is at 1e300 m: the next rebuild finds it, the run fails with the step."""
    scene = _short(tmp_path)
    run_dir = tmp_path / "run"
    info = run(scene, run_dir, stop_after_steps=400)
    assert info["status"] == "stopped"
    restart = newest_restart(run_dir)
    with np.load(restart) as data:
        arrays = dict(data)
    arrays["x"] = arrays["x"].copy()
    arrays["x"][7] = [1e300, 0.0, 0.0]
    arrays["nl_ref"] = np.zeros((0, 3))  # as after a build at the old state: the next step rebuilds
    np.savez(restart, **arrays)
    with pytest.raises(RunFailure) as exc:
        run(scene, run_dir, stop_after_steps=800)
    assert "beyond any drum" in exc.value.reason and f"at step {int(arrays['step']) + 1}" in exc.value.reason


def test_crosscheck_records_a_blow_up_as_non_finite(tmp_path):
    sim = build(_short(tmp_path))
    sim.state.x[3] = [1e300, 0.0, 0.0]
    sim.nl.ref = None
    rec = record_numpy(sim, 5)
    assert not np.isfinite(rec["pos"][-1]).all()


def test_frame_screen_reports_a_sphere_through_a_cap_before_the_overlap_search():
    scene = load(SMALL).replace(**{"drum.end_caps": "flat"})
    n = 4
    cols = {
        "id": np.arange(1, n + 1),
        "x": np.array([0.0, 0.004, 0.0, 0.004]),
        "y": np.array([-0.02, -0.02, -0.025, -0.025]),
        "z": np.array([0.0, 0.0, 1e300, 0.0]),
        "vx": np.zeros(n),
        "vy": np.zeros(n),
        "vz": np.zeros(n),
        "radius": np.full(n, 0.002),
    }
    box = np.array([[-0.03, 0.03], [-0.03, 0.03], [-0.008, 0.008]])
    why = frame_failure(Frame(100, box, ("ff", "ff", "ff"), cols), scene, n)
    assert why is not None and "end cap" in why
