"""Evidence-based guards: a timestep the project's studies found wrong is refused (exit 2, one
line) unless ``--allow-inaccurate``, and then run.json and the analysis summary carry the warning;
the scenes the project ships stay within the evidence."""

from pathlib import Path

import pytest
import tomli_w

from liggghts_drum import guards, workflow
from liggghts_drum.cli import main
from liggghts_drum.errors import InputError
from liggghts_drum.runfolder import RunFolder
from liggghts_drum.scene import from_dict, load

REFERENCE = Path(__file__).resolve().parents[2] / "reference" / "third2010"


def numpy_tiny(**run) -> dict:
    """A 20-sphere numpy scene of a few hundred steps (a second or two)."""
    return {
        "name": "np_tiny",
        "drum": {"diameter_m": 0.03, "length_m": 0.012, "end_caps": "periodic"},
        "particles": {"count": 20, "diameter_m": 0.003},
        "run": {"settle_s": 0.01, "revolutions": 0.004, "dump_interval_s": 0.005, "restart_interval_s": 0.01, **run},
        "engine": {"name": "numpy"},
    }


def write_scene(tmp_path: Path, data: dict) -> str:
    path = tmp_path / "scene.toml"
    path.write_text(tomli_w.dumps(data))
    return str(path)


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    return lines[0]


def test_run_refuses_dt_where_the_base_case_study_found_it_wrong(tmp_path, capsys):
    scene = write_scene(tmp_path, numpy_tiny(dt_fraction=0.2))
    out = tmp_path / "out"
    assert main(["run", scene, "-o", str(out), "-q", "--no-analysis"]) == 2
    line = one_error_line(capsys)
    assert line.startswith("error: run.dt_fraction: 0.2 — at most 0.1 (t_col/10)")
    assert "--allow-inaccurate" in line and "docs/tradeoff.md" in line
    assert not out.exists()  # refused before anything was written


def test_allow_inaccurate_runs_and_records_the_warning_in_run_json(tmp_path, capsys):
    scene = write_scene(tmp_path, numpy_tiny(dt_fraction=0.2))
    out = tmp_path / "out"
    assert main(["run", scene, "-o", str(out), "-q", "--no-analysis", "--allow-inaccurate"]) == 0
    captured = capsys.readouterr()
    assert "warning: run.dt_fraction = 0.2 (t_col/5)" in captured.err
    assert "inaccurate" in captured.out
    record = RunFolder(out).record()
    assert record["status"] == "ok" and len(record["warnings"]) == 1
    assert "t_col/10" in record["warnings"][0] and "base case" in record["warnings"][0]


def test_an_accurate_run_records_no_warnings(tmp_path):
    record = workflow.run_scene(from_dict(numpy_tiny()), tmp_path, progress=False, analyze=False)
    assert record["status"] == "ok" and record["warnings"] == []


def test_the_analysis_summary_carries_the_warning(tmp_path, monkeypatch):
    def fake_analysis(scene, run_dir, amend=None):  # the shared analysis needs a longer run than this one
        from liggghts_drum.io import write_json

        summary = amend({"angle_of_repose_deg": 20.0, "regime": "rolling"})
        write_json(RunFolder(run_dir).summary_file, summary)
        return summary

    monkeypatch.setattr(workflow, "analyze_run", fake_analysis)
    record = workflow.run_scene(from_dict(numpy_tiny(dt_fraction=0.2)), tmp_path, progress=False)
    from liggghts_drum.io import read_json

    summary = read_json(RunFolder(tmp_path).summary_file)
    assert summary["inaccurate"] is True and summary["warnings"] == record["warnings"] != []
    assert record["analysis_summary"]["inaccurate"] is True
    from liggghts_drum.sweep.results import flatten_summary

    assert flatten_summary(summary)["inaccurate"] is True  # a column of the sweep's summary.csv


@pytest.mark.parametrize(
    "over, refused",
    [
        ({"run": {"dt_fraction": 0.1}}, False),  # the limit itself
        ({"run": {"dt_fraction": 0.11}}, True),
        ({"run": {"dt_fraction": 1 / 20}, "engine": {"integrator": "ab3"}}, True),  # AB3 is off at t_col/10
        ({"run": {"dt_fraction": 1 / 30}, "engine": {"integrator": "ab3"}}, False),
        ({"run": {"dt_fraction": 1 / 30}, "contact": {"eta_n": 0.95}}, True),  # near critical damping
        ({"run": {"dt_fraction": 1 / 100}, "contact": {"eta_n": 0.95}}, False),
        ({"run": {"dt_fraction": 1 / 20}, "engine": {"name": "liggghts"}}, False),
        ({"run": {"dt_fraction": 1 / 5}, "engine": {"name": "liggghts"}}, True),
    ],
)
def test_each_limit_refuses_beyond_it_and_accepts_within(over, refused):
    data = numpy_tiny()
    for sec, values in over.items():
        data[sec] = {**data.get(sec, {}), **values}
    scene = from_dict(data)
    if refused:
        with pytest.raises(InputError) as err:
            workflow.check_accuracy(scene, False)
        assert err.value.key == "run.dt_fraction" and guards.ALLOW in err.value.allowed
        assert workflow.check_accuracy(scene, True)  # allowed: the warnings come back
    else:
        assert workflow.check_accuracy(scene, False) == []


def _sweep_file(tmp_path: Path, dt_fraction: float) -> str:
    path = tmp_path / "sweep.toml"
    path.write_text(
        f'[sweep]\nname = "coarse"\nbase = "{REFERENCE / "scenes" / "small.toml"}"\n'
        f'[sweep.set]\n"run.revolutions" = 0.1\n"engine.name" = "numpy"\n'
        f'[sweep.product]\n"run.dt_fraction" = [{1 / 30!r}, {dt_fraction!r}]\n'
    )
    return str(path)


def test_sweep_refuses_a_point_beyond_the_evidence_unless_allowed(tmp_path, capsys):
    sw = _sweep_file(tmp_path, 0.2)
    ws = tmp_path / "ws"
    assert main(["sweep", sw, "-o", str(ws), "--dry-run"]) == 2
    line = one_error_line(capsys)
    assert "run.dt_fraction: 0.2 — at most 0.1" in line and line.startswith("error: point ")
    assert main(["sweep", sw, "-o", str(ws), "--dry-run", "--allow-inaccurate"]) == 0
    err = capsys.readouterr().err
    assert err.count("warning: point ") == 1 and "t_col/5" in err


def test_shipped_scenes_are_within_the_evidence_and_the_tradeoff_study_may_run_beyond_it():
    from liggghts_drum.engines import engine_for
    from liggghts_drum.sweep import load_sweep
    from liggghts_drum.tradeoff.study import DESIGNS, build_variants

    scenes = [load(f) for f in sorted((REFERENCE / "scenes").glob("*.toml"))]
    for sweep_file in ("paper.toml", "demo.toml"):
        scenes += [p.scene for p in load_sweep(REFERENCE / sweep_file).points]
    assert len(scenes) > 40
    assert [s.name for s in scenes if engine_for(s).warnings(s)] == []
    # The base-case study's dt = t_col/5 is the evidence itself: it builds, and runs with a warning.
    base = load(REFERENCE / "scenes" / "base.toml")
    warned = [v.name for v in build_variants(base, DESIGNS["base"]) if engine_for(v.scene).warnings(v.scene)]
    assert warned == ["dt_1/5"]
