"""Angle of repose by several definitions, and the fill level by surface and by volume.

Synthetic beds: points uniform in the part of a drum (radius R - a) below a surface at
distance ``r_s`` from the axis, tilted by θ0. The surface is flat (every definition must
give θ0) or S-shaped, ``r = r_s + k u³`` along the tilted axes (``u`` downslope, ``r``
into the bed). With ``k < 0`` the surface is steepest in the middle and flatter towards
both walls (a sigmoid). Expected, as in :mod:`liggghts_drum.analysis.surface`:
end_chord < full_chord < central60 < θ0, and centroid < θ0 (the bed is raised at the
lower end). With ``k > 0`` (steeper towards the walls) every inequality reverses.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from liggghts_drum.analysis import analyze
from liggghts_drum.analysis.base import Particles, surface_axes
from liggghts_drum.analysis.surface import (
    FILL_DEFINITIONS,
    THETA_DEFINITIONS,
    passive_solid_fraction,
    surface_end_angles,
    theta_definitions,
)
from liggghts_drum.analysis.synthetic import rigid_fields, segment_bed, write_bed_dump
from liggghts_drum.check import Result, quantity
from liggghts_drum.scene import load

R, A = 0.05, 0.0015
SCENES = Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes"


def bed(n, rng, theta_deg, r_s, k=0.0, length=0.1):
    """Canonical particles uniform in the disc of radius R - a below r = r_s + k u³."""
    t, nrm = surface_axes(math.radians(theta_deg))
    rmax = R - A
    xs, ys, got = [], [], 0
    while got < n:
        m = 4 * (n - got) + 64
        px, py = rng.uniform(-rmax, rmax, m), rng.uniform(-rmax, rmax, m)
        u, r = px * t[0] + py * t[1], px * nrm[0] + py * nrm[1]
        ok = (px**2 + py**2 <= rmax**2) & (r >= r_s + k * u**3)
        xs.append(px[ok])
        ys.append(py[ok])
        got += int(ok.sum())
    x, y = np.concatenate(xs)[:n], np.concatenate(ys)[:n]
    zero = np.zeros(n)
    rad = np.full(n, A)
    return Particles(
        x=x,
        y=y,
        z=rng.uniform(-length / 2, length / 2, n),
        vx=zero,
        vy=zero,
        vz=zero,
        spin=zero,
        radius=rad,
        mass=rad**3,
    )


def mean_definitions(rng, frames, **kw):
    res = [theta_definitions(bed(20000, rng, **kw)) for _ in range(frames)]
    return {k: math.degrees(float(np.mean([r[k] for r in res]))) for k in THETA_DEFINITIONS}


@pytest.mark.parametrize("theta0", [15.0, 27.0, 40.0])
@pytest.mark.parametrize("r_s", [0.0069, 0.0195])  # f ~ 42 % and ~ 26 %
def test_flat_surface_every_definition_gives_the_tilt(theta0, r_s):
    rng = np.random.default_rng(int(theta0 * 1000 + r_s * 1e4))
    # 4 frames of 20,000 random points: a random fill is noisier than a packing (end_chord
    # scatters by ~0.4 deg per frame here); the pipeline averages ~1,000 frames
    got = mean_definitions(rng, 4, theta_deg=theta0, r_s=r_s)
    assert set(got) == set(THETA_DEFINITIONS)
    for name, th in got.items():
        assert th == pytest.approx(theta0, abs=0.5), name


def test_end_points_lie_on_the_wetted_arc():
    rng = np.random.default_rng(5)
    p = bed(20000, rng, 27.0, 0.0069)
    lo, hi = surface_end_angles(p)
    eps = math.degrees(math.acos(0.0069 / (R - A)))
    # each end sits within about one diameter of arc (3.5 deg) inside the true end
    assert 0 < 27.0 + eps - math.degrees(hi) < 3.5
    assert 0 < math.degrees(lo) - (27.0 - eps) < 3.5


@pytest.mark.parametrize("k, sign", [(-60.0, -1), (60.0, +1)])
def test_s_shaped_surface_definitions_differ_in_the_expected_direction(k, sign):
    theta0 = 27.0
    got = mean_definitions(np.random.default_rng(9), 2, theta_deg=theta0, r_s=0.0069, k=k)
    c, f, e, g = (got[n] for n in ("surface_fit_central60", "surface_fit_full_chord", "end_chord", "centroid"))
    # k = -60 /m^2: slope change k L^2 ~ -0.14 at the walls (about 8 deg); margins >= 1 deg
    assert sign * (c - theta0) > 1.0  # the central fit already sees some curvature
    assert sign * (f - c) > 1.5  # the full chord weighs the ends more
    assert sign * (e - f) > 1.5  # the end chord joins the ends only
    assert sign * (g - theta0) > 2.0  # mass moves towards the raised end


def test_passive_solid_fraction_from_block_counts():
    r = (np.arange(100) + 0.5) * 0.5e-3
    dr, w, L, vp = 0.5e-3, 5e-3, 0.1, 1.4e-8
    phi_true = 0.6
    per_slice_per_frame = phi_true * dr * w * L / vp
    frames_b = np.array([10, 10, 10, 11])
    scale = np.array([1.0, 1.02, 0.98, 1.0])  # block-to-block scatter of the density
    counts = np.outer(frames_b * scale, np.full(r.size, per_slice_per_frame))
    out = passive_solid_fraction(
        r,
        counts,
        frames_b,
        r_s_m=0.007,
        radius_m=R,
        diameter_m=0.003,
        particle_volume_m3=vp,
        slice_m=dr,
        slab_width_m=w,
        band_length_m=L,
    )
    lo, hi = out["r_range_m"]
    assert lo == pytest.approx(0.007 + 0.5 * (R - 0.007)) and hi == pytest.approx(R - 0.009)
    assert out["n_slices"] == int(np.sum((r >= lo) & (r <= hi)))
    assert out["value"] == pytest.approx(phi_true * np.average(scale, weights=frames_b), rel=1e-9)
    assert 0.002 < out["err"] < 0.02
    empty = passive_solid_fraction(
        r,
        counts,
        frames_b,
        r_s_m=0.045,
        radius_m=R,
        diameter_m=0.003,
        particle_volume_m3=vp,
        slice_m=dr,
        slab_width_m=w,
        band_length_m=L,
    )
    assert math.isnan(empty["value"]) and empty["n_slices"] == 0
    # a shallow bed leaves a range narrower than two diameters (one layer of centres): no value
    shallow = passive_solid_fraction(
        r,
        counts,
        frames_b,
        r_s_m=0.031,
        radius_m=R,
        diameter_m=0.003,
        particle_volume_m3=vp,
        slice_m=dr,
        slab_width_m=w,
        band_length_m=L,
    )
    assert math.isnan(shallow["value"]) and shallow["r_range_m"][1] - shallow["r_range_m"][0] < 0.006
    assert "under two particle diameters" in shallow["reason"] and "reason" not in out


def test_pipeline_reports_the_definitions_side_by_side(tmp_path):
    rng = np.random.default_rng(2)
    n, rs, th = 4000, 0.0075, 25.0
    om = math.pi / 3

    def make(k):
        b = segment_bed(n, rng, theta_deg=th, r_s_m=rs)
        b.update(rigid_fields(b, om))
        return b

    write_bed_dump(tmp_path / "d.txt", 12, make)
    s = analyze(tmp_path / "d.txt", tmp_path / "out", rpm=10.0, drum_diameter_m=2 * R)
    T = s["theta_definitions"]
    assert T["surface_fit_central60_deg"] == s["angle_of_repose_deg"]
    assert T["surface_fit_central60_err_deg"] == s["angle_of_repose_err_deg"]
    for name in THETA_DEFINITIONS:
        assert T[f"{name}_deg"] == pytest.approx(th, abs=0.6), name
        assert 0 < T[f"{name}_err_deg"] < 0.5
        assert T["methods"][name]
    res = Result(Path("."), load(SCENES / "base.toml"), {}, s)
    assert quantity(res, "summary.theta_definitions.end_chord_deg") == (T["end_chord_deg"], T["end_chord_err_deg"])
    header = (tmp_path / "out" / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["step", "theta_deg", "omega_bed_radps", "n_particles"]
    assert {f"theta_{k}_deg" for k in THETA_DEFINITIONS} <= set(header)

    F = s["fill_level_definitions"]
    assert F["from_surface"] == s["fill_level"] and set(FILL_DEFINITIONS) <= set(F["methods"])
    rmax = R - 2.5 * A  # segment_bed leaves a gap at the wall
    eps = math.acos(rs / rmax)
    area = rmax**2 * (eps - math.sin(eps) * math.cos(eps))
    vp = 4 / 3 * math.pi * A**3
    length = 0.03  # periodic slice: the whole length
    assert F["band_length_m"] == pytest.approx(length)
    assert F["solids_volume_fraction"] == pytest.approx(n * vp / (math.pi * R**2 * length), rel=1e-9)
    phi = n * vp / (area * length)
    # independent random frames: the counts are Poisson; a block error from 10 blocks is
    # itself uncertain by ~25 %, so the tolerance uses the larger of the two
    lo, hi = F["passive_r_range_m"]
    counted = phi * (hi - lo) * 5e-3 * length / vp * s["n_frames"]
    sig = max(F["passive_solid_fraction_err"], phi / math.sqrt(counted))
    assert 0.4 < F["passive_solid_fraction_err"] / (phi / math.sqrt(counted)) < 2.5
    assert abs(F["passive_solid_fraction"] - phi) < 3 * sig
    f_vol = area / (math.pi * R**2)
    assert abs(F["from_particle_volume"] - f_vol) < 3 * f_vol * sig / phi
    assert quantity(res, "summary.fill_level_definitions.passive_solid_fraction")[1] == F["passive_solid_fraction_err"]
