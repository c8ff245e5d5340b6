"""The slip map's results store (liggghts_drum/slipmap/published.py on liggghts_drum/campaign/store.py).

The quick map of the small drum (no run: finished points are faked as a finished, analysed run folder
looks): publishing copies the analysis without machine paths, a point published with the planned
scene and model is done and not run again, another scene or model is not, and the table and
figures are re-rendered from the store alone. The tests whose subject is what is published and when
the figures are redrawn build the figures but do not render them (``unsaved_figures``, tests/conftest.py);
those that read the figures render them.
"""

import csv
import json
import re
from contextlib import contextmanager
from pathlib import Path

import pytest

from liggghts_drum.campaign.store import is_published, read_point
from liggghts_drum.errors import InputError
from liggghts_drum.scene import dumps_toml
from liggghts_drum.slipmap import command, plan, sweep_file, write_outputs
from liggghts_drum.slipmap.published import candidates, default_store, result
from liggghts_drum.sweep import Workspace
from liggghts_drum.workflow import MODEL_SELECTION

ROOT = Path(__file__).resolve().parents[2]
ABSOLUTE = re.compile(r'"(/(?:work|root|home|tmp|Users)/[^"]*)"')  # the rule of test_committed_records


def finish(folder: Path, scene, model: dict, *, slip: float) -> Path:
    """Make ``folder`` a finished, analysed point (what the sweep leaves; the summary's paths absolute)."""
    (folder / "analysis").mkdir(parents=True, exist_ok=True)
    (folder / "scene.toml").write_text(dumps_toml(scene))
    (folder / MODEL_SELECTION).write_text(json.dumps(model))
    run = {"status": "ok", "engine": "liggghts", "np": 1, "cpu_s": 10.0, "wall_s": 11.0, "particle_steps": 1e7}
    run |= {"host": "secret-host", "user": "me", "command": [str(folder.resolve() / "in.liggghts")]}
    (folder / "run.json").write_text(json.dumps(run))
    (folder / "point.json").write_text(json.dumps({"status": "ok", "cpu_s_total": 12.5, "wall_s_total": 14.0}))
    summary = {
        "fill_level": 0.19,
        "regime": "slipping",
        "angle_of_repose_deg": 21.0,
        "mellmann_mu_w_crit": 0.25,
        "inputs": {"dumps": [f"{folder.resolve()}/dumps/dump.0.txt"]},
        "dump_screen": {"run_folder": "/tmp/elsewhere/" + folder.name},  # a folder copied since
        "wall": {"velocity_ratio": 0.97 * (1 - slip), "velocity_ratio_err": 0.01, "velocity_ratio_rigid": 0.97},
        "wall_mechanics": {"layer_slip": 0.3, "layer_slip_err": 0.02, "sliding_fraction": 0.25},
    }
    (folder / "analysis" / "summary.json").write_text(json.dumps(summary))
    (folder / "analysis" / "profile.csv").write_text("r_m,v_t_mps\n0.01,0.1\n")
    (folder / "analysis" / "fig3_tvp.png").write_bytes(b"\x89PNG fake")
    (folder / "analysis" / "fig3_tvp.svg").write_text("<svg xmlns='http://www.w3.org/2000/svg'/>")
    return folder


@pytest.fixture(scope="module")
def toy():
    """The committed quick map (small drum: four points, all as written)."""
    return sweep_file(quick=True)


def _table(path: Path) -> dict[str, dict]:
    with open(path, newline="") as fh:
        return {r["name"]: r for r in csv.DictReader(fh)}


def test_publish_only_publishes_the_finished_points_and_a_published_point_is_done(
    toy, tmp_path, capsys, unsaved_figures
):
    ws_dir, store = tmp_path / "ws", tmp_path / "store"
    sweep, points = plan(toy, workspace=ws_dir, accuracy="wall=0.06", fraction=None)
    low, high = points[0], points[2]
    ws = Workspace(ws_dir)
    ws.prepare(sweep)
    finish(ws.point_dir(low.digest), low.scene, low.model, slip=0.5)  # the others: prepared, never run

    assert command(str(toy), output=str(ws_dir), store=str(store), publish_only=True) == 0
    assert "published 1 points" in capsys.readouterr().out
    assert sorted(p.name for p in store.iterdir()) == ["small_f0.2_mu0.7"]
    dest = store / "small_f0.2_mu0.7"
    assert sorted(p.name for p in (dest / "figures").iterdir()) == ["fig3_tvp.png", "fig3_tvp.svg"]
    assert (dest / "profile.csv").read_text() == (ws.point_dir(low.digest) / "analysis" / "profile.csv").read_text()
    text = "".join(p.read_text() for p in dest.glob("*.json"))
    assert not ABSOLUTE.findall(text) and str(tmp_path) not in text and "secret-host" not in text
    summary = json.loads((dest / "summary.json").read_text())
    assert summary["inputs"]["dumps"] == ["dumps/dump.0.txt"] and summary["dump_screen"]["run_folder"] == "."
    rec = read_point(dest).record
    assert rec["scene_digest"] == low.digest and rec["paper_digest"] == low.written.digest()
    assert rec["cpu_s_total"] == 12.5 and rec["map_point"]["series"] == ["fill"]

    # the done rule: the planned scene and model
    assert is_published(store, low.name, low.scene, low.model)
    assert not is_published(store, low.name, low.scene.replace(**{"run.seed": 99991}), low.model)  # another scene
    assert not is_published(store, low.name, low.scene, {"name": "slice_10dp", "params": {"slice_dp": 10.0}})
    assert not is_published(store, high.name, high.scene, high.model)
    # publishing again changes nothing (the point is there with its scene)
    before = (dest / "record.json").stat().st_mtime_ns
    assert command(str(toy), output=str(ws_dir), store=str(store), publish_only=True) == 0
    assert (dest / "record.json").stat().st_mtime_ns == before


def test_publish_only_redraws_the_figures_only_when_it_published_or_one_is_missing(
    toy, tmp_path, capsys, monkeypatch, unsaved_figures
):
    from liggghts_drum.slipmap import FIGURES, figure_files, figures

    ws_dir, store = tmp_path / "ws", tmp_path / "store"
    sweep, points = plan(toy, workspace=ws_dir, accuracy="wall=0.06", fraction=None)
    ws = Workspace(ws_dir)
    ws.prepare(sweep)
    finish(ws.point_dir(points[0].digest), points[0].scene, points[0].model, slip=0.5)
    drawn = []
    for name in FIGURES:
        real = getattr(figures, name)
        monkeypatch.setattr(figures, name, lambda path, rows, real=real: drawn.append(path.stem) or real(path, rows))

    def publish_only():
        drawn.clear()
        assert command(str(toy), output=str(ws_dir), store=str(store), publish_only=True) == 0
        return capsys.readouterr().out

    assert "published 1 points" in publish_only() and drawn == list(FIGURES)
    files = figure_files(ws_dir)
    assert len(files) == 2 * len(FIGURES) and all(f.is_file() for f in files)
    when = {f: f.stat().st_mtime_ns for f in files}
    table = (ws_dir / "slipmap.csv").read_text()

    out = publish_only()  # nothing new: the table is written, the figures stay as drawn
    assert "none new" in out and "not redrawn (nothing published)" in out and drawn == []
    assert {f: f.stat().st_mtime_ns for f in files} == when and (ws_dir / "slipmap.csv").read_text() == table

    files[-1].unlink()  # a figure missing: all are drawn again
    assert "not redrawn" not in publish_only() and drawn == list(FIGURES) and files[-1].is_file()

    finish(ws.point_dir(points[2].digest), points[2].scene, points[2].model, slip=0.05)  # a point published
    assert "published 1 points" in publish_only() and drawn == list(FIGURES)


def test_the_map_re_renders_from_the_store_alone_and_runs_nothing_done_there(toy, tmp_path, capsys):
    ws_dir, store = tmp_path / "ws", tmp_path / "store"
    sweep, points = plan(toy, workspace=ws_dir, accuracy="wall=0.06", fraction=None)
    ws = Workspace(ws_dir)
    ws.prepare(sweep)
    for p, slip in zip(points, (0.5, 0.4, 0.05, 0.7), strict=True):
        finish(ws.point_dir(p.digest), p.scene, p.model, slip=slip)
    assert command(str(toy), output=str(ws_dir), store=str(store), publish_only=True) == 0
    here = _table(ws_dir / "slipmap.csv")

    fresh = tmp_path / "fresh"  # a new machine: the committed store, no workspace
    assert command(str(toy), output=str(fresh), store=str(store), quiet=True) == 0
    out = capsys.readouterr().out
    assert "4 of the points done there" in out and "4 done (4 from the store)" in out
    assert sorted(p.name for p in fresh.iterdir()) == [
        "regime_map.png",
        "regime_map.svg",
        "slipmap.csv",
        "slipmap.md",
        "wall_along_arc.png",
        "wall_along_arc.svg",
        "wall_vs_fill.png",
        "wall_vs_fill.svg",
    ]  # no point folder: nothing ran
    there = _table(fresh / "slipmap.csv")
    assert {r["source"] for r in here.values()} == {"workspace"} and {r["source"] for r in there.values()} == {"store"}
    for name in here:
        assert {k: v for k, v in here[name].items() if k != "source"} == {
            k: v for k, v in there[name].items() if k != "source"
        }
    assert float(there["small_f0.2_mu0.7"]["wall_slip"]) == pytest.approx(0.5, abs=1e-6)
    assert float(there["small_f0.45_mu0.7"]["wall_slip"]) == pytest.approx(0.05, abs=1e-6)
    assert float(there["small_f0.2_mu0.7"]["cpu_s"]) == 12.5 and there["small_f0.2_mu0.7"]["status"] == "done"


def test_a_store_entry_of_another_scene_is_not_done(toy, tmp_path, unsaved_figures):
    ws_dir, store = tmp_path / "ws", tmp_path / "store"
    sweep, points = plan(toy, workspace=ws_dir, accuracy="wall=0.06", fraction=None)
    low = points[0]
    ws = Workspace(ws_dir)
    # a workspace made by other code: its folder of this point holds another scene (another seed)
    old = low.scene.replace(**{"run.seed": 4242})
    finish(ws.point_dir(old.digest()), old, low.model, slip=0.4)
    ws.update_index([{"digest": old.digest(), "name": low.name, "series": ["fill"], "params": {}}])
    assert [c.run_dir.name for c in candidates(ws, points, planned_only=False)] == [old.digest()]
    assert candidates(ws, points) == []  # a running map publishes only the scenes it runs
    assert command(str(toy), output=str(ws_dir), store=str(store), publish_only=True) == 0
    assert read_point(store / low.name).digest == old.digest()
    assert not is_published(store, low.name, low.scene, low.model)
    r = result(ws, low, store)
    assert r["source"] == "" and r["status"] == "pending" and r["summary"] == {}
    rows = _table(ws_dir / "slipmap.csv")
    assert rows[low.name]["source"] == "" and rows[low.name]["wall_slip"] == ""


def test_which_store_and_bad_flags(toy, tmp_path):
    assert default_store(toy) is None  # only the committed full map has one by default
    assert default_store(ROOT / "reference" / "slipmap" / "full.toml") == ROOT / "reference" / "slipmap" / "results"
    assert default_store(sweep_file()) == ROOT / "reference" / "slipmap" / "results"
    assert default_store(ROOT / "reference" / "third2010" / "paper.toml") is None
    with pytest.raises(InputError, match="results store"):
        command(str(toy), output=str(tmp_path / "ws"), publish_only=True)
    with pytest.raises(InputError, match="--no-store"):
        command(str(toy), output=str(tmp_path / "ws"), store=str(tmp_path / "s"), no_store=True)
    with pytest.raises(InputError, match="existing"):
        command(str(toy), output=str(tmp_path / "nowhere"), store=str(tmp_path / "s"), publish_only=True)
    assert not (tmp_path / "s").exists() and not (tmp_path / "nowhere").exists()


def test_rows_of_points_without_results_are_empty(toy, tmp_path):
    _sweep, points = plan(toy, workspace=tmp_path / "ws", accuracy="wall=0.06", fraction=None)
    files = write_outputs(Workspace(tmp_path / "ws"), points, tmp_path / "no-store")
    rows = _table(files[0])
    assert [r["status"] for r in rows.values()] == ["pending"] * 4
    assert [float(r["fill_nominal"]) for r in rows.values()] == [0.2, 0.3, 0.45, 0.2]
    assert all(r["source"] == "" and r["regime"] == "" and r["wall_slip"] == "" for r in rows.values())


def prepared(toy, tmp_path):
    """The quick map planned into a prepared workspace ``tmp_path/ws`` (its store ``tmp_path/store``)."""
    ws_dir, store = tmp_path / "ws", tmp_path / "store"
    sweep, points = plan(toy, workspace=ws_dir, accuracy="wall=0.06", fraction=None)
    ws = Workspace(ws_dir)
    ws.prepare(sweep)
    return ws_dir, store, points, ws


def wall_arc_csv(path: Path, *, slip: float, upper: float = 60.0) -> Path:
    """A ``wall_arc.csv`` of a wall layer wetting -20°..``upper``, slipping by ``slip`` near its top."""
    from liggghts_drum.analysis.wall_arc import WALL_ARC_COLUMNS

    lines = [",".join(WALL_ARC_COLUMNS)]
    for lo in range(-180, 180, 5):
        phi = lo + 2.5
        wet = -20 <= phi <= upper
        vals = dict.fromkeys(WALL_ARC_COLUMNS, "")
        vals.update(phi_lo_deg=lo, phi_hi_deg=lo + 5, phi_deg=phi, velocity_ratio_rigid=0.97)
        vals.update(contacts_per_frame=4.0 if wet else 0.0, contacts_per_frame_err=0.1)
        if wet:
            s = slip * (phi + 20) / (upper + 20)
            vals.update(slip=s, slip_err=0.01, spin_over_omega=1 + 10 * s, mobilised_friction=0.3 + 0.5 * s)
        lines.append(",".join(str(vals[c]) for c in WALL_ARC_COLUMNS))
    path.write_text("\n".join(lines) + "\n")
    return path


def test_reanalyse_only_with_publish_only(toy, tmp_path, capsys):
    from liggghts_drum.cli import main

    assert main(["slipmap", str(toy), "-o", str(tmp_path / "ws"), "--reanalyse"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: --reanalyse") and "--publish-only" in err
    assert not (tmp_path / "ws").exists()


@contextmanager
def _held_elsewhere(lock: Path):
    """``lock``'s flock held by another process (this one's lock is re-entrant) while the block runs."""
    import subprocess
    import sys

    holder = (
        "import fcntl, os, sys; fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT); fcntl.flock(fd, fcntl.LOCK_EX); "
    )
    holder += "os.write(fd, b'4242 python -m liggghts_drum sweep --point'); print('held', flush=True); sys.stdin.read()"
    proc = subprocess.Popen(
        [sys.executable, "-c", holder, str(lock)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout.readline().strip() == "held"
        yield
    finally:
        proc.stdin.close()
        proc.wait(10)


def test_reanalyse_republishes_a_point_published_with_the_same_scene_and_model(
    toy, tmp_path, capsys, caplog, monkeypatch, unsaved_figures
):
    import liggghts_drum.workflow as workflow

    ws_dir, store, points, ws = prepared(toy, tmp_path)
    low, mid, busy = points[0], points[1], points[2]
    for p in (low, mid, busy):
        finish(ws.point_dir(p.digest), p.scene, p.model, slip=0.5)
    for p in (low, busy):  # the dumps a re-analysis reads; mid's are gone (another machine)
        (ws.point_dir(p.digest) / "dumps").mkdir()
        (ws.point_dir(p.digest) / "dumps" / "dump.0.txt").write_text("")
    assert command(str(toy), output=str(ws_dir), store=str(store), publish_only=True) == 0
    (store / low.name / "stale.txt").write_text("from the old entry")
    before = {p.name: (store / p.name / "summary.json").read_text() for p in (low, mid, busy)}

    def analyse_now(scene, run_dir, amend=None):  # the current analysis: what the run's own would write
        out = Path(run_dir) / "analysis"
        wall_arc_csv(out / "wall_arc.csv", slip=0.4)
        summary = amend(json.loads((out / "summary.json").read_text()) | {"wall_arc": {"arc_upper_deg": 60.0}})
        (out / "summary.json").write_text(json.dumps(summary))
        return summary

    monkeypatch.setattr(workflow, "analyze_run", analyse_now)
    capsys.readouterr()
    with _held_elsewhere(ws.point_dir(busy.digest) / ".lock"):  # as by a run still analysing it
        assert command(str(toy), output=str(ws_dir), store=str(store), publish_only=True, reanalyse=True) == 0
    assert f"republished 1 points to {store}: {low.name}" in capsys.readouterr().out
    new = json.loads((store / low.name / "summary.json").read_text())
    assert new["wall_arc"] == {"arc_upper_deg": 60.0} and new["reanalysed"]["liggghts_drum_version"]
    assert (store / low.name / "wall_arc.csv").exists() and not (store / low.name / "stale.txt").exists()
    assert read_point(store / low.name).digest == low.digest and is_published(store, low.name, low.scene, low.model)
    assert not ABSOLUTE.findall((store / low.name / "record.json").read_text())
    for p in (mid, busy):  # no dumps, busy: the entry stays as it was
        assert (store / p.name / "summary.json").read_text() == before[p.name]
        assert not (store / p.name / "wall_arc.csv").exists()
    warned = [r.getMessage() for r in caplog.records if r.levelname == "WARNING"]
    assert any(m.startswith(f"{mid.name}: not re-analysed") and "dumps" in m for m in warned)
    assert any(m.startswith(f"{busy.name}: not re-analysed") and "pid" in m for m in warned)
    assert all("\n" not in m for m in warned)


def test_the_fill_series_along_the_arc_from_the_store(toy, tmp_path):
    """Two points with wall_arc.csv and one without (an older analysis): the figure shows two of three."""
    ws_dir, store, points, ws = prepared(toy, tmp_path)
    for p, slip in zip(points, (0.5, 0.2, 0.05, 0.7), strict=True):
        finish(ws.point_dir(p.digest), p.scene, p.model, slip=slip)
        if p.name != "small_f0.45_mu0.7":
            analysis = ws.point_dir(p.digest) / "analysis"
            wall_arc_csv(analysis / "wall_arc.csv", slip=slip)
            summary = json.loads((analysis / "summary.json").read_text())
            summary |= {"segment_half_angle_deg": 40.0, "wall_arc": {"arc_upper_deg": 57.5}}
            (analysis / "summary.json").write_text(json.dumps(summary))
    assert command(str(toy), output=str(ws_dir), store=str(store), publish_only=True) == 0
    fresh = Workspace(tmp_path / "fresh")  # the store alone
    files = write_outputs(fresh, points, store)
    assert [f.name for f in files[-2:]] == ["wall_along_arc.png", "wall_along_arc.svg"]
    assert all(f.stat().st_size > 5000 for f in files[-2:])
    svg = files[-1].read_text()
    assert "2 of 3 points shown" in svg  # the fill series: f0.2, f0.3 with the table, f0.45 without
    rows = _table(fresh.root / "slipmap.csv")
    assert rows["small_f0.2_mu0.7"]["source"] == "store" and float(rows["small_f0.2_mu0.7"]["arc_upper_deg"]) == 57.5
    assert rows["small_f0.45_mu0.7"]["arc_upper_deg"] == ""


def test_a_point_published_as_written_is_done_whatever_model_the_plan_chooses_now(toy, tmp_path):
    """Newer evidence may offer a reduced model for a point the store holds as written: not run again."""
    import dataclasses

    from liggghts_drum.campaign.store import publish
    from liggghts_drum.slipmap.published import done_in_store, settled

    store = tmp_path / "store"
    _, written = plan(toy, workspace=tmp_path / "ws", accuracy="wall=0.06", fraction=None)
    # the plan as newer evidence might make it: a reduced scene for every point
    points = [
        dataclasses.replace(p, scene=p.written.replace(**{"run.dt_fraction": 0.1}), model={"name": "dt_1/10"})
        for p in written
    ]
    p = points[0]
    assert not done_in_store(store, p)
    run = finish(tmp_path / "run", p.written, {"name": "as written"}, slip=0.1)
    publish(run, store, p.name, paper_scene=p.written, model={"name": "as written", "why": "no study then"})
    now = {q.name: q for q in settled(points, store)}
    assert now[p.name].scene == p.written and now[p.name].model_name == "as written"
    assert now[p.name].model["why"] == "published as written"
    assert done_in_store(store, now[p.name])
    assert result(Workspace(tmp_path / "ws"), now[p.name], store)["source"] == "store"
    assert all(now[q.name] == q for q in points[1:])  # the others keep their plan
    assert settled(points, None) == points


def test_the_map_reads_its_store_once_and_again_only_where_it_publishes(toy, tmp_path, monkeypatch):
    """settled, the done rule and the table ask the Store the command read; a publish is read again by name."""
    from liggghts_drum.campaign import store as store_mod
    from liggghts_drum.campaign.store import Store, publish
    from liggghts_drum.slipmap.published import done_in_store, settled

    store, ws = tmp_path / "store", Workspace(tmp_path / "ws")
    _, points = plan(toy, workspace=ws.root, accuracy="wall=0.06", fraction=None)
    p, q = points[0], points[1]
    publish(finish(tmp_path / "run_p", p.scene, p.model, slip=0.1), store, p.name, paper_scene=p.written, model=p.model)
    reads = []
    read_point = store_mod.read_point
    monkeypatch.setattr(store_mod, "read_point", lambda f: reads.append(Path(f).name) or read_point(f))
    stored = Store(store)
    assert reads == [p.name]  # one scan: each entry once
    settled(points, stored)
    assert [done_in_store(stored, x) for x in points] == [True, False, False, False]
    assert [result(ws, x, stored)["source"] for x in points] == ["store", "", "", ""]
    assert reads == [p.name]  # asked, not read again
    publish(finish(tmp_path / "run_q", q.scene, q.model, slip=0.2), store, q.name, paper_scene=q.written, model=q.model)
    assert not done_in_store(stored, q)  # the store as read, until told
    stored.refresh([q.name])
    assert done_in_store(stored, q) and reads == [p.name, q.name]
    assert done_in_store(store, q)  # a path: read there and then
