"""Analysis on synthetic dumps with known answers, on a real LIGGGHTS dump, and bad input."""

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from liggghts_drum import physics
from liggghts_drum.analysis import (
    analyze,
    block_mean_error,
    classify_regime,
    detect_steady,
    fit_nakagawa,
    mellmann_mu_w_crit,
    nakagawa,
)
from liggghts_drum.analysis.base import surface_axes
from liggghts_drum.analysis.synthetic import nakagawa_fields, rigid_fields, segment_bed, write_bed_dump
from liggghts_drum.cli.analyze import add_analyze_arguments, analysis_options, join_signed_values
from liggghts_drum.errors import InputError
from liggghts_drum.frames import DumpError, write_dump
from liggghts_drum.workflow import analyze_dumps

TINY = Path(__file__).resolve().parents[1] / "data" / "liggghts_tiny" / "dump.tiny.txt.gz"
RPM = 10.0
OM = RPM * 2 * math.pi / 60
R, A = 0.05, 0.0015
THETA, RS = 25.0, 0.0075


def wall_layer(rng, n, theta_deg=THETA, r_s=RS, length=0.03):
    """n particles touching the wall (rho = R - a) inside the bed segment."""
    _, nrm = surface_axes(math.radians(theta_deg))
    phi0 = math.atan2(nrm[1], nrm[0])
    half = math.acos((r_s + 2 * A) / (R - A))
    phi = rng.uniform(phi0 - half, phi0 + half, n)
    return {
        "x": (R - A) * np.cos(phi),
        "y": (R - A) * np.sin(phi),
        "z": rng.uniform(-length / 2, length / 2, n),
        "radius": np.full(n, A),
    }


def merge(*parts):
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def rigid_bed_maker(rng, n=4000, noise=0.002, wall_v=None, wall_spin=None):
    def make(k):
        b = segment_bed(n, rng, theta_deg=THETA, r_s_m=RS)
        b.update(rigid_fields(b, OM))
        b["vx"] = b["vx"] + rng.normal(0, noise, n)
        w = wall_layer(rng, 150)
        w.update(rigid_fields(w, OM))
        if wall_v is not None:  # imposed slip: azimuthal speed wall_v * omega R
            phi = np.arctan2(w["y"], w["x"])
            w["vx"], w["vy"] = -wall_v * OM * R * np.sin(phi), wall_v * OM * R * np.cos(phi)
            w["omegaz"] = np.full(150, wall_spin * OM)
        return merge(b, w)

    return make


@pytest.fixture(scope="module")
def rigid(tmp_path_factory):
    d = tmp_path_factory.mktemp("rigid")
    write_bed_dump(d / "dump.txt", 16, rigid_bed_maker(np.random.default_rng(1)))
    s = analyze_dumps(d / "dump.txt", d / "out", rpm=RPM, drum_diameter_m=2 * R)  # with the figures
    return s, d / "out"


def test_rigid_rotation_profile_is_minus_omega_r(rigid):
    s, out = rigid
    P = pd.read_csv(out / "profile.csv")
    assert list(P.columns) == ["r_m", "v_t_mps", "v_t_err_mps", "spin_radps", "spin_err_radps", "count"]
    inside = P[(P["count"] > 20) & (P.r_m < R - 3 * A)]
    assert len(inside) > 60
    z = (inside.v_t_mps + OM * inside.r_m) / inside.v_t_err_mps
    assert np.abs(z).max() < 5 and np.mean(z**2) < 3  # within the block errors
    np.testing.assert_allclose(inside.spin_radps, OM, rtol=1e-6)
    assert s["nakagawa"]["omega_free"]["omega_hat_radps"] == pytest.approx(OM, rel=0.01)
    assert "block-averaged" in s["errors"] and s["n_blocks"] >= 8


def test_rigid_rotation_surface_fill_and_wall(rigid):
    s, out = rigid
    assert s["steady"] and s["steady_from_step"] == 0 and s["n_frames"] == 16
    assert s["angle_of_repose_deg"] == pytest.approx(THETA, abs=0.5)
    assert s["r_s_m"] == pytest.approx(RS, abs=0.5e-3)
    eps = math.acos(RS / R)
    assert s["fill_level"] == pytest.approx(physics.segment_fill_fraction(eps), abs=0.01)
    assert s["segment_half_angle_deg"] == pytest.approx(math.degrees(eps), abs=1.0)
    w = s["wall"]
    assert w["velocity_ratio"] == pytest.approx((R - A) / R, rel=1e-6)
    assert w["velocity_ratio_rigid"] == pytest.approx((R - A) / R, rel=1e-6)
    assert w["spin_ratio"] == pytest.approx(A / R, rel=1e-6)
    assert s["regime"] == "rolling"
    assert s["mellmann_mu_w_crit"] == pytest.approx(
        mellmann_mu_w_crit(
            s["angle_of_repose_deg"], s["fill_level"], math.radians(s["segment_half_angle_deg"]), OM, 2 * R
        ),
        rel=1e-9,
    )
    for fig in ("fig3_tvp.png", "fig4_nakagawa.png", "fig8_spin.png", "snapshot.png"):
        assert (out / fig).stat().st_size > 5000
    assert json.loads((out / "summary.json").read_text())["angle_of_repose_deg"] == s["angle_of_repose_deg"]


def test_conventions_mirrored_and_rotated_axes(tmp_path):
    """The same bed turning clockwise (mirrored), and with the axis along x, gravity -z."""
    rng = np.random.default_rng(5)
    base = rigid_bed_maker(rng, n=3000, noise=0.0)
    frames = [base(k) for k in range(12)]

    def mirrored(k):
        f = dict(frames[k])
        f.update(x=-f["x"], vx=-f["vx"], omegaz=-f["omegaz"])
        return f

    write_bed_dump(tmp_path / "cw.txt", 12, mirrored)
    s = analyze(tmp_path / "cw.txt", tmp_path / "cw", rpm=-RPM, drum_diameter_m=2 * R)
    assert s["angle_of_repose_deg"] == pytest.approx(THETA, abs=0.5)
    P = pd.read_csv(tmp_path / "cw" / "profile.csv")
    P = P[P["count"] > 10]
    # each particle has v.t = -Omega r exactly; a slice mean differs by < Omega dr/2
    np.testing.assert_allclose(P.v_t_mps, -OM * P.r_m, atol=OM * 0.25e-3 + 2e-5)
    np.testing.assert_allclose(P.spin_radps, OM, rtol=1e-6)  # positive: spinning with the drum

    # axis x, gravity -z: dump (x, y, z) = (z', x', y')
    def rotated(k):
        f = frames[k]
        return {
            "x": f["z"],
            "y": f["x"],
            "z": f["y"],
            "vx": f["vz"],
            "vy": f["vx"],
            "vz": f["vy"],
            "omegax": f["omegaz"],
            "omegaz": np.zeros_like(f["x"]),
            "radius": f["radius"],
        }

    write_bed_dump(tmp_path / "rot.txt", 12, rotated, periodic_z=False)
    s2 = analyze(
        tmp_path / "rot.txt",
        tmp_path / "rot",
        rpm=RPM,
        drum_diameter_m=2 * R,
        axis="x",
        gravity="-z",
        band_m=None,
    )
    assert s2["angle_of_repose_deg"] == pytest.approx(THETA, abs=0.5)
    assert s2["wall"]["spin_over_omega"] == pytest.approx(1.0, rel=1e-6)


def test_imposed_nakagawa_profile_recovered_within_2_percent(tmp_path):
    rng = np.random.default_rng(2)
    r0, vm = 0.029, 0.302

    def make(k):
        b = segment_bed(4000, rng, theta_deg=THETA, r_s_m=RS)
        b.update(nakagawa_fields(b, THETA, r0, vm, OM))
        b["vx"] = b["vx"] + rng.normal(0, 0.003, len(b["x"]))
        b["vy"] = b["vy"] + rng.normal(0, 0.003, len(b["x"]))
        return b

    write_bed_dump(tmp_path / "n.txt", 20, make)
    s = analyze(tmp_path / "n.txt", tmp_path / "out", rpm=RPM, drum_diameter_m=2 * R)
    for key in ("omega_fixed", "omega_free"):
        f = s["nakagawa"][key]
        assert f["r0_m"] == pytest.approx(r0, rel=0.02), key
        assert f["vm_mps"] == pytest.approx(vm, rel=0.02), key
        assert 0 < f["r0_err_m"] < 0.02 * r0 and 0 < f["vm_err_mps"] < 0.02 * vm
        assert f["r0_interval_m"][0] <= f["r0_m"] <= f["r0_interval_m"][1]
    assert s["nakagawa"]["omega_free"]["omega_hat_radps"] == pytest.approx(OM, rel=0.02)
    assert s["nakagawa"]["omega_fixed"]["omega_hat_radps"] == OM
    assert s["angle_of_repose_deg"] == pytest.approx(THETA, abs=0.5)


def test_fit_nakagawa_exact_data():
    r = np.arange(0.0075, 0.047, 0.0005)
    v = nakagawa(r, 0.023, 0.2, 0.9)
    f = fit_nakagawa(r, v, None, r_s_m=0.0075, r_max_m=0.047)
    assert f["r0_m"] == pytest.approx(0.023, rel=1e-4)
    assert f["vm_mps"] == pytest.approx(0.2, rel=1e-4)
    assert f["omega_hat_radps"] == pytest.approx(0.9, rel=1e-4)


def test_imposed_wall_slip_and_spin(tmp_path):
    write_bed_dump(tmp_path / "w.txt", 12, rigid_bed_maker(np.random.default_rng(3), n=3000, wall_v=0.6, wall_spin=5.0))
    s = analyze(tmp_path / "w.txt", tmp_path / "out", rpm=RPM, drum_diameter_m=2 * R)
    w = s["wall"]
    assert w["velocity_ratio"] == pytest.approx(0.6, rel=1e-6)
    assert w["spin_ratio"] == pytest.approx(5.0 * A / R, rel=1e-6)
    assert w["spin_over_omega"] == pytest.approx(5.0, rel=1e-6)
    assert w["n_samples"] == 12 * 150
    assert s["regime"] == "slipping"


def test_transient_is_cut_and_reported(tmp_path):
    rng = np.random.default_rng(4)

    def make(k):  # bed at rest for 6 frames (theta ~ 0), then steady rigid rotation
        tilt = 2.0 if k < 6 else THETA
        b = segment_bed(2500, rng, theta_deg=tilt, r_s_m=RS)
        b.update(rigid_fields(b, OM if k >= 6 else 0.0))
        return b

    write_bed_dump(tmp_path / "t.txt", 30, make, dstep=500)
    s = analyze(tmp_path / "t.txt", tmp_path / "out", rpm=RPM, drum_diameter_m=2 * R)
    assert s["steady"] and s["steady_from_step"] == 6 * 500
    assert s["n_frames"] == 24 and s["n_frames_total"] == 30
    assert s["angle_of_repose_deg"] == pytest.approx(THETA, abs=0.5)


def test_detect_steady_rules():
    rng = np.random.default_rng(0)
    n = 60
    steps = np.arange(n) * 100
    theta = 25 + rng.normal(0, 0.3, n)
    theta[:10] = np.linspace(0, 25, 10)
    w = OM + rng.normal(0, 0.01, n)
    d = detect_steady(steps, theta, w, OM)
    assert d["steady"] and 9 <= d["cut_frames"] <= 15
    drift = detect_steady(steps, np.linspace(10, 40, n), w, OM)
    assert not drift["steady"] and drift["steady_from_step"] is None
    short = detect_steady(steps[:5], theta[:5], w[:5], OM)
    assert not short["steady"] and "frames" in short["reason"]


def test_block_mean_error_equal_blocks():
    m = np.array([1.0, 2.0, 3.0, 6.0])
    mean, err, B = block_mean_error((m * 5)[:, None], np.full((4, 1), 5.0))
    assert mean[0] == pytest.approx(3.0) and B[0] == 4
    assert err[0] == pytest.approx(np.std(m, ddof=1) / 2)


def test_mellmann_paper_value():
    # paper: mu = 0.7, f = 26 %, eps = 67 deg, theta = 25 deg, 10 rpm, D = 100 mm -> 0.27
    mu = mellmann_mu_w_crit(25.0, 0.26, math.radians(67), OM, 0.1)
    assert mu == pytest.approx(0.27, abs=0.005)


def test_regime_rule():
    kw = dict(velocity_ratio_rigid=0.97)
    assert classify_regime(froude=0.0056, velocity_ratio=0.95, spin_over_omega=1.2, **kw) == "rolling"
    assert classify_regime(froude=0.0056, velocity_ratio=0.5, spin_over_omega=8, **kw) == "slipping"
    assert classify_regime(froude=0.0056, velocity_ratio=0.2, spin_over_omega=1, **kw) == "sliding"
    assert classify_regime(froude=0.05, velocity_ratio=0.96, spin_over_omega=1, **kw) == "cascading"
    assert classify_regime(froude=1.2, velocity_ratio=0.96, spin_over_omega=1, **kw) == "centrifuging"


def test_real_liggghts_run_sane(tmp_path):
    """1 s of 162 spheres (d = 3 mm) in a 50 mm drum at 30 rpm, periodic 6.2 mm slice."""
    s = analyze(TINY, tmp_path / "b", rpm=30, drum_diameter_m=0.05, require_steady=False)
    assert s["n_frames_total"] == 26
    # frame 0 is the bed at rest, but the surging bed later passes through theta ~ 0 too
    assert 0 <= s["steady_detection"]["cut_frames"] <= 6
    assert s["n_frames"] >= 20
    assert 5 < s["angle_of_repose_deg"] < 40
    assert 0.25 < s["fill_level"] < 0.5  # 162 spheres of 3 mm in a 50 mm x 6.2 mm slice
    assert 0 < s["r_s_m"] < 0.015
    assert s["band_used_m"] == "whole length"  # periodic axis
    assert 0 < s["wall"]["velocity_ratio"] < 1.0  # the bed lags the wall (stick-slip)
    assert s["wall"]["velocity_ratio_rigid"] == pytest.approx(1 - 0.0015 / 0.025, abs=0.01)
    assert 0 < s["mellmann_mu_w_crit"] < 0.7
    P = pd.read_csv(tmp_path / "b" / "profile.csv")
    assert P["count"].sum() > 100 and (P.r_m.abs() <= 0.025).all()
    assert np.nanmax(np.abs(P.v_t_mps)) < 0.3  # the wall moves at 0.079 m/s


def test_unsteady_run_is_reported_not_averaged(tmp_path):
    rng = np.random.default_rng(6)

    def make(k):  # the bed keeps tilting: never steady
        b = segment_bed(2000, rng, theta_deg=5 + 1.5 * k, r_s_m=RS)
        b.update(rigid_fields(b, OM))
        return b

    write_bed_dump(tmp_path / "u.txt", 20, make)
    s = analyze(tmp_path / "u.txt", tmp_path / "a", rpm=RPM, drum_diameter_m=2 * R)
    assert s["steady"] is False and s["steady_from_step"] is None and s["n_frames"] == 0
    assert s["regime"] == "not steady" and "not averaged" in s["note"]
    assert not (tmp_path / "a" / "profile.csv").exists()
    assert (tmp_path / "a" / "timeseries.csv").exists()


def test_bad_input_errors(tmp_path):
    write_dump(tmp_path / "d.txt", 0, {"x": [0.0], "y": [0.0], "z": [0.0]}, [[-1, 1]] * 3)
    with pytest.raises(InputError, match="gravity"):
        analyze(tmp_path / "d.txt", tmp_path / "o", rpm=10, drum_diameter_m=0.1, gravity="-z")
    with pytest.raises(InputError, match="rpm"):
        analyze(tmp_path / "d.txt", tmp_path / "o", rpm=0, drum_diameter_m=0.1)
    with pytest.raises(InputError, match="dump"):
        analyze(tmp_path / "missing*.txt", tmp_path / "o", rpm=10, drum_diameter_m=0.1)
    with pytest.raises(DumpError, match="lacks column"):
        analyze(tmp_path / "d.txt", tmp_path / "o", rpm=10, drum_diameter_m=0.1)
    (tmp_path / "empty.txt").write_text("")
    with pytest.raises(InputError, match="complete frame"):
        analyze(tmp_path / "empty.txt", tmp_path / "o", rpm=10, drum_diameter_m=0.1)


def test_cli_arguments_drive_analyze(tmp_path):
    p = add_analyze_arguments(argparse.ArgumentParser())
    args = p.parse_args(
        [
            str(TINY),
            "-o",
            str(tmp_path / "c"),
            "--rpm",
            "30",
            "--drum-diameter-m",
            "0.05",
            "--band-m",
            "all",
            "--allow-unsteady",
            "--no-plots",
        ]
    )
    assert (
        p.parse_args(
            join_signed_values(
                ["d", "-o", "o", "--rpm", "1", "--drum-diameter-m", "1", "--gravity", "-z", "--axis", "x"]
            )
        ).gravity
        == "-z"
    )
    s = analyze(args.dumps, args.output, **analysis_options(args))
    assert args.band_m is None and s["averaged"] and (tmp_path / "c" / "profile.csv").exists()
    assert not (tmp_path / "c" / "fig3_tvp.png").exists()


def test_clumps_are_analysed_as_bodies(tmp_path):
    """Two-sphere clumps (d_b/d_p = 0.5) in rigid rotation: one particle per body."""
    rng = np.random.default_rng(7)
    a1, a2 = A, A / 2
    m1, m2 = a1**3, a2**3
    base = rigid_bed_maker(rng, n=2500, noise=0.0)

    def make(k):
        f = base(k)
        nb = len(f["x"]) - 150  # the last 150 are single wall spheres
        u = rng.normal(size=(nb, 3))
        u /= np.linalg.norm(u, axis=1)[:, None]
        c = np.column_stack([f["x"][:nb], f["y"][:nb], f["z"][:nb]])
        p1 = c - (m2 / (m1 + m2)) * (a1 + a2) * u
        p2 = c + (m1 / (m1 + m2)) * (a1 + a2) * u
        pos = np.vstack([p1, p2, np.column_stack([f["x"][nb:], f["y"][nb:], f["z"][nb:]])])
        n = len(pos)
        mol = np.concatenate([np.arange(1, nb + 1)] * 2 + [np.zeros(150, dtype=int)])
        rad = np.concatenate([np.full(nb, a1), np.full(nb, a2), np.full(150, A)])
        return {
            "x": pos[:, 0],
            "y": pos[:, 1],
            "z": pos[:, 2],
            "vx": -OM * pos[:, 1],
            "vy": OM * pos[:, 0],
            "vz": np.zeros(n),
            "omegaz": np.full(n, OM),
            "radius": rad,
            "mol": mol,
        }

    # written directly: write_bed_dump has no mol column; no mass column either (∝ radius³)
    box = [[-R, R], [-R, R], [-0.015, 0.015]]
    for k in range(12):
        c = make(k)
        cols = {"id": np.arange(1, len(c["x"]) + 1), "mol": c["mol"]}
        cols.update({key: c[key] for key in ("x", "y", "z", "vx", "vy", "vz", "omegaz", "radius")})
        write_dump(
            tmp_path / "clumps.txt", k * 1000, cols, box, boundary=("ff", "ff", "pp"), append=k > 0, float_format="%.9g"
        )
    s = analyze(tmp_path / "clumps.txt", tmp_path / "out", rpm=RPM, drum_diameter_m=2 * R)
    ts = pd.read_csv(tmp_path / "out" / "timeseries.csv")
    assert (ts.n_particles == 2500 + 150).all()  # bodies, not spheres
    np.testing.assert_allclose(ts.omega_bed_radps, OM, rtol=1e-6)
    assert s["angle_of_repose_deg"] == pytest.approx(THETA, abs=0.7)
    P = pd.read_csv(tmp_path / "out" / "profile.csv")
    P = P[P["count"] > 10]
    np.testing.assert_allclose(P.v_t_mps, -OM * P.r_m, atol=OM * 0.25e-3 + 2e-5)
    np.testing.assert_allclose(P.spin_radps, OM, rtol=1e-6)
    assert s["mean_particle_diameter_m"] > 2 * A  # volume-equivalent body diameter
