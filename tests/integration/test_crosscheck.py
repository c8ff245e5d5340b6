"""The quick cross-check set on the real binary and the numpy engine (docs/crosscheck.md).

One run of ``python -m liggghts_drum crosscheck --quick`` (about 3-4 minutes on 2 cores) shared
by the tests below: the command's exit status, the JSON records, the figures, and the findings
the harness exists to pin (engines bit-identical on single contacts, trajectories within
round-off growth, the scene's dt stable, dt/t_col = 1/2 detected as a failed run).
"""

import json
import sys

import pytest
from proc import run

pytestmark = [pytest.mark.crosscheck, pytest.mark.liggghts, pytest.mark.slow]


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("crosscheck")
    # 1 is a run with failed records (the tests below name them); anything else, or no JSON, is a crash
    proc = run(
        [sys.executable, "-m", "liggghts_drum", "crosscheck", "-o", out, "--quick"],
        ok=(0, 1),
        files=[out / "crosscheck.json"],
        timeout=900,
    )
    data = json.loads((out / "crosscheck.json").read_text())
    return proc, data, out


def _rec(data, case_part, quantity_part):
    hits = [r for r in data["records"] if case_part in r["case"] and quantity_part in r["quantity"]]
    assert hits, (case_part, quantity_part)
    return hits


def test_exit_status_and_table(quick):
    proc, data, out = quick
    assert proc.returncode == (1 if data["n_failed"] else 0), proc.stdout[-3000:] + proc.stderr[-3000:]
    assert data["n_failed"] == 0, [r for r in data["records"] if r["verdict"] == "FAIL"]
    for col in ("LIGGGHTS", "numpy", "closed form", "tolerance", "verdict"):
        assert col in proc.stdout


def test_records_have_the_fields(quick):
    _, data, _ = quick
    for r in data["records"]:
        for key in ("case", "quantity", "liggghts", "numpy", "closed_form", "tolerance", "verdict"):
            assert key in r
    assert {r["level"] for r in data["records"]} == {1, 2, 3, 4}


def test_figures_written(quick):
    _, data, out = quick
    names = " ".join(data["figures"])
    for fig in ("trajectory_divergence.png", "statistics_profiles.png", "stability.png"):
        assert fig in names
        assert all((out / f).stat().st_size > 1000 for f in data["figures"])


def test_single_contacts_engines_identical(quick):
    _, data, _ = quick
    for r in _rec(data, "head-on", "LIGGGHTS - numpy"):
        assert r["liggghts"] == pytest.approx(r["numpy"], rel=1e-12)


def test_sphere_trajectories_follow_round_off(quick):
    _, data, _ = quick
    (r,) = _rec(data, "trajectories, spheres (Verlet", "max divergence")
    assert r["verdict"] == "pass" and r["liggghts"] <= 1.0
    assert r["extra"]["liggghts_vs_numpy"][0] < 1e-14


def test_stability_limits_detected(quick):
    _, data, _ = quick
    at_half = [r for r in data["records"] if "eta = 0.22" in r["case"] and "= 0.5" in r["quantity"]]
    assert at_half and all(r["verdict"] == "unstable" and "failed" in r["detail"] for r in at_half)
    scene_dt = [r for r in data["records"] if r["level"] == 4 and r["tolerance"] is not None]
    assert scene_dt and all(r["verdict"] == "pass" for r in scene_dt)
    for r in data["records"]:
        if r["verdict"] == "unstable":
            assert r["failed"] and all(r[k] is None for k in r["failed"])
