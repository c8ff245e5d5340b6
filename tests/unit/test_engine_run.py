"""The numpy engine's run folder: dumps in LIGGGHTS format, initial state shared with the deck,
restart and resume onto the same trajectory, blow-up detection."""

from __future__ import annotations

import filecmp

import numpy as np
import pytest

from liggghts_drum import frames
from liggghts_drum.deck import initial
from liggghts_drum.engine import build, run
from liggghts_drum.engine import runner as run_mod
from liggghts_drum.errors import RunFailure
from liggghts_drum.scene import derive, from_dict


def tiny(**over):
    data = {
        "name": "tiny",
        "drum": {"diameter_m": 0.036, "length_m": 0.014, "rpm": 60.0, "wall": "primitive", "end_caps": "periodic"},
        "particles": {"count": 12, "diameter_m": 0.003},
        "run": {"settle_s": 0.004, "revolutions": 0.012, "dump_interval_s": 0.002, "restart_interval_s": 0.003},
        "engine": {"name": "numpy"},
    }
    for key, value in over.items():
        sec, _, name = key.partition(".")
        data.setdefault(sec, {})[name] = value
    return from_dict(data)


def test_run_writes_liggghts_dumps_and_initial_state(tmp_path):
    scene = tiny(**{"lifters.enabled": True})
    d = derive(scene)
    calls = []
    out = run(scene, tmp_path, progress=lambda s, t: calls.append((s, t)))
    assert out["status"] == "ok" and out["steps"] == d.total_steps == out["final_step"]
    assert out["particle_steps"] == 12 * d.total_steps and out["n_particles"] == 12
    assert calls[-1] == (d.total_steps, d.total_steps)
    dumps = sorted((tmp_path / "dumps").glob("dump.*.txt"))
    steps = list(range(0, d.total_steps + 1, d.dump_every_steps))
    assert [p.name for p in dumps] == [f"dump.{s:010d}.txt" for s in steps]
    fr = frames.read_frames(dumps[-1])[0]
    assert fr.step == steps[-1] and fr.natoms == 12  # lifters are not dumped
    assert fr.names == list(run_mod.DUMP_COLUMNS)
    assert fr.boundary == ("ff", "ff", "pp")
    assert np.all(fr["type"] == 1) and np.all(fr["mol"] == 0)
    assert np.hypot(fr["x"], fr["y"]).max() < 0.018
    # The initial state is the generator's and is reused on the next build.
    init = initial.generate(scene, d)
    first = frames.read_frames(dumps[0])[0]
    np.testing.assert_allclose(
        np.column_stack([first["x"], first["y"], first["z"]]), init.sphere_pos_m, rtol=1e-5, atol=1e-8
    )
    assert (tmp_path / "initial.npz").exists()


def test_resume_continues_the_same_trajectory(tmp_path):
    scene = tiny(**{"particles.shape": "clump", "engine.integrator": "ab3", "engine.contact_law": "paper"})
    d = derive(scene)
    whole, parts = tmp_path / "whole", tmp_path / "parts"
    run(scene, whole)
    first = run(scene, parts, stop_after_steps=d.settle_steps + 37)
    assert first["status"] == "stopped"
    second = run(scene, parts)
    assert second["status"] == "ok" and second["final_step"] == d.total_steps
    assert first["steps"] + second["steps"] == d.total_steps
    names = sorted(p.name for p in (whole / "dumps").glob("*.txt"))
    assert names == sorted(p.name for p in (parts / "dumps").glob("*.txt"))
    for name in names:
        assert filecmp.cmp(whole / "dumps" / name, parts / "dumps" / name, shallow=False), name
    fr = frames.read_frames(sorted((whole / "dumps").glob("*.txt"))[-1])[0]
    assert fr.natoms == 24 and sorted(set(fr["mol"].tolist())) == list(range(1, 13))


def test_resume_does_not_rewrite_finished_dumps(tmp_path):
    scene = tiny()
    d = derive(scene)
    run(scene, tmp_path, stop_after_steps=d.dump_every_steps + 1)
    first = tmp_path / "dumps" / f"dump.{d.dump_every_steps:010d}.txt"
    first.write_text(first.read_text() + "# marker\n")
    run(scene, tmp_path)
    assert first.read_text().endswith("# marker\n")


@pytest.mark.parametrize("wall", ["mesh", "primitive"])
def test_mesh_and_flat_caps_keep_particles_inside(wall, tmp_path):
    scene = tiny(**{"drum.wall": wall, "drum.end_caps": "flat", "drum.facets": 24})
    out = run(scene, tmp_path)
    fr = frames.read_frames(sorted((tmp_path / "dumps").glob("*.txt"))[-1])[0]
    assert out["status"] == "ok" and fr.boundary == ("ff", "ff", "ff")
    assert np.abs(fr["z"]).max() < 0.007


def test_blow_up_is_a_run_failure(tmp_path):
    scene = tiny()
    sim = build(scene)
    sim.state.v[3, 0] = np.nan
    with pytest.raises(RunFailure, match="non-finite"):
        run_mod.check(sim, tmp_path, 1.0)
    sim = build(scene)
    sim.state.x[2] = [0.05, 0.0, 0.0]
    with pytest.raises(RunFailure, match="left the drum"):
        run_mod.check(sim, tmp_path, 1.0)
    sim = build(scene)
    sim.max_overlap_ratio = 0.3
    with pytest.raises(RunFailure, match="overlap"):
        run_mod.check(sim, tmp_path, 1.0)
    sim = build(scene)
    sim.state.v[:] = 10.0
    with pytest.raises(RunFailure, match="kinetic energy"):
        run_mod.check(sim, tmp_path, 1e-6)


def test_numpy_run_folder_is_resumable_through_the_workflow(tmp_path):
    """A numpy run folder carries scene.toml like a LIGGGHTS one, so re-running it resumes."""
    from liggghts_drum.scene import from_dict, load
    from liggghts_drum.workflow import run_scene

    scene = from_dict(
        {
            "name": "np_tiny",
            "drum": {"diameter_m": 0.03, "length_m": 0.012, "end_caps": "periodic"},
            "particles": {"count": 20, "diameter_m": 0.003},
            "run": {"settle_s": 0.01, "revolutions": 0.002, "dump_interval_s": 0.005},
            "engine": {"name": "numpy"},
        }
    )
    first = run_scene(scene, tmp_path, progress=False, analyze=False, stop_at_step=100)
    assert load(tmp_path / "scene.toml") == scene
    again = run_scene(scene, tmp_path, progress=False, analyze=False)
    assert again["status"] == "ok" and first["status"] in ("ok", "stopped")
