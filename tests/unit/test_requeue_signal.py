"""The requeue signal (SIGUSR1) outside the solver is a planned stop: recorded ``stopped``, exit 3.

``run`` and ``sweep --point`` install one handler (:func:`liggghts_drum.engines.requeue_stops`);
these tests send the signal to this process at chosen moments of an in-process ``run`` on the
numpy engine (no LIGGGHTS needed): before the attempt is recorded, mid-run, and before the run
starts at all. The real LIGGGHTS cases are in tests/integration/test_run_requeue_real.py.
"""

import json
import os
import signal

import pytest

from liggghts_drum import engines
from liggghts_drum.cli import main
from liggghts_drum.engine import runner as numpy_runner
from liggghts_drum.errors import RequeueStop
from liggghts_drum.scene import derive, dumps_toml, load


def _scene_file(tmp_path, request):
    small = request.config.rootpath / "reference" / "third2010" / "scenes" / "small.toml"
    scene = load(small).replace(
        **{
            "engine.name": "numpy",
            "run.revolutions": 0.03,
            "run.settle_s": 0.03,
            "run.restart_interval_s": 0.02,
            "run.dump_interval_s": 0.02,
        }
    )
    path = tmp_path / "scene.in.toml"
    path.write_text(dumps_toml(scene))
    return path, derive(scene)


def _signal_self(*_a, **_k):
    os.kill(os.getpid(), signal.SIGUSR1)


def _run(path, out):
    return main(["run", str(path), "-o", str(out), "-q", "--no-vtk", "--no-analysis"])


def test_the_handler_raises_outside_a_hold_and_defers_inside_one():
    with engines.requeue_stops():
        with pytest.raises(RequeueStop) as err:
            _signal_self()
        assert err.value.args == ("SIGUSR1",)
        with engines._requeue_held() as release:
            _signal_self()  # held: nothing raised yet
            with pytest.raises(RequeueStop):
                release()
            release()  # once only
    assert signal.getsignal(signal.SIGUSR1) is signal.SIG_DFL  # the old handler is back


def test_a_signal_before_the_solver_starts_records_the_attempt_stopped_and_it_resumes(
    tmp_path, request, monkeypatch, caplog
):
    path, d = _scene_file(tmp_path, request)
    out = tmp_path / "run"
    prepare = numpy_runner.NumpyEngine.prepare

    def prepare_then_signal(self, *a, **k):
        job = prepare(self, *a, **k)
        _signal_self()  # in the held section: nothing started yet, no record of the attempt yet
        return job

    monkeypatch.setattr(numpy_runner.NumpyEngine, "prepare", prepare_then_signal)
    assert _run(path, out) == 3
    rec = json.loads((out / "run.json").read_text())
    assert rec["status"] == "stopped" and rec["last_step"] == 0
    assert rec["findings"][0]["check"] == "requeue" and "SIGUSR1" in rec["reason"]
    assert [a["outcome"] for a in rec["attempts"]] == ["stopped"]
    assert not list(out.glob("dumps/dump.*"))  # the solver never started
    assert f"stopped at step 0 of {d.total_steps}; resume with: " in caplog.text
    monkeypatch.setattr(numpy_runner.NumpyEngine, "prepare", prepare)
    assert _run(path, out) == 0
    rec = json.loads((out / "run.json").read_text())
    assert rec["status"] == "ok" and rec["last_step"] == d.total_steps
    assert [a["outcome"] for a in rec["attempts"]] == ["stopped", "ok"]


def test_a_signal_mid_run_on_the_numpy_engine_stops_it_as_planned(tmp_path, request, monkeypatch):
    path, d = _scene_file(tmp_path, request)
    out = tmp_path / "run"
    write = numpy_runner.write_dump
    calls = []

    def write_then_signal(*a, **k):
        write(*a, **k)
        calls.append(1)
        if len(calls) == 3:
            _signal_self()

    monkeypatch.setattr(numpy_runner, "write_dump", write_then_signal)
    assert _run(path, out) == 3
    rec = json.loads((out / "run.json").read_text())
    assert rec["status"] == "stopped" and rec["findings"][0]["check"] == "requeue"
    assert 0 < rec["last_step"] < d.total_steps
    monkeypatch.setattr(numpy_runner, "write_dump", write)
    assert _run(path, out) == 0
    rec = json.loads((out / "run.json").read_text())
    assert rec["status"] == "ok" and rec["attempts"][1]["resumed_from_step"] > 0


def test_a_signal_before_the_run_exits_3_with_the_resume_line_and_records_nothing(
    tmp_path, request, monkeypatch, caplog
):
    from liggghts_drum import selection

    path, _ = _scene_file(tmp_path, request)
    out = tmp_path / "run"
    select = selection.select_model

    def select_then_signal(*a, **k):
        _signal_self()
        return select(*a, **k)

    monkeypatch.setattr(selection, "select_model", select_then_signal)
    assert _run(path, out) == 3
    assert not (out / "run.json").exists()
    assert "stopped outside the simulation; resume with: " in caplog.text and "SIGUSR1" in caplog.text
