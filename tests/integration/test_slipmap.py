"""``slipmap`` end to end on the real binary: a 2-point toy map of the small drum, then a re-run.

The toy map (0.8 revolutions of the 60 mm drum at 30 rpm, 4 mm spheres, wall forces dumped) at a low fill
and a low friction and at a high fill: the table's values are physical (regime labels from the one
rule, fractions in [0, 1], slips within their bounds, the torque balance near 1, Mellmann's μ_w*
from the measured θ), the figures are written, the plan names each point's model, and a second
call recomputes nothing (the points' records and the table are unchanged).
"""

import csv
import json
import math
from pathlib import Path

import pytest

from liggghts_drum.analysis.wall import classify_regime, mellmann_mu_w_crit
from liggghts_drum.cli import main
from liggghts_drum.slipmap.table import COLUMNS, REGIME_CLASS

SMALL = Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes" / "small.toml"

TOY = f"""
[sweep]
name = "slipmap_toy"

[[sweep.series]]
name = "toy"
base = "{SMALL}"
name_format = "toy_f{{particles.fill_level}}_mu{{contact.mu_p}}"
[sweep.series.set]
"run.wall_forces" = true
"drum.rpm" = 30.0  # a third of 10 rpm's steps; Fr = 0.03, the same bed as at 10 rpm
"run.revolutions" = 0.8
"run.dump_interval_s" = 0.017
"run.settle_s" = 0.25
[sweep.series.zip]
"particles.fill_level" = [0.2, 0.45]
"contact.mu_p" = [0.3, 0.7]
"""


def _table(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _f(row: dict, key: str) -> float:
    return float(row[key]) if row[key] != "" else math.nan


@pytest.mark.liggghts
@pytest.mark.slow
def test_toy_map_is_physical_and_resumes(tmp_path, capsys):
    spec = tmp_path / "toy.toml"
    spec.write_text(TOY)
    out = tmp_path / "map"
    assert main(["slipmap", str(spec), "-o", str(out), "--dry-run"]) == 0
    plan = capsys.readouterr().out
    assert "toy_f0.2_mu0.3" in plan and "toy_f0.45_mu0.7" in plan and "predicted:" in plan
    assert "as written" in plan and "D/d_p" in plan  # no study of this drum size: why, per point
    assert not any(out.glob("*/run.json"))  # a dry run runs nothing

    assert main(["slipmap", str(spec), "-o", str(out), "-q"]) == 0
    rows = _table(out / "slipmap.csv")
    assert [r["name"] for r in rows] == ["toy_f0.2_mu0.3", "toy_f0.45_mu0.7"]
    assert list(rows[0]) == list(COLUMNS)
    for r in rows:
        assert r["status"] == "done" and r["model"] == "as written"
        v, vr, spin = (_f(r, k) for k in ("wall_velocity_ratio", "wall_velocity_ratio_rigid", "spin_over_omega"))
        assert r["regime"] == classify_regime(froude=_f(r, "froude"), velocity_ratio=v, velocity_ratio_rigid=vr,
                                              spin_over_omega=spin)  # fmt: skip
        assert r["regime_class"] == REGIME_CLASS[r["regime"]]
        assert -0.1 < _f(r, "wall_slip") < 1.0 and _f(r, "wall_slip") == pytest.approx(1 - v / vr, rel=1e-4)
        assert 0.0 <= _f(r, "sliding_fraction") <= 1.0
        assert 0.0 < _f(r, "mobilised_friction") <= 1.0 + 1e-3
        assert _f(r, "mobilised_wall_friction") == pytest.approx(_f(r, "mu_w") * _f(r, "mobilised_friction"), rel=1e-4)
        assert abs(_f(r, "layer_slip")) < 1.0 and _f(r, "layer_slip_err") >= 0
        # the two slips add up to the second layer's lag (the same frames, the same convention)
        lag2 = 1 - _f(r, "layer2_angular_velocity_ratio")
        assert (1 - _f(r, "layer1_angular_velocity_ratio")) + _f(r, "layer_slip") == pytest.approx(lag2, abs=1e-4)
        assert 0.8 < _f(r, "torque_balance") < 1.2  # wall friction torque against the bed's weight
        assert _f(r, "wall_torque_nm") > 0 and _f(r, "f_n_over_weight") > 0
        summary = json.loads((out / r["digest"] / "analysis" / "summary.json").read_text())
        crit = mellmann_mu_w_crit(
            summary["angle_of_repose_deg"], summary["fill_level"], math.radians(summary["segment_half_angle_deg"]),
            2 * math.pi * _f(r, "rpm") / 60, 0.060,
        )  # fmt: skip
        assert _f(r, "mellmann_mu_w_crit") == pytest.approx(crit, rel=1e-4) and 0 < crit < 1
        assert _f(r, "mu_w_over_crit") == pytest.approx(_f(r, "mu_w") / crit, rel=1e-4)
    low, high = rows
    assert _f(low, "fill") < _f(high, "fill") and _f(low, "mu_w") == 0.3 and _f(high, "mu_w") == 0.7
    for name in ("regime_map", "wall_vs_fill"):
        for ext in ("png", "svg"):
            assert (out / f"{name}.{ext}").stat().st_size > 5000
    assert "| toy_f0.2_mu0.3 |" in (out / "slipmap.md").read_text()

    # a re-run finds both points done: nothing recomputed, the same table
    records = {r["digest"]: (out / r["digest"] / "point.json").read_text() for r in rows}
    runs = {r["digest"]: (out / r["digest"] / "run.json").stat().st_mtime_ns for r in rows}
    assert main(["slipmap", str(spec), "-o", str(out), "-q"]) == 0
    assert {d: (out / d / "point.json").read_text() for d in records} == records
    assert {d: (out / d / "run.json").stat().st_mtime_ns for d in runs} == runs
    again = _table(out / "slipmap.csv")
    assert [{k: v for k, v in r.items() if k != "cpu_s"} for r in again] == [
        {k: v for k, v in r.items() if k != "cpu_s"} for r in rows
    ]

    # published, then re-analysed from the dumps and published again: the same numbers, the new entry whole
    store = tmp_path / "store"
    assert main(["slipmap", str(spec), "-o", str(out), "--store", str(store), "--publish-only"]) == 0
    first = {r["name"]: json.loads((store / r["name"] / "summary.json").read_text()) for r in rows}
    capsys.readouterr()
    assert main(["slipmap", str(spec), "-o", str(out), "--store", str(store), "--publish-only", "--reanalyse"]) == 0
    assert "republished 2 points" in capsys.readouterr().out
    for r in rows:
        entry = store / r["name"]
        summary = json.loads((entry / "summary.json").read_text())
        assert summary["reanalysed"]["at"] and (entry / "wall_arc.csv").exists() and summary["wall_arc"]["has_forces"]
        for key in ("angle_of_repose_deg", "fill_level", "wall", "wall_mechanics", "wall_arc"):
            assert summary[key] == first[r["name"]][key]


def test_quick_with_a_sweep_file_is_refused(tmp_path, capsys):
    assert main(["slipmap", str(tmp_path / "x.toml"), "--quick", "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "error: --quick" in err and "Traceback" not in err
