"""The built wheel alone: installed into a fresh venv outside the checkout, it finds its own data.

Builds the wheel from a copy of the package sources (``pip wheel --no-deps``; without build
isolation when this venv can build wheels, so nothing is downloaded), installs it with
``--no-deps`` into a new venv whose only other path is this venv's site-packages (numpy, scipy,
... without the editable liggghts_drum), and runs there, from a folder outside the checkout:
``--version``, ``render`` of a packaged scene, ``run --tolerance`` choosing from a packaged study,
the demo sweep (its plan, and its first point shortened to a quarter revolution), ``check``
against the packaged claims and ``slipmap --predict`` with the packaged predictor. Each real run
is the 300-sphere drum for a quarter revolution.
"""

import csv
import importlib.util
import json
import shutil
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest
import tomli_w
from proc import require, run

pytestmark = [pytest.mark.slow, pytest.mark.liggghts]

ROOT = Path(__file__).resolve().parents[2]
# What the build reads: the package and the folders its links (templates, _data/*) point to.
SOURCES = (
    "pyproject.toml",
    "README.md",
    "LICENSE",
    "liggghts_drum",
    "templates",
    "reference/third2010",
    "reference/slipmap",
    "docs/tradeoff",
)
SKIP = shutil.ignore_patterns("__pycache__", "*.pyc", "results", "figures", "points", "*.png")
SHORT = {"run.revolutions": 0.25, "run.settle_s": 0.2, "run.dump_interval_s": 0.02, "run.restart_interval_s": 0.5}


def _can_build_here() -> bool:
    """True when this venv can build a wheel offline (the wheel package, or setuptools >= 70.1)."""
    if importlib.util.find_spec("wheel") is not None:
        return True
    import setuptools

    return tuple(int(x) for x in setuptools.__version__.split(".")[:2]) >= (70, 1)


def _run(cmd, **kw):
    """The command's result; the fixture's steps :func:`proc.require` it (command, status, stderr tail)."""
    return run(cmd, ok=None, timeout=900, **kw)


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(python, liggghts-drum script, work folder) of a fresh venv holding only the wheel."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    for rel in SOURCES:
        p = ROOT / rel
        if p.is_dir():
            shutil.copytree(p, src / rel, symlinks=True, ignore=SKIP)
        elif p.exists():
            (src / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(p, src / rel)
    build = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", tmp / "dist", src]
    if _can_build_here():
        build.insert(5, "--no-build-isolation")
    require(_run(build))
    (wheel,) = (tmp / "dist").glob("liggghts_drum-*.whl")

    venv = tmp / "venv"
    require(_run([sys.executable, "-m", "venv", "--without-pip", venv]))
    py = venv / "bin" / "python"
    # This venv's dependencies, reached by path only: its .pth files (the editable install) are not read.
    site = Path(_run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip())
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    require(_run([sys.executable, "-m", "pip", "--python", py, "install", "-q", "--no-deps", "--no-index", wheel]))
    work = tmp / "work"
    work.mkdir()
    return py, venv / "bin" / "liggghts-drum", work


def _data(py, work, expr):
    res = _run([py, "-c", f"from liggghts_drum import data; print({expr})"], cwd=work)
    assert res.returncode == 0, res.stderr
    return res.stdout.strip()


def test_the_wheel_carries_its_data_and_not_the_results_store(installed):
    py, _, work = installed
    where = _run([py, "-c", "import liggghts_drum; print(liggghts_drum.__file__)"], cwd=work).stdout.strip()
    assert str(work.parent / "venv") in where and str(ROOT) not in where
    paper = Path(_data(py, work, "data.paper_dir()"))
    for quick in (False, True):  # the slip map's sweeps ship (docs/slip.md)
        assert Path(_data(py, work, f"data.slipmap_sweep({quick})")).is_file()
    assert {p.name for p in paper.glob("*.toml")} == {"demo.toml", "paper.toml", "values.toml", "explanations.toml"}
    assert len(list((paper / "scenes").glob("*.toml"))) == len(
        list((ROOT / "reference/third2010/scenes").glob("*.toml"))
    )
    assert not (paper / "results").exists()
    studies = {
        Path(p).parent.name
        for p in json.loads(_data(py, work, "__import__('json').dumps([str(f) for f in data.study_files()])"))
    }
    tradeoff = ROOT / "docs" / "tradeoff"
    assert studies == {
        p.parent.name for p in [*tradeoff.glob("*/tradeoff.json"), *tradeoff.glob("transfer/*/tradeoff.json")]
    }


def test_the_wheel_predicts_the_slip_regime_from_a_scenes_inputs(installed):
    """The shipped predictor travels with the wheel: the paper's f = 26 %, mu = 0.3 bed slips at the wall."""
    py, exe, work = installed
    scene = Path(_data(py, work, "data.scene_file('f26_mu0.3')"))
    res = _run([exe, "slipmap", "--predict", scene], cwd=work)
    assert res.returncode == 0, res.stderr
    assert "predicted regime: wall-layer slip" in res.stdout, res.stdout


def test_version_render_run_tolerance_sweep_and_check_from_the_wheel(installed):
    py, exe, work = installed
    res = _run([exe, "--version"], cwd=work)
    assert res.returncode == 0 and res.stdout.startswith("liggghts_drum 0.") and "LIGGGHTS" in res.stdout, res
    version = res.stdout.split()[1]

    small = Path(_data(py, work, "data.scene_file('small')"))
    res = _run([exe, "render", small, "-o", work / "deck"], cwd=work)
    assert res.returncode == 0, res.stderr
    assert (work / "deck" / "in.liggghts").read_text().startswith('# LIGGGHTS deck for scene "small"')

    # run --tolerance: the evidence is the packaged small-drum study, and the choice is recorded
    scene = tomllib.loads(small.read_text())
    for key, value in SHORT.items():
        section, name = key.split(".")
        scene[section][name] = value
    (work / "short.toml").write_text(tomli_w.dumps(scene))
    res = _run([exe, "run", work / "short.toml", "-o", work / "run", "-q", "--tolerance", "1"], cwd=work)
    assert res.returncode == 0, res.stderr
    rec = json.loads((work / "run" / "run.json").read_text())
    ev = rec["model_selection"]
    assert rec["status"] == "ok" and ev["chosen"] and ev["predicted_speedup"] > 1.0
    assert "small_quick" in ev["study"]  # the small drum's study, read from the installed package
    assert rec["scene"]["run"]["dt_fraction"] != scene["run"].get("dt_fraction", 1 / 30)
    summary = json.loads((work / "run" / "analysis" / "summary.json").read_text())
    assert 0.0 < summary["wall"]["velocity_ratio"] < 1.5
    assert rec["liggghts_drum_version"] == summary["liggghts_drum_version"] == version
    assert summary["liggghts_version"] == rec["liggghts_version"] and "LIGGGHTS" in summary["liggghts_version"]

    # the demo sweep: found without a path (its plan), and its first point for a quarter revolution
    res = _run([exe, "sweep", "--dry-run", "-o", work / "demo"], cwd=work)
    assert res.returncode == 0 and "sweep demo: 4 points" in res.stdout, res.stdout + res.stderr
    demo = tomllib.loads(Path(_data(py, work, "data.demo_sweep()")).read_text())
    sw = demo["sweep"]
    sw["base"] = str(small)
    sw["workspace"] = str(work / "ws")
    sw["set"] = {**sw.get("set", {}), **SHORT}
    sw["product"] = {k: v[:1] for k, v in sw["product"].items()}
    (work / "first.toml").write_text(tomli_w.dumps(demo))
    res = _run([exe, "sweep", work / "first.toml", "-q", "-j", "1"], cwd=work)
    assert res.returncode == 0, res.stdout + res.stderr
    rows = list(csv.DictReader((work / "ws" / "summary.csv").open()))
    assert len(rows) == 1 and float(rows[0]["contact.mu_p"]) == demo["sweep"]["product"]["contact.mu_p"][0]
    assert 0.0 < float(rows[0]["wall.velocity_ratio"]) < 1.5

    # check: the packaged claims against these runs (a short small drum matches no paper scene)
    res = _run([exe, "check", work / "ws"], cwd=work)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "not run" in res.stdout and "claims" in res.stdout

    # reproduce: the installed paper folder is package data, not a results store to write into
    res = _run([exe, "reproduce", "--dry-run"], cwd=work)
    assert res.returncode == 2 and "error: PAPER_DIR" in res.stderr and "Traceback" not in res.stderr, res.stderr
