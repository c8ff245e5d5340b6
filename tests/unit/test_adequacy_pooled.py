"""``--adequacy-rule pooled`` (issue 26): the slice's bias pooled over every measured drum for the
quantities whose held-out coverage was shown, the twins' bound kept beside it, and a reduced run's
fail decided only when it is clear of the run's own errors too."""

import json
import math
from pathlib import Path

import pytest

from liggghts_drum import biasmodel
from liggghts_drum.campaign import adequacy
from liggghts_drum.campaign.reproduce import campaign_rows
from liggghts_drum.campaign.store import publish
from liggghts_drum.errors import InputError
from liggghts_drum.scene import dumps_toml, load
from liggghts_drum.selection import AS_WRITTEN, default_studies

REF = Path(__file__).resolve().parents[2] / "reference" / "third2010"
F26 = load(REF / "scenes" / "f26_mu0.7.toml")
CLUMPS = load(REF / "scenes" / "clumps_mu0.7.toml")
GRAD = "profile.gradient_ratio_at_r_s"


@pytest.fixture(scope="module")
def studies():
    return default_studies()


def test_pooled_gradient_bias_is_small_against_the_resolution(studies):
    p = biasmodel.pooled(studies, GRAD)
    # benchmarks/results/issue26_bias_rule.md: 20 studies, bias -0.02, tau 0, 90 % interval [-0.10, 0.06]
    assert p is not None and p.n >= 15 and p.lo < p.mean < p.hi
    assert 0.0 < p.bound < adequacy.RESOLUTION[GRAD] / 2
    # only quantities whose held-out coverage was shown are pooled
    assert biasmodel.pooled(studies, "summary.wall.velocity_ratio") is None


def test_a_poorly_measured_reference_does_not_count_for_the_gradient_ratio(studies):
    slip = next(s for s in studies if s["source"].endswith("lowwall_family/tradeoff.json"))  # ratio -4.2 +- 2.9
    assert GRAD in biasmodel.point_of(slip, quantities=(GRAD,)).bias
    assert GRAD not in biasmodel.point_of(slip, quantities=(GRAD,), max_rel_err=biasmodel.POOLED).bias


def test_pooled_rule_frees_the_clump_beds_and_keeps_the_twins_bound_beside(studies):
    needs = adequacy.needs_of(_claims(), "clumps_mu0.7")
    scene, twins = adequacy.choose(CLUMPS, needs, studies)
    assert twins["name"] == AS_WRITTEN and "rule" not in twins  # the default's record is what it was
    scene, model = adequacy.choose(CLUMPS, needs, studies, rule="pooled")
    assert model["name"] == "slice_10dp+dt_1/10" and model["rule"] == "pooled"
    g = model["adequacy"]["F11.gradient"]
    assert g["rule"] == "pooled" and g["adequate"] and g["provisional"]
    assert g["bound"] == pytest.approx(biasmodel.pooled(studies, GRAD).bound)
    assert g["bound_twins"] > adequacy.RESOLUTION[GRAD] > g["bound"]  # 0.30 by the twins
    assert "pooled |bias| up to" in g["why"] and "the twins'" in g["why"]
    # a quantity outside the pooled set keeps the twins' bound
    assert "rule" not in model["adequacy"]["F11.fill"]
    with pytest.raises(InputError) as exc:
        adequacy.choose(CLUMPS, needs, studies, rule="loose")
    assert exc.value.key == "--adequacy-rule"


def _claims():
    from liggghts_drum.check import load_claims

    return load_claims(REF / "values.toml", None)


def test_clear_fail_margin_counts_the_errors_on_the_failing_side():
    assert adequacy.clear_fail_margin("min", 1.0, 2.0, [(0.5, 0.1)]) == pytest.approx(0.3)
    assert adequacy.clear_fail_margin("min", 1.0, 2.0, [(1.2, 0.2), (0.9, 0.3)]) == pytest.approx(-0.5)
    assert adequacy.clear_fail_margin("max", 0.0, 2.0, [(0.5, 0.1)]) == pytest.approx(0.3)
    with pytest.raises(ValueError):
        adequacy.clear_fail_margin("value", 0.0, 2.0, [(0.5, 0.1)])


def _noisy_negative_spin_run(folder: Path) -> Path:
    """f26_mu0.7 whose most negative near-wall slice is -0.5 Omega +- 0.4 Omega: not below 0 by 2 sigma."""
    om = 10.0 * 2 * math.pi / 60
    (folder / "analysis").mkdir(parents=True)
    (folder / "scene.toml").write_text(dumps_toml(F26))
    (folder / "run.json").write_text(json.dumps({"status": "ok", "engine": "liggghts", "np": 1, "cpu_s": 1.0}))
    (folder / "analysis" / "summary.json").write_text(json.dumps({"angle_of_repose_deg": 22.6}))
    rows = [(0.043, 1.0 * om, 0.1 * om), (0.046, -0.5 * om, 0.4 * om), (0.049, 1.2 * om, 0.1 * om)]
    (folder / "analysis" / "profile.csv").write_text(
        "r_m,v_t_mps,v_t_err_mps,spin_radps,spin_err_radps,count\n"
        + "".join(f"{r},0.0,0.001,{s},{e},100\n" for r, s, e in rows)
    )
    return folder


@pytest.mark.parametrize("rule, verdict", [("pooled", "undecided"), (None, "fail")])
def test_a_noisy_fail_under_a_bias_only_bound_escalates(tmp_path, rule, verdict):
    entry = {"quantity": "profile.negative_spin_min_over_omega", "bound": 0.09, "bias": -0.03}
    model = {
        "name": "slice_10dp+dt_1/10",
        "adequacy": {"F8.negative_spin": {**entry, **({"rule": rule} if rule else {})}},
    }
    publish(_noisy_negative_spin_run(tmp_path / "run"), tmp_path / "store", "f26_mu0.7", paper_scene=F26, model=model)
    row = {r["id"]: r for r in campaign_rows(tmp_path / "store", REF)}["F8.negative_spin"]
    # -0.5 + 2 x 0.4 = 0.3 above 0: the rule fails it; 0.3 beyond the 0.09 bound, so the twins-style
    # bound (noise in it) decides the fail, while a bias-only bound asks for the scene as written
    assert row["verdict"] == verdict
    assert row["escalate"] == (["f26_mu0.7"] if rule else [])
