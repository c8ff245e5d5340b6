"""The slip criterion (slipmap/criterion.py): the fit, the held-out count, Mellmann's eq. (5), the loader."""

import json
import math
from pathlib import Path

import pytest

from liggghts_drum.campaign.store import RECORD, SUMMARY
from liggghts_drum.errors import InputError
from liggghts_drum.scene import SCENE_FILE, derive, dumps_toml, load
from liggghts_drum.slipmap import criterion as cr

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "reference" / "third2010" / "scenes" / "f26_mu0.7.toml"


def _row(x: float, regime_class: str, subset: str = "training", group: str = "g") -> dict:
    return {"x": x, "regime_class": regime_class, "subset": subset, "group": group, "fill": 0.3}


def test_the_fit_recovers_a_known_threshold():
    xs = [0.05 * k for k in range(1, 13)]  # 0.05 .. 0.60, slip above 0.3 (0.30 itself rolls)
    slips = [x > 0.3 + 1e-9 for x in xs]
    fit = cr.fit_threshold(xs, slips, "above")
    assert fit["hits"] == fit["n"] == len(xs)
    assert fit["gap"] == pytest.approx([0.30, 0.35])
    assert fit["threshold"] == pytest.approx(0.325)
    # the same truth read from the other side
    below = cr.fit_threshold([-x for x in xs], slips, "below")
    assert below["threshold"] == pytest.approx(-0.325) and below["hits"] == len(xs)


def test_the_fit_takes_the_most_hits_then_the_widest_gap_and_refuses_one_class():
    # one rolling point among slipping ones on the slip side: 5 of 6 is the best any cut does
    fit = cr.fit_threshold([0.1, 0.2, 0.5, 0.6, 0.7, 0.8], [False, False, True, False, True, True], "above")
    assert fit["hits"] == 5 and fit["gap"] == pytest.approx([0.2, 0.5])
    assert cr.fit_threshold([0.1, 0.2, math.nan], [True, True, False], "above") is None
    assert cr.fit_threshold([0.3, 0.3], [True, False], "above") is None  # two classes at one value


def test_held_out_hit_rate_counts_each_point_once_per_subset_and_group():
    rows = [
        _row(0.1, "no slip"),
        _row(0.2, "no slip"),
        _row(0.6, "wall-layer slip"),
        _row(0.7, "bulk slide"),
        # held out: threshold 0.4 from the training rows
        _row(0.1, "no slip", "held-out", "lifters"),  # hit
        _row(0.5, "no slip", "held-out", "lifters"),  # miss
        _row(0.9, "wall-layer slip", "held-out", "clumps"),  # hit
        _row(0.3, "wall-layer slip", "held-out", "clumps"),  # miss
        _row(0.2, "bulk slide", "held-out", "clumps"),  # miss
        _row(math.nan, "no slip", "held-out", "clumps"),  # no prediction: not counted
        _row(0.1, "unknown", "held-out", "clumps"),  # no truth: not counted
    ]
    res = cr.evaluate(rows, [cr.Candidate("x", "x", "above", "x > c")])
    assert res["x"]["fit"]["threshold"] == pytest.approx(0.4)
    sc = res["x"]["scores"]
    assert sc["training"] == {"hits": 4, "n": 4}
    assert sc["held-out"] == {"hits": 2, "n": 5}
    assert sc["held-out: lifters"] == {"hits": 1, "n": 2}
    assert sc["held-out: clumps"] == {"hits": 1, "n": 3}
    assert [r["pred_x"] for r in rows[4:]] == ["no slip", "slip", "slip", "no slip", "no slip", "", "no slip"]


def _summary(fill=0.24, theta=22.6, eps=64.8, v=0.5874, vr=0.9699, spin=6.80) -> dict:
    return {
        "fill_level": fill,
        "angle_of_repose_deg": theta,
        "segment_half_angle_deg": eps,
        "wall": {"velocity_ratio": v, "velocity_ratio_rigid": vr, "spin_over_omega": spin},
        "regime": "slipping",
    }


def test_mellmann_prediction_is_eq_5_and_the_regime_is_the_rule():
    scene = load(SCENE)
    row = cr.point_row("p", "here", scene, _summary())
    fr = derive(scene).froude
    eps, th = math.radians(64.8), math.radians(22.6)
    crit = 2 * math.sin(eps) ** 3 * math.sin(th) / (3 * math.pi * 0.24 * (1 + fr))
    assert row["mellmann_mu_w_crit"] == pytest.approx(crit, rel=1e-12)
    assert row["mu_w_over_crit"] == pytest.approx(0.7 / crit)
    assert row["regime"] == "slipping" and row["regime_class"] == "wall-layer slip"
    assert row["wall_slip"] == pytest.approx(1 - 0.5874 / 0.9699)
    d = (6 * derive(scene).mean_particle_volume_m3 / math.pi) ** (1 / 3)
    assert row["pi_layer_torque"] == pytest.approx(3 * d / 0.05 / math.sin(eps) ** 2)
    assert row["upper_arc_deg"] == pytest.approx(64.8 + 22.6)
    assert (row["subset"], row["group"]) == ("training", "spheres, paper drum, 10 rpm, μ 0.7")
    # Mellmann's binary and three-class predictions follow mu_w / mu_w* < 1 and nothing else
    slide = cr.point_row("q", "here", scene, _summary(fill=0.24, theta=89.0, eps=80.0))
    res = cr.evaluate([row, slide])
    assert row["pred_mellmann"] == "no slip" and row["pred_mellmann3"] == "no slip"
    assert slide["mu_w_over_crit"] < 1
    assert slide["pred_mellmann"] == "slip" and slide["pred_mellmann3"] == "bulk slide"
    assert res["mellmann"]["fit"] == {"threshold": 1.0, "fixed": True}


def _fake_store(root: Path, name: str, scene) -> None:
    folder = root / name
    folder.mkdir(parents=True)
    (folder / SCENE_FILE).write_text(dumps_toml(scene))
    (folder / RECORD).write_text(json.dumps({"point": name, "scene_digest": scene.digest()}))
    (folder / SUMMARY).write_text(json.dumps(_summary()))


def _fake_workspace(root: Path, digest: str, name: str, scene, status: str = "ok") -> None:
    folder = root / digest
    (folder / "analysis").mkdir(parents=True)
    (folder / SCENE_FILE).write_text(dumps_toml(scene))
    (folder / "run.json").write_text(json.dumps({"status": status}))
    (folder / "point.json").write_text(json.dumps({"name": name}))
    summary = _summary(fill=0.45, theta=33.0, eps=85.8, v=0.9, vr=0.97, spin=1.4)
    summary["wall_mechanics"] = {
        "mobilised_friction": 0.57,
        "layer_wall_torque_nm_per_m": 0.13,
        "layer_weight_torque_nm_per_m": -0.036,
    }
    summary["wall_arc"] = {"arc_upper_deg": 101.0}
    (folder / "analysis" / "summary.json").write_text(json.dumps(summary))


def test_the_loader_reads_a_store_and_a_workspace_and_keeps_the_first_of_a_name(tmp_path):
    import dataclasses

    scene = load(SCENE)
    small = dataclasses.replace(scene, drum=dataclasses.replace(scene.drum, diameter_m=0.06))
    _fake_store(tmp_path / "store", "a", scene)
    _fake_store(
        tmp_path / "store", "b", dataclasses.replace(scene, lifters=dataclasses.replace(scene.lifters, enabled=True))
    )
    _fake_workspace(tmp_path / "ws", "0123456789ab", "c", small)
    _fake_workspace(tmp_path / "ws", "ba9876543210", "a", small)  # same name as the store's: dropped
    _fake_workspace(tmp_path / "ws", "ffffffffffff", "d", small, status="failed")  # not done: skipped
    rows = cr.load([tmp_path / "store", tmp_path / "ws"])
    by = {r["name"]: r for r in rows}
    assert sorted(by) == ["a", "b", "c"]
    assert by["a"]["diameter_m"] == 0.1 and by["a"]["subset"] == "training" and not by["a"]["has_forces"]
    assert (by["b"]["subset"], by["b"]["group"]) == ("held-out", "lifters")
    assert (by["c"]["subset"], by["c"]["group"]) == ("held-out", "drum D = 60 mm")
    assert by["c"]["has_forces"] and by["c"]["regime"] == "rolling"
    assert by["c"]["pi_layer_torque_measured"] == pytest.approx(0.036 / 0.13)
    assert by["c"]["arc_end_deg"] == 101.0 and math.isnan(by["a"]["arc_end_deg"])  # measured where analysed
    out = tmp_path / "out"
    assert cr.command([str(tmp_path / "store"), str(tmp_path / "ws")], output=str(out)) == 0
    text = (out / "criterion.md").read_text()
    assert "PRELIMINARY" in text and "| c | held-out | drum D = 60 mm |" in text
    assert (out / "criterion.png").exists() and (out / "criterion.svg").exists()
    with pytest.raises(InputError):
        cr.load([tmp_path / "nowhere"])


def test_other_friction_is_held_out_and_the_upper_arc_composite_uses_its_own_fit():
    import dataclasses

    scene = load(SCENE)
    mu = dataclasses.replace(scene, contact=dataclasses.replace(scene.contact, mu_p=0.5))
    assert derive(mu).mu_wall == 0.5  # the scene's wall friction follows mu_p (Fig. 5)
    held = cr.point_row("m", "here", mu, _summary(theta=16.3, eps=61.8))
    assert (held["subset"], held["group"]) == ("held-out", "μ ≠ 0.7")
    # training: phi_u = eps + theta; slip below 100 (rolls at 105 and 110, slips at 85 and 95)
    cases = (("a", 25.0, 60.0, 0.5), ("b", 25.0, 70.0, 0.5), ("c", 30.0, 75.0, 0.95), ("d", 30.0, 80.0, 0.95))
    train = [cr.point_row(n, "here", scene, _summary(theta=th, eps=e, v=v)) for n, th, e, v in cases]
    with_lifters = dataclasses.replace(scene, lifters=dataclasses.replace(scene.lifters, enabled=True))
    lifted = cr.point_row("L", "here", with_lifters, _summary(theta=25.0, eps=60.0, v=0.95))
    res = cr.evaluate([*train, held, lifted])
    assert res["upper_arc"]["fit"]["threshold"] == pytest.approx(100.0)
    assert res["composite_upper"]["base"] == "upper_arc"
    assert held["pred_upper_arc"] == "slip" and held["pred_composite_upper"] == "wall-layer slip"
    # lifters: the declared rule, whatever phi_u says
    assert lifted["pred_upper_arc"] == "slip" and lifted["pred_composite_upper"] == "no slip"
    assert res["composite_upper"]["scores"]["held-out"] == {"hits": 2, "n": 2}


def test_the_verdict_is_preliminary_until_every_full_map_point_is_loaded():
    from liggghts_drum import data
    from liggghts_drum.sweep import load_sweep

    names = [p.scene.name for p in load_sweep(data.slipmap_sweep(False), workspace=None).points]
    assert len(names) == 37  # 22 before issue 23 added the wall- and particle-friction series
    assert cr.full_map_missing([{"name": n} for n in names]) == []
    assert cr.full_map_missing([{"name": n} for n in names[1:]]) == names[:1]


def test_the_shipped_predictor_is_replaced_only_with_ship(tmp_path, monkeypatch):
    """``--criterion -o DIR`` writes into DIR only; ``--ship`` also replaces the checkout's fit."""
    from liggghts_drum.slipmap import predict

    written = []
    monkeypatch.setattr(predict, "rows_with_inputs", lambda rows: rows)
    monkeypatch.setattr(predict, "validate", lambda rows: {"shipped": {}})
    monkeypatch.setattr(predict, "write_md", lambda path, *a: path)
    monkeypatch.setattr(predict, "figure", lambda path, *a: [path])
    monkeypatch.setattr(predict, "write_model", lambda path, *a: written.append(Path(path)) or Path(path))
    shipped = tmp_path / "reference" / "prediction.json"
    monkeypatch.setattr(cr, "default_model", lambda: shipped)
    out = tmp_path / "out"
    cr._prediction(out, [], ship=False)
    assert written == [out / "prediction.json"]
    cr._prediction(out, [], ship=True)
    assert written[1:] == [out / "prediction.json", shipped]


def test_ship_is_refused_off_the_committed_stores_and_without_criterion(tmp_path, capsys):
    from liggghts_drum.cli import main

    _fake_store(tmp_path / "store", "a", load(SCENE))
    args = ["slipmap", "--criterion", "--from", str(tmp_path / "store"), "-o", str(tmp_path / "o"), "--ship"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --ship") and err.count("\n") == 1 and not (tmp_path / "o").exists()
    assert main(["slipmap", "--predict", str(SCENE), "--ship"]) == 2
    assert capsys.readouterr().err.startswith("error: --ship")
