"""Class: a refusal is one line, exit status 2, and writes nothing (issue 24 § 2).

* Values each key accepts on its own but whose derived quantities overflow or vanish (a particle
  diameter of 1e-300 m divided by zero in the effective mass) are refused by the scene's validation
  (``scene._derive_finite``), naming the key that breaks it.
* Budgets and time limits (``--budget-cpu-h``, ``--budget-cpu-s``, ``--timeout-s``) must be positive
  and finite, for every command (``cli.main``).
* A sweep (or ``reproduce``) whose SLURM options are refused leaves no workspace and no point
  folders: the options are checked before the first write (``sweep.slurm.write_slurm(prepare=)``).
* ``check`` of a folder with no runs is bad input ("no runs in …"), not "53 not run" and exit 0.

In-process through ``cli.main``; nothing runs a solver.
"""

import shutil

import pytest
import tomli_w
from faultkit import ROOT, short_small_toml

from liggghts_drum.cli import main

DEMO = ROOT / "reference" / "third2010" / "demo.toml"


def _refused(capsys, argv, *expect):
    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert status == 2, err
    assert out == "", out  # a refusal produces nothing
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for text in expect:
        assert text in lines[0], lines[0]
    return lines[0]


def _scene(tmp_path, **values):
    import tomllib

    data = tomllib.loads(short_small_toml())
    for dotted, v in values.items():
        sec, key = dotted.split(".")
        data[sec][key] = v
    p = tmp_path / "scene.toml"
    p.write_text(tomli_w.dumps(data))
    return p


@pytest.mark.parametrize(
    "key, value, why",
    [
        ("particles.diameter_m", 1e-300, "ZeroDivisionError"),
        ("particles.diameter_m", 1e300, "OverflowError"),
        ("particles.density_kgpm3", 1e-300, "ZeroDivisionError"),
        ("contact.kn_npm", 1e300, "ZeroDivisionError"),
        ("drum.diameter_m", 1e300, "OverflowError"),
    ],
)
def test_values_that_break_the_derived_quantities_are_refused_naming_the_key(tmp_path, capsys, key, value, why):
    scene = _scene(tmp_path, **{key: value})
    for cmd in ("render", "run"):
        _refused(capsys, [cmd, scene, "-o", tmp_path / "out"], f"error: {key}: {value!r}", "finite and non-zero", why)
    assert not (tmp_path / "out").exists()


def test_a_huge_step_count_is_written_in_three_digits(tmp_path, capsys):
    line = _refused(capsys, ["render", _scene(tmp_path, **{"run.settle_s": 1e300}), "-o", tmp_path / "out"])
    assert "run.settle_s: 1e+300" in line and "e+" in line.split("this is ")[1][:12] and len(line) < 400


LIMITS = [
    ("run", "--timeout-s", "-5"),
    ("run", "--timeout-s", "nan"),
    ("run", "--timeout-s", "0"),
    ("sweep", "--timeout-s", "-1"),
    ("tradeoff", "--budget-cpu-s", "-5"),
    ("tradeoff", "--timeout-s", "-5"),
    ("reproduce", "--budget-cpu-h", "-1"),
    ("reproduce", "--timeout-s", "-1"),
    ("slipmap", "--timeout-s", "-1"),
]


@pytest.mark.parametrize("cmd, option, value", LIMITS, ids=[f"{c} {o} {v}" for c, o, v in LIMITS])
def test_a_budget_or_time_limit_that_is_not_positive_is_refused(tmp_path, capsys, cmd, option, value):
    scene = _scene(tmp_path)
    out = tmp_path / "out"
    argv = {
        "run": ["run", scene, "-o", out],
        "sweep": ["sweep", DEMO, "-w", out],
        "tradeoff": ["tradeoff", scene, "-o", out],
        "reproduce": ["reproduce", "-o", out, "--store", tmp_path / "store"],
        "slipmap": ["slipmap", "--quick", "-o", out],
    }[cmd]
    _refused(capsys, [*argv, f"{option}={value}"], f"error: {option}: {float(value)!r} — a positive finite number")
    assert not out.exists()


SLURM_REFUSALS = [
    (["--slurm-time", "bogus"], "--slurm-time"),
    (["--requeue", "--requeue-lead-s", "5"], "--requeue-lead-s"),
    (["--slurm-setup", "/nonexistent/setup.sh"], "--slurm-setup"),
]


@pytest.mark.parametrize("options, key", SLURM_REFUSALS, ids=[k for _, k in SLURM_REFUSALS])
def test_a_refused_slurm_sweep_writes_no_workspace(tmp_path, capsys, options, key):
    ws = tmp_path / "ws"
    _refused(capsys, ["sweep", DEMO, "-w", ws, "--launcher", "slurm", *options], f"error: {key}: ")
    assert not ws.exists()
    # the same sweep with good options writes its points and the job array
    assert main(["sweep", str(DEMO), "-w", str(ws), "--launcher", "slurm"]) == 0
    assert (ws / "sweep.json").exists() and (ws / "slurm" / "array.sbatch").exists()


def test_a_refused_slurm_reproduce_writes_nothing(tmp_path, capsys):
    """Checked before the store's evidence is refreshed and the plan written (sweep.slurm.check_options)."""
    out, store = tmp_path / "campaign", tmp_path / "store"
    # a store of its own: the committed one is never written by a test (reproduce refreshes evidence)
    shutil.copytree(ROOT / "reference" / "third2010" / "results" / "f26_mu0.5", store / "f26_mu0.5")
    before = {p: p.read_bytes() for p in store.rglob("*") if p.is_file()}
    argv = ["reproduce", "-o", out, "--store", store, "--launcher", "slurm", "--slurm-time", "bogus"]
    _refused(capsys, argv, "--slurm-time")
    assert not out.exists()
    assert {p: p.read_bytes() for p in store.rglob("*") if p.is_file()} == before


def test_check_of_a_folder_with_no_runs_is_refused(tmp_path, capsys):
    (tmp_path / "empty" / "sub").mkdir(parents=True)
    _refused(capsys, ["check", tmp_path / "empty"], "error: RESULTS_DIR: ", f"no runs in {tmp_path / 'empty'}")
