"""No impossible number reported silently: out of physical bounds is NaN with a reason and a warning.

The committed store held passive-region solid fractions of 0.80, 0.86 and 2.24 (denser than any
packing of spheres) and an inverted radius range for the lowest fill; each must read NaN with
its reason, from the analysis and from an entry written before the guard.
"""

import json
import logging
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from liggghts_drum.analysis import analyze
from liggghts_drum.analysis.bounds import BOUNDS, KEPLER_PACKING, UNDEFINED_KEY, guard
from liggghts_drum.analysis.synthetic import rigid_fields, segment_bed, write_bed_dump
from liggghts_drum.campaign.store import read_point

STORE = Path(__file__).resolve().parents[2] / "reference" / "third2010" / "results"
FD = "fill_level_definitions."


def summary(**fill_defs):
    return {
        "fill_level": 0.24,
        "segment_half_angle_deg": 64.8,
        "angle_of_repose_deg": 22.6,
        "angle_of_repose_err_deg": 0.1,
        "wall": {"velocity_ratio_rigid": 0.97},
        "mellmann_mu_w_crit": 0.25,
        "fill_level_definitions": {
            "passive_solid_fraction": 0.62,
            "passive_solid_fraction_err": 0.003,
            "passive_r_range_m": [0.035, 0.041],
            "from_particle_volume": 0.21,
            "from_particle_volume_err": 0.002,
            "solids_volume_fraction": 0.13,
            **fill_defs,
        },
    }


def test_kepler_is_the_densest_sphere_packing():
    assert KEPLER_PACKING == pytest.approx(0.74048, abs=1e-5)


def test_a_bed_within_bounds_is_unchanged():
    s = summary()
    g, new = guard(s)
    assert g == s and new == {} and UNDEFINED_KEY not in g


@pytest.mark.parametrize("phi", [0.80, 0.86, 2.24])
def test_a_solid_fraction_denser_than_any_packing_is_nan_with_its_reason(phi, caplog):
    s = summary(passive_solid_fraction=phi)
    with caplog.at_level(logging.WARNING, logger="liggghts_drum.analysis.bounds"):
        g, new = guard(s, where="f26_mu0.5")
    F = g["fill_level_definitions"]
    # the value and everything computed from it: NaN, never a number
    for k in (
        "passive_solid_fraction",
        "passive_solid_fraction_err",
        "from_particle_volume",
        "from_particle_volume_err",
    ):
        assert math.isnan(F[k]), k
        assert FD + k in g[UNDEFINED_KEY]
    assert f"{phi:.4g}" in g[UNDEFINED_KEY][FD + "passive_solid_fraction"]
    assert F["solids_volume_fraction"] == 0.13  # not derived from it: kept
    assert s["fill_level_definitions"]["passive_solid_fraction"] == phi  # the input is not modified
    (rec,) = [r for r in caplog.records if "passive_solid_fraction" in r.getMessage()]
    assert "f26_mu0.5" in rec.getMessage() and "3 value(s) computed from it" in rec.getMessage()
    assert set(new) == {FD + k for k in ("passive_solid_fraction", "passive_solid_fraction_err")} | {
        FD + "from_particle_volume",
        FD + "from_particle_volume_err",
    }


def test_an_inverted_range_is_nan_with_its_reason():
    g, new = guard(summary(passive_r_range_m=[0.0444, 0.0410], passive_solid_fraction=None))
    assert g["fill_level_definitions"]["passive_r_range_m"] is None
    assert "inverted" in g[UNDEFINED_KEY][FD + "passive_r_range_m"]
    assert "inverted" in g[UNDEFINED_KEY][FD + "passive_solid_fraction"]  # why it has no value either


@pytest.mark.parametrize("b", BOUNDS, ids=lambda b: b.key)
def test_every_bound_refuses_a_value_beyond_it(b):
    s = summary()
    bad = (b.hi * 1.5 + 1.0) if b.hi is not None else (b.lo - 1.0)
    *path, leaf = b.key.split(".")
    d = s
    for k in path:
        d = d.setdefault(k, {})
    d[leaf] = bad
    g, new = guard(s)
    assert b.key in new and b.reason in g[UNDEFINED_KEY][b.key]


def test_store_entries_analysed_before_the_guard_read_nan(tmp_path, caplog):
    for name in ("f26_mu0.5", "fill_n4500"):
        shutil.copytree(STORE / name, tmp_path / name)
    raw = json.loads((tmp_path / "f26_mu0.5" / "summary.json").read_text())
    raw[UNDEFINED_KEY] = {}
    raw["fill_level_definitions"]["passive_solid_fraction"] = 0.8619863950839476  # as first published
    (tmp_path / "f26_mu0.5" / "summary.json").write_text(json.dumps(raw))
    with caplog.at_level(logging.WARNING):
        pub = read_point(tmp_path / "f26_mu0.5")
    F = pub.summary["fill_level_definitions"]
    assert (
        math.isnan(F["passive_solid_fraction"]) and "0.862" in pub.summary[UNDEFINED_KEY][FD + "passive_solid_fraction"]
    )
    assert any("f26_mu0.5" in r.getMessage() for r in caplog.records)
    low = read_point(tmp_path / "fill_n4500").summary
    assert low["fill_level_definitions"]["passive_r_range_m"] is None


def test_committed_store_holds_no_impossible_number():
    for f in sorted(STORE.glob("*/summary.json")):
        _, new = guard(json.loads(f.read_text()), where=str(f))
        assert new == {}, f


def test_the_analysis_of_a_shallow_bed_says_why_it_has_no_packing(tmp_path):
    rng = np.random.default_rng(5)
    R = 0.05

    def make(k):
        b = segment_bed(600, rng, theta_deg=25.0, r_s_m=0.036)
        b.update(rigid_fields(b, math.pi / 3))
        return b

    write_bed_dump(tmp_path / "d.txt", 12, make)
    s = analyze(tmp_path / "d.txt", tmp_path / "out", rpm=10.0, drum_diameter_m=2 * R)
    written = json.loads((tmp_path / "out" / "summary.json").read_text())
    for got in (s, written):
        assert got["fill_level_definitions"]["passive_solid_fraction"] is None
        assert got["fill_level_definitions"]["passive_r_range_m"] is None  # r_s = 36 mm: inverted
        assert got[UNDEFINED_KEY][FD + "passive_solid_fraction"]
    assert 0 < s["fill_level"] < 0.1  # the quantities that apply are still numbers
