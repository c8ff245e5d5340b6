"""A profiles claim's reduced-model bias measured on its own pair (campaign.pairs), on the committed studies."""

import dataclasses
import math

import pytest

from liggghts_drum import data
from liggghts_drum.campaign import adequacy, pairs, reproduce
from liggghts_drum.check import tvp_rms_rel
from liggghts_drum.selection import default_studies

SLICE = "slice_10dp+dt_1/10"


@pytest.fixture(scope="module")
def campaign():
    return reproduce.Campaign(data.paper_dir())


@pytest.fixture(scope="module")
def studies():
    return default_studies()


def _claim(campaign, cid):
    return next(c for c in campaign.claims if c.id == cid)


def _study(studies, name):
    return next(s for s in studies if s["source"].endswith(f"/{name}/tradeoff.json"))


def test_f10_shape_is_measured_on_its_own_pair(campaign, studies):
    ev = pairs.pair_evidence(campaign.claims, campaign.scenes, studies)
    a, b = (_study(studies, n)["source"] for n in ("base_family", "lifters_high_family"))
    got = ev[(a, SLICE)]["F10.shape"]
    assert got == ev[(b, SLICE)]["F10.shape"]
    assert len(got) == 3 * 3 - 1  # reference + 2 twins each way, less the references' own pair
    bound = max(abs(x) + e for x, e in got)
    need = adequacy.DEFAULT_FRACTION * _claim(campaign, "F10.shape").paper
    assert bound < need  # 0.0277 against 0.0333


def test_the_shared_shape_error_cancels_in_the_pair(studies):
    """Reduced against reduced is closer to the full pair than reduced against as written: the
    slice's TVP error is common to the two scenes, so the difference the claim reads keeps less of it."""
    (ra, ta), (rb, tb) = (pairs._study_runs(_study(studies, n)) for n in ("base_family", "lifters_high_family"))
    full, _ = tvp_rms_rel(ra, rb)
    both = [abs(tvp_rms_rel(x, y)[0] - full) for x in ta[SLICE] for y in tb[SLICE]]
    mixed = [abs(tvp_rms_rel(x, rb)[0] - full) for x in ta[SLICE]] + [
        abs(tvp_rms_rel(ra, y)[0] - full) for y in tb[SLICE]
    ]
    assert len(both) == 4 and len(mixed) == 4
    assert max(both) < min(mixed)
    # and each scene's own TVP error (noise included) is what the family rule had to add up
    own = [tvp_rms_rel(x, ra)[0] for x in ta[SLICE]] + [tvp_rms_rel(y, rb)[0] for y in tb[SLICE]]
    assert max(both) < min(own) / 3


def test_evidence_needs_every_pair_and_stays_with_its_studies(campaign, studies):
    f10 = _claim(campaign, "F10.shape")
    # a third scene without a study of its own: one pair unmeasured, so no evidence at all
    three = dataclasses.replace(f10, scenes=[*f10.scenes, "f26_mu0.5_lifters"])
    assert pairs.pair_evidence([three], campaign.scenes, studies) == {}
    # F7.shape: two of its four scenes are no study's reference
    assert pairs.pair_evidence([_claim(campaign, "F7.shape")], campaign.scenes, studies) == {}
    # studies without published points (an installed wheel's, a user's): nothing read, nothing given
    bare = [{k: v for k, v in s.items() if k != "loaded_from"} for s in studies]
    assert pairs.pair_evidence([f10], campaign.scenes, bare) == {}


def test_the_planner_reduces_both_scenes_on_the_pairs_evidence(campaign, studies):
    ev = campaign.pair_evidence()
    scene = campaign.scenes["base_lifters"]
    needs = adequacy.needs_of(campaign.claims, "base_lifters")
    _, without = adequacy.choose(scene, needs, studies)
    _, model = adequacy.choose(scene, needs, studies, claim_evidence=ev)
    assert without["name"] == "as written"
    assert "F10.shape" in without["rejected"][0]["why"]
    a = model["adequacy"]["F10.shape"]
    assert model["name"] == SLICE and a["evidence"] == "claim" and a["adequate"]
    assert a["bound"] < a["limit"] < a["bound_quantity"]  # the pair's bound passes where the per-scene one did not
    assert math.isclose(a["limit"], adequacy.DEFAULT_FRACTION * 0.1)
    # the empty-store plan: base_lifters reduced by default, base too under the pooled rule
    plan = {pp.name: pp for pp in campaign.plan(empty_store=True)}
    assert not plan["base_lifters"].as_written and plan["base"].as_written
    pooled = {pp.name: pp for pp in campaign.plan(empty_store=True, rule="pooled")}
    assert not pooled["base"].as_written and not pooled["base_lifters"].as_written


def test_a_plan_given_its_studies_as_an_iterator_sees_them_whole(campaign, studies):
    """plan(studies=...) reads them once for the evidence and the choice alike (a generator is not spent twice)."""
    as_list = [(pp.name, pp.as_written) for pp in campaign.plan(empty_store=True, studies=studies)]
    as_iter = [(pp.name, pp.as_written) for pp in campaign.plan(empty_store=True, studies=iter(studies))]
    assert as_iter == as_list and any(not w for _, w in as_list)
