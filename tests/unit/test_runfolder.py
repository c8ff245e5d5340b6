"""The run folder contract (liggghts_drum.runfolder): identity, lock, status, record."""

import multiprocessing
import os

import pytest

from liggghts_drum import scene as sc
from liggghts_drum.errors import InputError
from liggghts_drum.runfolder import RUN_JSON, FolderBusy, RunFolder, is_locked

SMALL = sc.Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes" / "small.toml"


def small(**over):
    return sc.load(SMALL).replace(**{"run.revolutions": 0.2, "run.settle_s": 0.05, **over})


@pytest.mark.parametrize("name", ['quote"d', "cr\rname", "tab\there", "ünïcødé ✓ 滚筒", "back`tick $(x) 'q'"])
def test_hostile_scene_names_round_trip(tmp_path, name):
    scene = small(name=name)
    path = sc.write_identity(tmp_path, scene)
    back = sc.load(path)
    assert back.name == name and back.digest() == scene.digest()
    folder = RunFolder(tmp_path)
    assert folder.holds(scene)
    assert folder.check(scene) is None  # this scene's folder, no record yet


def test_identity_of_an_old_folder_is_left_alone(tmp_path):
    scene = small()
    path = sc.write_identity(tmp_path, scene)
    text = path.read_text() + "\n# hand-written comment\n"
    path.write_text(text)
    sc.write_identity(tmp_path, scene)
    assert path.read_text() == text


def test_non_utf8_scene_file_is_an_input_error(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_bytes(b'name = "caf\xe9"\n')
    with pytest.raises(InputError, match="UTF-8"):
        sc.load(p)


def test_folder_with_another_scene_or_foreign_files_is_refused(tmp_path):
    a, b = small(), small(**{"drum.rpm": 20.0})
    folder = RunFolder(tmp_path / "run")
    with folder.lock():
        folder.claim(a)
    with pytest.raises(InputError, match="other parameters"):
        folder.check(b)
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "notes.txt").write_text("x")
    with pytest.raises(InputError, match="no scene.toml"):
        RunFolder(tmp_path / "junk").check(a)


def test_a_new_folder_is_one_a_claim_would_give_its_identity(tmp_path):
    """What an engine's set-up check runs for (Engine.check): absent, or empty but for the lock."""
    folder = RunFolder(tmp_path / "new")
    assert folder.new()
    with folder.lock():
        assert folder.new()  # the lock's own file is no file of a run
        folder.claim(small())  # the claim writes the identity and nothing else
    assert not folder.new() and [p.name for p in folder.path.iterdir() if p.name != ".lock"] == ["scene.toml"]
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "notes.txt").write_text("x")
    (tmp_path / "a_file").write_text("x")
    assert not RunFolder(tmp_path / "junk").new() and not RunFolder(tmp_path / "a_file").new()


def _hold(path, ready, release):
    with RunFolder(path).lock():
        ready.set()
        release.wait(30)


def test_lock_refuses_a_second_process_and_names_the_holder(tmp_path):
    ctx = multiprocessing.get_context("fork")
    ready, release = ctx.Event(), ctx.Event()
    p = ctx.Process(target=_hold, args=(tmp_path, ready, release))
    p.start()
    try:
        assert ready.wait(30)
        folder = RunFolder(tmp_path)
        assert folder.locked() and not folder.held_here()
        with pytest.raises(FolderBusy) as err:
            with folder.lock():
                pass
        assert f"pid {p.pid}" in err.value.one_line() and str(tmp_path) in err.value.one_line()
        assert err.value.exit_status == 2 and "\n" not in err.value.one_line()
    finally:
        release.set()
        p.join(30)
    with RunFolder(tmp_path).lock():
        pass


def test_lock_is_reentrant_on_its_folder_which_is_passed_down(tmp_path):
    folder = RunFolder(tmp_path)
    with folder.lock():
        assert RunFolder.of(folder) is folder  # one RunFolder per path along a run
        with RunFolder.of(folder).lock():
            assert is_locked(folder.lock_file)
        assert folder.held_here()
        other = RunFolder(tmp_path)  # a second object of the path is another holder: refused, not merged
        assert other.locked() and not other.held_here()
        with pytest.raises(FolderBusy):
            with other.lock():
                pass
    assert not folder.locked()
    assert RunFolder.of(tmp_path, key="--point").key == "--point"
    assert (tmp_path / ".lock").read_text().split()[0] == str(os.getpid())


def test_status_transitions_and_attempts(tmp_path):
    scene = small()
    folder = RunFolder(tmp_path)
    assert folder.status() == "pending" and folder.state() == ("pending", "")
    with folder.lock():
        folder.claim(scene)
        attempt = folder.begin(scene, engine="numpy")
        assert folder.attempt is attempt and attempt.open
        assert folder.status() == "running" and folder.state()[0] == "running"
        rec = attempt.end(
            "interrupted", reason="stopped by SIGTERM", wall_s=2.0, cpu_s=1.5, particle_steps=30, last_step=10
        )
        assert rec is attempt.record and folder.attempt is None and not attempt.open
        with pytest.raises(RuntimeError):
            attempt.end("ok")  # an attempt is closed once
        rec = folder.begin(scene, engine="numpy", resumed_from_step=10).end(
            "ok", wall_s=1.0, cpu_s=1.0, particle_steps=20
        )
        with pytest.raises(RuntimeError):
            folder.begin(scene, engine="numpy")  # ok is final
    assert folder.finished() and not folder.done() and folder.state()[0] == "interrupted"
    rec = folder.record()
    assert [a["outcome"] for a in rec["attempts"]] == ["interrupted", "ok"]
    assert [a["resumed_from_step"] for a in rec["attempts"]] == [0, 10]
    assert rec["wall_s"] == 3.0 and rec["cpu_s"] == 2.5 and rec["particle_steps"] == 50
    assert "reason" not in rec and rec["scene_digest"] == scene.digest()
    folder.summary_file.parent.mkdir()
    folder.summary_file.write_text("{}")
    assert folder.done() and folder.state() == ("done", "")


def test_running_record_without_a_holder_reads_interrupted(tmp_path):
    scene = small()
    folder = RunFolder(tmp_path)
    with folder.lock():
        folder.claim(scene)
        folder.begin(scene, engine="liggghts")
    assert folder.record()["status"] == "running"
    assert folder.status() == "interrupted" and folder.state()[0] == "interrupted"
    with folder.lock():
        rec = folder.begin(scene, engine="liggghts").record  # its runner died: run again
    assert len(rec["attempts"]) == 2


def test_a_killed_attempts_tally_counts_in_the_totals_and_a_final_cost_replaces_a_tally(tmp_path):
    scene = small()
    with RunFolder(tmp_path).lock() as folder:
        folder.claim(scene)
        assert folder.attempt is None  # no attempt open: nothing to tally
        attempt = folder.begin(scene, engine="liggghts", np=2)
        attempt.tally(wall_s=50.0, cpu_s=95.0, particle_steps=3000, last_step=10)
        attempt.tally(wall_s=60.0, cpu_s=90.0, particle_steps=3600, last_step=12)  # cpu read low: kept at 95
    # The runner was killed here: the file holds its last tally, marked as one, in the totals.
    killed = RunFolder(tmp_path).record()
    first = killed["attempts"][0]
    assert first["cost_so_far"] is True and "updated" in first and "outcome" not in first
    assert (first["wall_s"], first["cpu_s"], first["particle_steps"], first["last_step"]) == (60.0, 95.0, 3600, 12)
    assert (killed["wall_s"], killed["cpu_s"], killed["particle_steps"], killed["last_step"]) == (60.0, 95.0, 3600, 12)
    with RunFolder(tmp_path).lock() as folder:  # run again: the killed attempt's tally stays and counts
        attempt = folder.begin(scene, engine="liggghts", np=2, resumed_from_step=10)
        attempt.tally(wall_s=5.0, cpu_s=9.0, particle_steps=300, last_step=11)
        rec = attempt.end("ok", wall_s=7.0, cpu_s=13.0, particle_steps=600, last_step=12)
    assert rec == RunFolder(tmp_path).record()
    second = rec["attempts"][1]
    assert "cost_so_far" not in second and "updated" not in second and second["outcome"] == "ok"
    assert (second["wall_s"], second["cpu_s"], second["particle_steps"], second["last_step"]) == (7.0, 13.0, 600, 12)
    assert rec["attempts"][0] == first
    assert (rec["wall_s"], rec["cpu_s"], rec["particle_steps"]) == (67.0, 108.0, 4200)


def test_an_attempt_ended_without_its_cost_keeps_its_tally(tmp_path):
    scene = small()
    with RunFolder(tmp_path).lock() as folder:
        folder.claim(scene)
        attempt = folder.begin(scene, engine="numpy")
        attempt.tally(wall_s=3.0, cpu_s=2.5, particle_steps=40, last_step=2)
        rec = attempt.end("interrupted", reason="the runner stopped before the solver ended")
        assert attempt.tally(wall_s=9.0, cpu_s=9.0, particle_steps=90, last_step=9) is None  # closed
    only = rec["attempts"][0]
    assert "cost_so_far" not in only and (only["wall_s"], only["cpu_s"], only["particle_steps"]) == (3.0, 2.5, 40)
    assert (rec["wall_s"], rec["cpu_s"], rec["particle_steps"]) == (3.0, 2.5, 40)


def test_records_are_written_only_under_the_lock(tmp_path):
    scene = small()
    folder = RunFolder(tmp_path)
    with folder.lock():
        folder.claim(scene)
    with pytest.raises(RuntimeError, match="lock"):
        folder.begin(scene, engine="numpy")
    assert not (tmp_path / RUN_JSON).exists()


def test_holder_is_one_line_whatever_the_command(tmp_path):
    folder = RunFolder(tmp_path)
    (tmp_path / ".lock").write_text("123 python -m liggghts_drum run 'a\nb' -o 'x\ry'\n")
    assert folder.holder() == "pid 123 (python -m liggghts_drum run 'a\\nb' -o 'x\\ry')"
    assert "\n" not in FolderBusy(tmp_path, folder.holder()).one_line()


def test_numpy_run_stopped_by_sigterm_is_recorded_interrupted_and_resumes(tmp_path, monkeypatch):
    import signal

    from liggghts_drum.engine import runner as engine_runner
    from liggghts_drum.errors import RunInterrupted
    from liggghts_drum.workflow import run_scene

    scene = sc.from_dict(
        {
            "name": "np_tiny",
            "drum": {"diameter_m": 0.03, "length_m": 0.012, "end_caps": "periodic"},
            "particles": {"count": 20, "diameter_m": 0.003},
            "run": {"settle_s": 0.01, "revolutions": 0.004, "dump_interval_s": 0.005, "restart_interval_s": 0.005},
            "engine": {"name": "numpy"},
        }
    )

    def sigterm_midway(scene):  # the progress callback: SIGTERM to this process once restarts exist
        return lambda step, total: os.kill(os.getpid(), signal.SIGTERM) if step >= total // 2 else None

    monkeypatch.setattr(engine_runner, "_progress_for", sigterm_midway)
    with pytest.raises(RunInterrupted) as err:
        run_scene(scene, tmp_path, progress=True, analyze=False)
    monkeypatch.undo()
    assert err.value.exit_status == 3 and "SIGTERM" in err.value.one_line()
    assert "run again to resume" in err.value.details() and "\n" not in err.value.details()
    rec = RunFolder(tmp_path).record()
    assert rec["status"] == "interrupted" and rec["engine"] == "numpy"
    again = run_scene(scene, tmp_path, progress=False, analyze=False)
    assert again["status"] == "ok" and [a["outcome"] for a in again["attempts"]] == ["interrupted", "ok"]
    assert again["attempts"][1]["resumed_from_step"] > 0
    assert set(again) >= {
        "status",
        "engine",
        "scene",
        "scene_digest",
        "derived",
        "liggghts_version",
        "liggghts_drum_version",
        "command",
        "np",
        "started",
        "attempts",
        "wall_s",
        "cpu_s",
        "particle_steps",
        "last_step",
        "total_steps",
    }


def test_numpy_run_tallies_its_cost_while_it_runs(tmp_path, monkeypatch):
    from liggghts_drum import runfolder
    from liggghts_drum.engine import runner as engine_runner
    from liggghts_drum.workflow import run_scene

    scene = small(**{"engine.name": "numpy", "particles.count": 20, "run.revolutions": 0.004, "run.settle_s": 0.01})
    seen = []

    def snapshot(scene):  # what run.json holds midway: what a kill there would leave
        return lambda step, total: seen.append(RunFolder(tmp_path).record()) if step >= total // 2 else None

    monkeypatch.setattr(runfolder, "TALLY_EVERY_S", 0.0)
    monkeypatch.setattr(engine_runner, "_progress_for", snapshot)
    rec = run_scene(scene, tmp_path, progress=True, analyze=False)
    midway = seen[0]["attempts"][0]
    assert midway["cost_so_far"] is True and "outcome" not in midway
    assert 0 < midway["cpu_s"] and 0 < midway["particle_steps"] and seen[0]["cpu_s"] == midway["cpu_s"]
    final = rec["attempts"][0]
    assert rec["status"] == "ok" and "cost_so_far" not in final and rec["cpu_s"] == final["cpu_s"] > 0
    assert rec["particle_steps"] == final["particle_steps"] == 20 * rec["total_steps"]


def test_output_that_is_a_file_is_an_input_error(tmp_path):
    (tmp_path / "afile").write_text("x")
    with pytest.raises(InputError, match="a folder that can be written"):
        with RunFolder(tmp_path / "afile").lock():
            pass
    with pytest.raises(InputError, match="a folder that can be written"):
        with RunFolder(tmp_path / "afile" / "sub").lock():
            pass
