"""An interrupted run resumes from its newest restart file; nothing computed before is lost."""

import hashlib

import numpy as np
import pytest

from liggghts_drum.errors import InputError, RunFailure
from liggghts_drum.liggghts.runner import run_liggghts
from liggghts_drum.scene import derive, load

pytestmark = pytest.mark.liggghts


def _short_small(request):
    scene = load(request.config.rootpath / "reference" / "third2010" / "scenes" / "small.toml")
    return scene.replace(**{"run.revolutions": 0.25, "run.restart_interval_s": 0.2, "run.dump_interval_s": 0.02})


def _digests(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted((folder / "dumps").glob("dump.*.txt"))}


def _frame(path):
    a = np.loadtxt(path, skiprows=9)
    return a[np.argsort(a[:, 0])]


def test_stopped_run_resumes_and_matches_an_uninterrupted_one(tmp_path, request):
    scene = _short_small(request)
    d = derive(scene)
    stop = d.settle_steps + 2 * d.restart_every_steps + 77  # inside the rotating phase, off any multiple
    part = tmp_path / "resumed"
    first = run_liggghts(scene, part, progress=False, stop_at_step=stop)
    assert first["status"] == "stopped"
    before = _digests(part)
    rec = run_liggghts(scene, part, progress=False)
    assert rec["status"] == "ok" and rec["last_step"] == d.total_steps
    assert [a["resumed_from_step"] for a in rec["attempts"]] == [0, stop]
    # Every dump written before the interruption is still there, byte for byte.
    after = _digests(part)
    assert all(after[name] == digest for name, digest in before.items())
    assert len(after) == d.total_steps // d.dump_every_steps + 1
    assert rec["particle_steps"] == d.n_particles * d.total_steps
    # The resumed trajectory is the uninterrupted one (restart keeps contact history and the wall).
    whole = tmp_path / "whole"
    run_liggghts(scene, whole, progress=False)
    step_after = (stop // d.dump_every_steps + 1) * d.dump_every_steps
    name = f"dump.{step_after:010d}.txt"
    a, b = _frame(part / "dumps" / name), _frame(whole / "dumps" / name)
    # LIGGGHTS kicks wall-contact particles once at every run boundary (~1e-4 m/s, docs/
    # liggghts-3.8-notes.md §8): after one dump interval that is microns, against d = 4 mm.
    assert np.abs(a[:, 2:5] - b[:, 2:5]).max() < 1e-5
    # A finished folder is not run again.
    again = run_liggghts(scene, part, progress=False)
    assert again["attempts"] == rec["attempts"]


def test_killed_run_completes_when_run_again(tmp_path, request):
    scene = _short_small(request)
    d = derive(scene)
    with pytest.raises(RunFailure) as err:
        run_liggghts(scene, tmp_path, progress=False, timeout_s=1.5)
    assert "time limit" in err.value.reason and err.value.run_dir == tmp_path.resolve()
    killed_at = __import__("json").loads((tmp_path / "run.json").read_text())["last_step"]
    rec = run_liggghts(scene, tmp_path, progress=False)
    assert rec["status"] == "ok" and rec["last_step"] == d.total_steps
    assert len(list((tmp_path / "dumps").glob("dump.*.txt"))) == d.total_steps // d.dump_every_steps + 1
    # LIGGGHTS wrote a restart when it was stopped; the second attempt started right there.
    assert rec["attempts"][1]["resumed_from_step"] == killed_at > 0


_RUN_WITH_FAST_TALLY = """
import sys
from liggghts_drum import runfolder
from liggghts_drum.liggghts.runner import run_liggghts
from liggghts_drum.scene import load

runfolder.TALLY_EVERY_S = 0.5  # the test kills this process after a few seconds
run_liggghts(load(sys.argv[1]), sys.argv[2], progress=False)
"""


@pytest.mark.parametrize("np", [1, 2])
def test_a_killed_attempts_cost_is_its_last_tally_and_counts_after_the_resume(tmp_path, request, np):
    import json
    import os
    import signal
    import subprocess
    import sys
    import time

    import tomli_w

    from liggghts_drum.liggghts.runner import solvers_in

    # one revolution: far longer than the few seconds before the kill, even on an idle machine
    scene = _short_small(request).replace(**{"engine.np": np, "run.revolutions": 1.0})
    (tmp_path / "scene.toml").write_text(tomli_w.dumps(scene.to_dict()))
    out = tmp_path / "run"

    def tally():
        rec = json.loads((out / "run.json").read_text()) if (out / "run.json").exists() else {}
        attempt = (rec.get("attempts") or [{}])[-1]
        return attempt if attempt.get("cost_so_far") and attempt["cpu_s"] > 0.2 and attempt["last_step"] > 0 else None

    runner = subprocess.Popen([sys.executable, "-c", _RUN_WITH_FAST_TALLY, tmp_path / "scene.toml", out])
    try:
        t0 = time.monotonic()
        # 120 s: mpirun's start at a load of ~7 took longer than 40 (it ends at the first tally anyway)
        while not tally() and runner.poll() is None and time.monotonic() - t0 < 120:
            time.sleep(0.2)
        assert tally(), "no cost tally in run.json while the solver ran"
        os.kill(runner.pid, signal.SIGKILL)  # as a session's end or a dead machine: nothing recorded at the end
    finally:
        runner.kill()
        runner.wait()
    t0 = time.monotonic()
    while solvers_in(out.resolve()) and time.monotonic() - t0 < 30:  # the solver ends with its parent
        time.sleep(0.2)
    killed = json.loads((out / "run.json").read_text())
    assert killed["status"] == "running" and "outcome" not in killed["attempts"][0]
    first = killed["attempts"][0]
    # The solver's process tree, never more than its ranks can spend in its wall time.
    assert 0 < first["cpu_s"] <= first["wall_s"] * np + 0.5
    assert killed["cpu_s"] == first["cpu_s"] and killed["particle_steps"] == first["particle_steps"] > 0
    # the resume point: the restart the solver wrote as it died (or the last periodic one)
    written = [*out.glob("restart_forced_liggghts_*.data"), *out.glob("restart/restart.*.bin")]
    resume_at = max(int("".join(c for c in p.name if c.isdigit())) for p in written)
    resumed = run_liggghts(scene, out, progress=False, stop_at_step=resume_at + 20)
    assert resumed["status"] == "stopped" and len(resumed["attempts"]) == 2
    assert resumed["attempts"][0] == first  # the killed attempt keeps its last tally ...
    second = resumed["attempts"][1]
    assert "cost_so_far" not in second and second["outcome"] == "stopped" and second["cpu_s"] > 0
    assert resumed["cpu_s"] == pytest.approx(first["cpu_s"] + second["cpu_s"])  # ... and counts in the totals
    assert resumed["wall_s"] == pytest.approx(first["wall_s"] + second["wall_s"])


def test_folder_with_another_scene_is_refused(tmp_path, request):
    scene = _short_small(request)
    run_liggghts(scene, tmp_path, progress=False, stop_at_step=10)
    with pytest.raises(InputError) as err:
        run_liggghts(scene.replace(**{"drum.rpm": 20.0}), tmp_path, progress=False)
    assert err.value.key == "-o"


def test_the_set_up_check_refuses_before_the_claim_and_runs_once_per_new_folder(tmp_path, request, monkeypatch):
    """LiggghtsEngine.check: a scene that cannot be set up writes nothing; a new folder's state is
    generated once (the check's, written as the deck's data), a resume generates none."""
    import liggghts_drum.deck.initial as initial_mod

    calls = []
    generate = initial_mod.generate
    monkeypatch.setattr(initial_mod, "generate", lambda *a: calls.append(a) or generate(*a))
    scene = _short_small(request)
    out = tmp_path / "run"
    with pytest.raises(InputError) as err:
        run_liggghts(scene.replace(**{"particles.count": 30000}), out, progress=False)
    assert err.value.key == "particles.count" and "fit in this drum" in err.value.one_line()
    assert not out.exists() and len(calls) == 1
    first = run_liggghts(scene, out, progress=False, stop_at_step=200)
    assert first["status"] == "stopped" and len(calls) == 2  # the check's state is the deck's
    state = generate(scene)
    lines = (out / "initial.data").read_text().splitlines()
    x0 = [float(v) for v in lines[lines.index("Atoms") + 2].split()[4:7]]
    assert np.allclose(x0, state.sphere_pos_m[0], rtol=1e-8)
    with np.load(out / "initial.npz") as saved:
        assert np.array_equal(saved["sphere_pos_m"], state.sphere_pos_m)
    rec = run_liggghts(scene, out, progress=False, stop_at_step=400)
    assert rec["status"] == "stopped" and [a["resumed_from_step"] for a in rec["attempts"]] == [0, 200]
    assert len(calls) == 2 and (out / "in.resume.200.liggghts").exists()  # a resume is not set up again


def test_a_stopped_clump_run_resumes_and_its_bodies_stay_rigid(tmp_path, request):
    # the resume deck re-declares fix multisphere; without allow_group_and_set LIGGGHTS refused
    # the deck's count(grains) and a clump run could never resume (found by benchmarks/bench_neighbour.py)
    from test_clumps_mpi import _worst_deformation

    scene = load(request.config.rootpath / "reference" / "third2010" / "scenes" / "small.toml").replace(
        **{
            "particles.shape": "clump",
            "particles.count": 120,
            "particles.db_ratio": 0.5,
            "run.settle_s": 0.05,
            "run.revolutions": 0.02,
            "run.restart_interval_s": 0.02,
            "run.dump_interval_s": 0.01,
        }
    )
    d = derive(scene)
    stop = d.settle_steps + d.restart_every_steps + 31
    assert run_liggghts(scene, tmp_path, progress=False, stop_at_step=stop)["status"] == "stopped"
    before = _digests(tmp_path)
    rec = run_liggghts(scene, tmp_path, progress=False)
    assert rec["status"] == "ok" and rec["last_step"] == d.total_steps
    assert [a["resumed_from_step"] for a in rec["attempts"]][-1] > d.settle_steps
    after = _digests(tmp_path)
    assert all(after[name] == digest for name, digest in before.items()) and len(after) > len(before)
    worst = _worst_deformation(tmp_path, scene.drum.length_m, n_bodies=120)
    assert max(worst) < 5e-7, worst
