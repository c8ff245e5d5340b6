"""One engine interface: a registry by name, one template (prepare / execute / read) that both
engines go through, the same run.json record, and the numpy engine honouring its time limit."""

import shutil

import pytest

from liggghts_drum import engines, workflow
from liggghts_drum.engine.runner import NumpyEngine, newest_restart, restart_step
from liggghts_drum.errors import InputError, RunStopped
from liggghts_drum.liggghts.launcher import Launcher
from liggghts_drum.liggghts.runner import LiggghtsEngine
from liggghts_drum.runfolder import RunFolder
from liggghts_drum.scene import from_dict


def tiny(engine="numpy", **over):
    data = {
        "name": "np_tiny",
        "drum": {"diameter_m": 0.03, "length_m": 0.012, "end_caps": "periodic"},
        "particles": {"count": 20, "diameter_m": 0.003},
        "run": {"settle_s": 0.01, "revolutions": 0.004, "dump_interval_s": 0.005, "restart_interval_s": 0.01},
        "engine": {"name": engine},
    }
    for key, value in over.items():
        sec, _, name = key.partition(".")
        data.setdefault(sec, {})[name] = value
    return from_dict(data)


def test_registry_finds_each_engine_by_the_scene_name():
    assert engines.names() == ("liggghts", "numpy")
    assert isinstance(engines.engine_for(tiny("numpy")), NumpyEngine)
    assert isinstance(engines.engine_for(tiny("liggghts")), LiggghtsEngine)
    assert all(engines.get(n).name == n for n in engines.names())
    from liggghts_drum.cli import build_parser

    run = build_parser()._subparsers._group_actions[0].choices["run"]
    assert next(a for a in run._actions if a.dest == "engine").choices == engines.names()


def test_what_each_engine_says_about_itself():
    lig, num = engines.get("liggghts"), engines.get("numpy")
    spheres, clumps = tiny("liggghts", **{"engine.np": 2}), tiny("liggghts", **{"particles.shape": "clump"})
    assert lig.ranks(spheres) == 2 and lig.parallel(spheres) and not lig.parallel(clumps)
    assert LiggghtsEngine(Launcher(np=3)).ranks(spheres) == 3  # the profile decides the ranks
    with pytest.raises(InputError, match="engine.np"):
        lig.check(clumps.replace(**{"engine.np": 2}))
    ab3 = tiny(**{"engine.integrator": "ab3", "engine.np": 4})
    assert num.ranks(ab3) == 1 and not num.parallel(ab3) and num.integrator(ab3) == "ab3"
    assert lig.integrator(ab3.replace(**{"engine.name": "liggghts"})) == "verlet"


def test_sweep_plans_ranks_through_the_engine():
    from liggghts_drum.sweep import with_np
    from liggghts_drum.sweep.spec import Point, Series, Sweep

    pts = tuple(
        Point(s, ("a",), {})
        for s in (tiny("liggghts"), tiny("numpy", **{"run.seed": 7}), tiny("liggghts", **{"particles.shape": "clump"}))
    )
    sw = with_np(Sweep("s", "", ".", (Series("a", (), None),), pts, "test"), 2)
    assert [p.scene.engine.np for p in sw.points] == [2, 1, 1]


def test_numpy_timeout_is_recorded_stopped_and_resumes(tmp_path):
    # ~10x the 0.3 s limit of stepping: at tiny()'s length an idle core finished first (flaky in CI)
    scene = tiny(**{"run.revolutions": 0.04})
    with pytest.raises(RunStopped) as err:
        workflow.run_scene(scene, tmp_path, timeout_s=0.3, progress=False, analyze=False)
    assert err.value.exit_status == 3 and "time limit" in err.value.one_line()
    rec = RunFolder(tmp_path).record()
    assert rec["status"] == "stopped" and rec["findings"][0]["check"] == "timeout"
    stopped = rec["last_step"]
    line = err.value.details()  # a planned stop: one line, no "simulation failed", no log tail
    assert line.startswith(f"stopped at step {stopped} of {rec['total_steps']}; resume with: ") and "\n" not in line
    assert 0 < stopped < rec["total_steps"] and restart_step(newest_restart(tmp_path)) == stopped
    again = workflow.run_scene(scene, tmp_path, progress=False, analyze=False)
    assert again["status"] == "ok" and [a["outcome"] for a in again["attempts"]] == ["stopped", "ok"]
    assert again["attempts"][1]["resumed_from_step"] == stopped
    assert again["particle_steps"] == 20 * again["total_steps"]  # no step counted twice


def test_a_runner_error_ends_the_attempt_interrupted(tmp_path, monkeypatch):
    def broken(self, scene, folder, job, *, timeout_s, progress):
        raise RuntimeError("a bug in the display")

    monkeypatch.setattr(NumpyEngine, "execute", broken)
    with pytest.raises(RuntimeError):
        workflow.run_scene(tiny(), tmp_path, progress=False, analyze=False)
    rec = RunFolder(tmp_path).record()
    assert rec["status"] == "interrupted" and rec["attempts"][-1]["outcome"] == "interrupted"


@pytest.mark.liggghts
@pytest.mark.skipif(shutil.which("liggghts") is None, reason="liggghts binary not on PATH")
def test_both_engines_write_the_same_record(tmp_path):
    records = {}
    for name in engines.names():
        scene = tiny(name)
        records[name] = workflow.run_scene(scene, tmp_path / name, progress=False, analyze=False, stop_at_step=40)
        assert records[name]["status"] == "stopped" and records[name]["engine"] == name
    common = {
        "status",
        "engine",
        "scene",
        "scene_digest",
        "derived",
        "liggghts_version",
        "liggghts_drum_version",
        "command",
        "np",
        "host",
        "user",
        "started",
        "finished",
        "attempts",
        "wall_s",
        "cpu_s",
        "particle_steps",
        "last_step",
        "total_steps",
        "warnings",
        "particle_steps_per_s_per_rank",
    }
    for rec in records.values():
        assert common <= set(rec) and rec["last_step"] == 40 and rec["particle_steps"] == 20 * 40
    assert set(records["liggghts"]["attempts"][0]) == set(records["numpy"]["attempts"][0])


def _counted(monkeypatch) -> list:
    """Every initial-state generation from here on (the set-up check's and the inputs')."""
    import liggghts_drum.deck.initial as initial_mod

    calls = []
    generate = initial_mod.generate
    monkeypatch.setattr(initial_mod, "generate", lambda *a: calls.append(a) or generate(*a))
    return calls


def test_the_set_up_check_is_the_engines_and_runs_before_the_folder_is_claimed(tmp_path, monkeypatch):
    num, crowded = NumpyEngine(), tiny(**{"particles.count": 100000})
    with pytest.raises(InputError, match="fit") as err:
        num.check(crowded)  # no folder: a new one
    assert err.value.key == "particles.count" and err.value.exit_status == 2
    # Engine.run refuses it before the claim: a new folder is left as it was, absent or empty
    with pytest.raises(InputError, match="fit"):
        num.run(crowded, tmp_path / "new", progress=False)
    assert not (tmp_path / "new").exists()
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="fit"):
        num.run(crowded, tmp_path / "empty", progress=False)
    assert not RunFolder(tmp_path / "empty").scene_file.exists()
    # a new folder's check returns the state its inputs start from; one holding the scene is not set up
    calls = _counted(monkeypatch)
    state = num.check(tiny(), RunFolder(tmp_path / "empty"))
    assert state.n_bodies == 20 and len(calls) == 1
    held = RunFolder(tmp_path / "held")
    with held.lock():
        held.claim(tiny())
    assert num.check(tiny(), held) is None and len(calls) == 1
    # a folder holding another scene is not set up either: the claim refuses it, as before
    with pytest.raises(InputError, match="other parameters"):
        num.run(crowded, held, progress=False)
    assert len(calls) == 1
    # the engine's limits come first: a clump scene on two LIGGGHTS ranks is refused before set-up
    clumps = tiny("liggghts", **{"particles.shape": "clump", "particles.count": 100000, "engine.np": 2})
    with pytest.raises(InputError, match="engine.np"):
        LiggghtsEngine().check(clumps)
    assert len(calls) == 1


def test_a_numpy_run_generates_a_new_folders_state_once_and_a_resume_none(tmp_path, monkeypatch):
    calls = _counted(monkeypatch)
    scene, folder = tiny(), tmp_path / "run"
    d = engines.derive(scene)
    first = NumpyEngine().run(scene, folder, progress=False, stop_at_step=d.settle_steps // 2)
    assert first["status"] == "stopped" and len(calls) == 1 and (folder / "initial.npz").exists()
    rec = NumpyEngine().run(scene, folder, progress=False)
    assert rec["status"] == "ok" and rec["attempts"][1]["resumed_from_step"] > 0 and len(calls) == 1
