"""The run object: a cached derived scene, one RunFolder per path passed down, the attempt apart."""

from pathlib import Path

import numpy as np

from liggghts_drum import scene as scene_mod
from liggghts_drum.scene import derive, load

SMALL = Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes" / "small.toml"


def test_derive_is_computed_once_per_scene_and_equal_to_the_computation(monkeypatch):
    s = load(SMALL)
    calls = []
    inner = scene_mod._derive
    monkeypatch.setattr(scene_mod, "_derive", lambda sc: calls.append(sc) or inner(sc))
    scene_mod._derived_of.cache_clear()
    d = derive(s)
    assert derive(s) is d and derive(load(SMALL)) is d  # an equal scene shares it
    assert d == inner(s) and len(calls) == 1
    other = s.replace(**{"drum.rpm": 20.0})
    assert derive(other).omega_radps == 2 * d.omega_radps and len(calls) == 2


def test_one_runfolder_per_path_is_passed_down_to_the_engine_and_the_deck(tmp_path, monkeypatch):
    """``run`` opens one RunFolder: the workflow's is the engine's and the deck's (no second lock holder)."""
    from liggghts_drum import runfolder
    from liggghts_drum.workflow import run_scene

    made = []
    init = runfolder.RunFolder.__init__

    def counting(self, path, key="-o"):
        made.append(Path(path).resolve())
        init(self, path, key)

    monkeypatch.setattr(runfolder.RunFolder, "__init__", counting)
    scene = load(SMALL).replace(**{"engine.name": "numpy", "run.revolutions": 0.02, "run.settle_s": 0.01})
    record = run_scene(scene, tmp_path / "run", progress=False, analyze=False)
    assert record["status"] == "ok"
    assert made.count((tmp_path / "run").resolve()) == 1, made


def test_a_new_folders_initial_state_is_generated_once(tmp_path, monkeypatch):
    import liggghts_drum.deck.initial as initial_mod
    from liggghts_drum.liggghts.runner import LiggghtsEngine

    calls = []
    generate = initial_mod.generate
    monkeypatch.setattr(initial_mod, "generate", lambda *a: calls.append(a) or generate(*a))
    paths = LiggghtsEngine().write_input(load(SMALL), tmp_path / "run")
    assert len(calls) == 1 and paths["initial"].exists()  # the set-up check's state, written by the deck
    LiggghtsEngine().write_input(load(SMALL), tmp_path / "run")  # an existing folder: the deck generates it
    assert len(calls) == 2


def test_the_deck_is_a_pure_writer_of_the_folder_it_is_given(tmp_path):
    """render writes the deck's files into a directory and nothing else: no identity, no lock, no subfolders."""
    from liggghts_drum.deck.initial import generate
    from liggghts_drum.deck.render import render

    scene = load(SMALL)
    paths = render(scene, tmp_path, initial=generate(scene))
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in paths.values())
    assert set(paths) == {"data", "initial", "deck"}
    again = tmp_path / "again"
    again.mkdir()
    render(scene, again)  # the same state when it generates its own (deterministic for run.seed)
    assert all((again / paths[k].name).read_bytes() == paths[k].read_bytes() for k in ("data", "deck"))
    with np.load(paths["initial"]) as a, np.load(again / "initial.npz") as b:  # the zip's times differ
        assert sorted(a.files) == sorted(b.files) and all(np.array_equal(a[k], b[k]) for k in a.files)


def test_an_attempt_is_its_own_record_round_trip(tmp_path):
    from liggghts_drum.runfolder import Attempt, RunFolder

    scene = load(SMALL)
    folder = RunFolder(tmp_path)
    with folder.lock():
        folder.claim(scene)
        attempt = folder.begin(scene, engine="numpy")
        assert isinstance(attempt, Attempt) and folder.attempt is attempt
        assert attempt.record == folder.record() and attempt.entry["resumed_from_step"] == 0
        attempt.tally(wall_s=1.0, cpu_s=1.0, particle_steps=10, last_step=1)
        assert folder.record()["attempts"][-1]["cost_so_far"] is True
        written = attempt.end("ok", wall_s=2.0, cpu_s=2.0, particle_steps=20)
    assert written == folder.record() == attempt.record and folder.attempt is None
    assert written["status"] == "ok" and written["attempts"][-1]["outcome"] == "ok" and written["wall_s"] == 2.0
