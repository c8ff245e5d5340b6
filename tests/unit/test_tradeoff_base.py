"""The base-case study design, adopting finished runs, and the parallel study order (no binary)."""

import json
import os
import sys
from pathlib import Path

import pytest

from liggghts_drum.errors import InputError
from liggghts_drum.scene import load
from liggghts_drum.tradeoff.runner import adopt, prepare, run_variants
from liggghts_drum.tradeoff.study import BASE, Design, build_variants, predicted_particle_steps

ROOT = Path(__file__).resolve().parents[2]
BASE_TOML = ROOT / "reference" / "third2010" / "scenes" / "base.toml"
SMALL = ROOT / "reference" / "third2010" / "scenes" / "small.toml"


def test_base_design_takes_the_scene_as_written_as_the_replicate():
    scene = load(BASE_TOML)
    vs = {v.name: v for v in build_variants(scene, BASE)}
    # the base run of docs/third2010_runs is the study's replicate: same digest, same simulation
    assert vs["replicate"].digest == scene.digest()
    ref = vs["reference"].scene
    assert ref.run.seed != scene.run.seed
    assert ref.replace(**{"run.seed": scene.run.seed, "name": scene.name}).digest() == scene.digest()
    assert ref.run.dt_fraction == pytest.approx(1 / 30) and ref.run.revolutions == scene.run.revolutions
    twin, again = vs["dt_1/10+kn_x1/4"].scene, vs["dt_1/10+kn_x1/4_seed2"].scene
    assert twin.run.seed != again.run.seed
    assert again.replace(**{"run.seed": twin.run.seed, "name": twin.name}).digest() == twin.digest()
    # every knob of the design cuts the particle-steps
    ref_cost = predicted_particle_steps(ref)
    assert all(
        predicted_particle_steps(v.scene) < ref_cost for n, v in vs.items() if n not in ("reference", "replicate")
    )
    assert predicted_particle_steps(vs["dt_1/10+kn_x1/4"].scene) == pytest.approx(ref_cost / 6, rel=1e-3)


TINY = Design(
    replicates=1,
    dt_fractions=(1 / 5, 1 / 8),
    kn_factors=(),
    slices_dp=(),
    facets=(),
    skins_dp=(),
    dump_intervals_s=(),
    window_factors=(),
    combined=(),
    reference_dt_fraction=1 / 10,
    reference_revolutions_factor=1.0,
)


def _finished_run(folder: Path, scene, cpu_s=12.0) -> Path:
    folder.mkdir(parents=True)
    (folder / "scene.toml").write_text(_toml(scene))
    (folder / "analysis").mkdir()
    (folder / "analysis" / "summary.json").write_text("{}")
    (folder / "dumps").mkdir()
    (folder / "dumps" / "dump.0.txt").write_text("ITEM: TIMESTEP\n0\n")
    (folder / "run.json").write_text(
        json.dumps({"status": "ok", "cpu_s": cpu_s, "wall_s": 2 * cpu_s, "started": "t0", "finished": "t1"})
    )
    return folder


def _toml(scene):
    from liggghts_drum.scene import dumps_toml

    return dumps_toml(scene)


def test_adopt_hard_links_a_finished_run_and_refuses_others(tmp_path):
    scene = load(SMALL)
    variants = build_variants(scene, TINY)
    ws = prepare(tmp_path / "study", variants, scene_name="small", quick=True)
    rep = next(v for v in variants if v.name == "replicate")
    src = _finished_run(tmp_path / "old_run", rep.scene)
    before = {p.name: p.read_bytes() for p in src.rglob("*") if p.is_file()}
    assert ws.status(rep.digest)[0] == "pending"
    assert adopt(ws, variants, [src]) == {"replicate": str(src)}
    dest = ws.point_dir(rep.digest)
    assert ws.status(rep.digest)[0] == "done"
    assert os.stat(dest / "dumps" / "dump.0.txt").st_ino == os.stat(src / "dumps" / "dump.0.txt").st_ino
    point = json.loads((dest / "point.json").read_text())
    assert point["attempts"][0]["adopted"] and point["cpu_s_total"] == 12.0
    assert {p.name: p.read_bytes() for p in src.rglob("*") if p.is_file()} == before  # source intact
    assert adopt(ws, variants, [src]) == {}  # a point with a run.json is left alone
    other = _finished_run(tmp_path / "other", scene.replace(**{"run.seed": 999}))
    with pytest.raises(InputError, match="digest"):
        adopt(ws, variants, [other])
    unfinished = _finished_run(tmp_path / "unfinished", variants[2].scene)
    (unfinished / "run.json").write_text(json.dumps({"status": "running"}))
    with pytest.raises(InputError, match="finished ok"):
        adopt(ws, variants, [unfinished])
    with pytest.raises(InputError, match="scene.toml"):
        adopt(ws, variants, [tmp_path / "nowhere"])


_FAKE_POINT = (
    "import json, pathlib, sys; d = pathlib.Path(sys.argv[1]); (d / 'analysis').mkdir(exist_ok=True);"
    "(d / 'analysis' / 'summary.json').write_text('{}');"
    "(d / 'run.json').write_text(json.dumps({'status': 'ok', 'cpu_s': 1.0}))"
)


def _fake_study(tmp_path):
    """A TINY study whose point runner only writes a finished run; ``started`` records the launches."""
    variants = build_variants(load(SMALL), TINY)
    ws = prepare(tmp_path / "study", variants, scene_name="small", quick=True)
    started = []

    def command(point_dir, timeout_s):
        started.append(point_dir.name)
        return [sys.executable, "-c", _FAKE_POINT, str(point_dir)]

    return variants, ws, started, command


def test_parallel_study_starts_the_reference_then_the_cheapest_and_keeps_to_the_budget(tmp_path):
    variants, ws, started, command = _fake_study(tmp_path)

    by_digest = {v.digest: v.name for v in variants}
    cost = {v.name: predicted_particle_steps(v.scene) / 5e6 for v in variants}
    # a budget that covers the reference and the cheapest variant only
    budget = cost["reference"] + cost["dt_1/5"] + 0.5 * cost["dt_1/8"]
    out = run_variants(ws, variants, jobs=2, budget_cpu_s=budget, progress=False, command=command)
    assert [by_digest[d] for d in started] == ["reference", "dt_1/5"]
    assert out["dt_1/8"][0] == "pending" and out["replicate"][0] == "pending"
    out = run_variants(ws, variants, jobs=2, progress=False, command=command)
    assert [by_digest[d] for d in started] == ["reference", "dt_1/5", "dt_1/8", "replicate"]
    assert {st for st, _ in out.values()} == {"done"}


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_variant_another_process_runs_is_left_to_it(tmp_path, jobs):
    from liggghts_drum.sweep.workspace import flock

    variants, ws, started, command = _fake_study(tmp_path)

    busy = variants[0]  # the reference, as if another driver were running it
    with flock(ws.point_dir(busy.digest) / ".lock"):
        out = run_variants(ws, variants, jobs=jobs, progress=False, command=command)
    assert out["reference"][0] == "running" and "another process" in out["reference"][1]
    assert busy.digest not in started and len(started) == len(variants) - 1
    assert all(out[v.name][0] == "done" for v in variants[1:])


def test_slip_design_takes_the_f26_run_as_its_replicate():
    from liggghts_drum.tradeoff.study import SLIP

    scene = load(ROOT / "reference" / "third2010" / "scenes" / "f26_mu0.7.toml")
    vs = {v.name: v for v in build_variants(scene, SLIP)}
    assert vs["replicate"].digest == scene.digest()
    assert set(vs) == {
        "reference",
        "replicate",
        "dt_1/10+kn_x1/4",
        "dt_1/10+kn_x1/4_seed2",
        "slice_10dp+dt_1/10+kn_x1/4",
        "slice_10dp+dt_1/10",
    }


def test_a_variant_dropped_from_the_design_stays_listed_only_if_it_ran(tmp_path):
    from liggghts_drum.tradeoff.runner import STUDY_JSON

    variants, ws, started, command = _fake_study(tmp_path)
    run_variants(ws, variants[:3], jobs=2, progress=False, command=command)  # reference, replicate, dt_1/5
    smaller = [v for v in variants if v.name not in ("dt_1/5", "dt_1/8")]
    prepare(ws.root, smaller, scene_name="small", quick=True)
    listed = {v["name"] for v in json.loads((ws.root / STUDY_JSON).read_text())["variants"]}
    assert listed == {"reference", "replicate", "dt_1/5"}  # dt_1/5 holds a run; dt_1/8 never started


def test_a_bad_adopt_folder_is_refused_before_the_study_folder_is_written(tmp_path, capsys):
    from liggghts_drum.cli import main

    other = _finished_run(tmp_path / "other", load(SMALL).replace(**{"run.seed": 999}))
    study = tmp_path / "study"
    assert (
        main(["tradeoff", str(SMALL), "--design", "quick", "-o", str(study), "--adopt", str(other), "--dry-run"]) == 2
    )
    err = capsys.readouterr().err
    assert err.startswith("error: --adopt:") and "Traceback" not in err
    assert not study.exists()


def test_a_published_study_names_its_paths_without_this_machine(tmp_path, monkeypatch):
    from liggghts_drum.tradeoff.report import portable

    monkeypatch.chdir(tmp_path)
    assert portable(tmp_path / "docs" / "tradeoff" / "x" / "tradeoff.json") == "docs/tradeoff/x/tradeoff.json"
    elsewhere = Path("/nonexistent/checkout/docs/tradeoff/y_family")
    assert portable(elsewhere) == "docs/tradeoff/y_family"
    assert portable(Path("/nonexistent/somewhere/study")) == "study"


def test_published_and_rerendered_studies_list_every_figure_png_and_svg(tmp_path, monkeypatch):
    import json
    import shutil

    from liggghts_drum.tradeoff.cli import publish
    from liggghts_drum.tradeoff.report import rerender

    shipped = Path(__file__).resolve().parents[2] / "docs" / "tradeoff" / "small_quick"
    monkeypatch.chdir(tmp_path)
    study = tmp_path / "runs" / "small_quick"
    shutil.copytree(shipped, study)
    written = rerender(study)  # into the study's own figures/: listed in its tradeoff.json
    assert sorted(p.name for p in written) == ["tradeoff_pareto.png", "tradeoff_pareto.svg"]
    figures = json.loads((study / "tradeoff.json").read_text())["figures"]
    assert figures == ["runs/small_quick/figures/tradeoff_pareto.png", "runs/small_quick/figures/tradeoff_pareto.svg"]
    dest = tmp_path / "docs" / "tradeoff" / "small_quick"
    publish(study, dest)
    figures = json.loads((dest / "tradeoff.json").read_text())["figures"]
    assert figures == [
        "docs/tradeoff/small_quick/figures/tradeoff_pareto.png",
        "docs/tradeoff/small_quick/figures/tradeoff_pareto.svg",
    ]
    assert all((tmp_path / f).stat().st_size > 1000 for f in figures)  # relative to the checkout, and there
    before = (dest / "tradeoff.json").read_text()
    rerender(dest, tmp_path / "elsewhere")  # drawn elsewhere: the published record is left as it is
    assert (dest / "tradeoff.json").read_text() == before
