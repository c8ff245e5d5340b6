"""model = auto wiring: run/sweep --tolerance choose a studied variant and keep the evidence."""

from pathlib import Path

import pytest

from liggghts_drum.io import read_json, write_json
from liggghts_drum.scene import load
from liggghts_drum.selection import select_model
from liggghts_drum.sweep import load_sweep, with_model_selection
from liggghts_drum.workflow import MODEL_SELECTION, _with_model_selection, record_model_selection

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "reference" / "third2010" / "scenes"


def test_without_tolerance_the_scene_runs_as_written():
    s = load(SCENES / "small.toml")
    assert select_model(s, None) == (s, None)


def test_small_drum_gets_a_cheaper_studied_variant():
    s = load(SCENES / "small.toml")
    chosen, ev = select_model(s, 1.0)
    assert ev["chosen"] and ev["predicted_speedup"] > 1.0
    assert chosen.digest() == ev["scene_digest_chosen"] != s.digest()
    # Cheaper means fewer particle-steps per simulated second, from the study's knobs only.
    assert chosen.run.dt_fraction >= s.run.dt_fraction and chosen.particles == s.particles


def test_base_case_gets_a_variant_from_its_own_study():
    s = load(SCENES / "base.toml")
    chosen, ev = select_model(s, 1.0)
    assert ev["chosen"] and "docs/tradeoff/base" in ev["study"] and "warning" not in ev
    assert ev["predicted_speedup"] > 1.0 and chosen.digest() == ev["scene_digest_chosen"]
    # within the error bars at tolerance 1: the stiffness as written (k/4 moved the TVP there)
    assert chosen.contact == s.contact
    rejected = {c["variant"]: c.get("rejected", "") for c in ev["candidates"]}
    assert "tvp" in rejected["dt_1/10+kn_x1/4"]
    # a wider tolerance can only buy an equal or larger saving
    _, wide = select_model(s, 2.0)
    assert wide["predicted_speedup"] >= ev["predicted_speedup"]


def test_a_scene_of_an_unstudied_kind_runs_as_written():
    # elongated clumps with lifters: a kind the paper never ran, so no study will ever cover it
    s = load(SCENES / "clumps_mu0.7.toml").replace(**{"particles.db_ratio": 0.2, "lifters.enabled": True})
    chosen, ev = select_model(s, 1.0)
    assert chosen == s and ev["chosen"] is None and "runs as written" in ev["reason"]


def test_a_studied_kind_without_a_cheaper_adequate_variant_runs_as_written():
    s = load(SCENES / "clumps_mu0.7.toml")
    chosen, ev = select_model(s, 1.0)
    assert chosen == s and ev["chosen"] is None and ev["candidates"]


def test_evidence_reaches_run_json(tmp_path):
    s = load(SCENES / "small.toml")
    chosen, ev = select_model(s, 1.0)
    record_model_selection(tmp_path, chosen, ev)
    assert load(tmp_path / "scene.toml") == chosen
    write_json(tmp_path / "run.json", {"status": "ok"})
    rec = _with_model_selection(tmp_path, {"status": "ok"})
    assert rec["model_selection"] == read_json(tmp_path / MODEL_SELECTION) == ev
    assert read_json(tmp_path / "run.json")["model_selection"]["chosen"] == ev["chosen"]


def test_sweep_points_are_named_by_the_chosen_scene():
    sweep = load_sweep(ROOT / "reference" / "third2010" / "demo.toml")
    auto, evidence = with_model_selection(sweep, 1.0)
    assert len(auto.points) == len(sweep.points) and set(evidence) == {p.digest for p in auto.points}
    for p in auto.points:
        assert evidence[p.digest].get("scene_digest_chosen", p.digest) == p.digest


def test_bad_tolerance_is_an_input_error():
    from liggghts_drum.errors import InputError

    with pytest.raises(InputError):
        select_model(load(SCENES / "small.toml"), -1.0)
