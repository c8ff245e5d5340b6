"""The wall layer along the arc (analysis/wall_arc.py) on synthetic frames with closed-form answers.

A ring of grains on the wall (ρ = R − a) at known angles from the bottom, in rigid rotation, pressed
by known wall forces: every bin's count, velocity ratio ((R − a)/R, slip 0), spin (Ω) and friction
are exact. Turning the ring by a known angle shifts the bins and the arc's ends by that angle; the
same bed turning clockwise (mirrored) gives the same answer; grains off the wall are not counted.
Then through ``analyze``: ``wall_arc.csv``, ``summary["wall_arc"]`` and the figure.
"""

import csv
import json
import math

import numpy as np
import pytest

from liggghts_drum.analysis.base import DrumGeometry
from liggghts_drum.analysis.synthetic import rigid_fields, segment_bed, write_bed_dump
from liggghts_drum.analysis.wall_arc import WALL_ARC_COLUMNS, WallArc, arc_ends
from liggghts_drum.analysis.wallforce import WALL_FORCE_COLUMNS
from liggghts_drum.errors import InputError
from liggghts_drum.frames import Frame
from liggghts_drum.workflow import analyze_dumps

R, A, RPM, MU = 0.05, 0.0015, 10.0, 0.5
OM = RPM * 2 * math.pi / 60
MASS = 2500 * 4 / 3 * math.pi * A**3
#: Grains per bin centre, the arc from -40° to 80° (bins of 5°): 2 grains at each centre.
CENTRES = np.arange(-37.5, 80.0, 5.0)
PER_BIN = 2
#: Bins whose grains the wall drags at the Coulomb limit; the others at half of it.
LIMIT_FROM_DEG = 60.0


def _ring(turn_deg=0.0, mirror=False, off_wall=True):
    """One frame: the ring in rigid rotation at +Ω (canonical), pressed by F_n = m g, F_t = μ F_n/2 (μ F_n
    from LIMIT_FROM_DEG on); with ``mirror``, the same bed seen in dump coordinates of a drum at −rpm."""
    phi = np.radians(np.repeat(CENTRES + turn_deg, PER_BIN))
    x, y = (R - A) * np.sin(phi), -(R - A) * np.cos(phi)  # phi from the bottom toward +x
    n = len(x)
    f_n = np.full(n, MASS * 9.81)
    f_t = np.where(np.degrees(phi) - turn_deg >= LIMIT_FROM_DEG, MU, 0.5 * MU) * f_n
    rho = np.hypot(x, y)
    # inward radius and counter-clockwise tangent
    fx, fy = -f_n * x / rho - f_t * y / rho, -f_n * y / rho + f_t * x / rho
    cols = {"x": x, "y": y, "vx": -OM * y, "vy": OM * x, "omegaz": np.full(n, OM), "fx": fx, "fy": fy}
    if off_wall:  # two grains a diameter off the wall, moving fast: not in the layer
        for k, v in (("x", (0.0, 0.01)), ("y", (-(R - 3 * A), -(R - 3 * A))), ("vx", (9.0, 9.0)), ("vy", (0, 0))):
            cols[k] = np.append(cols[k], v)
        for k in ("omegaz", "fx", "fy"):
            cols[k] = np.append(cols[k], (50.0, 0.0))
    n = len(cols["x"])
    if mirror:  # x -> -x: positions, velocities and forces flip in x, the axial spin flips sign
        for k in ("x", "vx", "fx"):
            cols[k] = -cols[k]
        cols["omegaz"] = -cols["omegaz"]
    columns = {
        "id": np.arange(1, n + 1),
        "type": np.ones(n, dtype=np.int64),
        "x": cols["x"],
        "y": cols["y"],
        "z": np.zeros(n),
        "vx": cols["vx"],
        "vy": cols["vy"],
        "vz": np.zeros(n),
        "omegaz": cols["omegaz"],
        "radius": np.full(n, A),
        "mass": np.full(n, MASS),
        WALL_FORCE_COLUMNS[0]: cols["fx"],
        WALL_FORCE_COLUMNS[1]: cols["fy"],
        WALL_FORCE_COLUMNS[2]: np.zeros(n),
    }
    box = np.array([[-R, R], [-R, R], [-0.005, 0.005]])
    return Frame(step=0, box=box, boundary=("ff", "ff", "pp"), columns=columns)


def _arc(frames, rpm=RPM):
    geom = DrumGeometry(rpm=rpm, diameter_m=2 * R, band_m=None)
    frames = list(frames)
    for i, fr in enumerate(frames):
        fr.step = 100 * i
    return WallArc(geom, n_blocks=4, mu_wall=MU).run(frames).results


def test_rigid_ring_gives_exact_counts_ratio_spin_and_friction():
    res = _arc(_ring() for _ in range(8))
    on = np.isin(res.phi_deg, CENTRES)
    assert on.sum() == len(CENTRES) == 24
    np.testing.assert_array_equal(res.contacts_per_frame[on], PER_BIN)
    np.testing.assert_array_equal(res.contacts_per_frame[~on], 0.0)
    np.testing.assert_array_equal(res.pressed_per_frame[on], PER_BIN)
    np.testing.assert_allclose(res.velocity_ratio[on], (R - A) / R, rtol=1e-12)
    np.testing.assert_allclose(res.velocity_ratio_rigid[on], (R - A) / R, rtol=1e-12)
    np.testing.assert_allclose(res.slip[on], 0.0, atol=1e-12)
    np.testing.assert_allclose(res.spin_over_omega[on], 1.0, rtol=1e-12)
    np.testing.assert_allclose(res.contact_slip[on], 0.0, atol=1e-12)  # v_phi + a Ω = Ω R
    np.testing.assert_allclose(res.f_n_over_weight[on], 1.0, rtol=1e-12)
    limit = res.phi_deg >= LIMIT_FROM_DEG
    np.testing.assert_allclose(res.mobilised_friction[on & ~limit], 0.5, rtol=1e-12)
    np.testing.assert_allclose(res.mobilised_friction[on & limit], 1.0, rtol=1e-12)
    np.testing.assert_array_equal(res.sliding_fraction[on], np.where(limit[on], 1.0, 0.0))
    np.testing.assert_allclose(res.f_t_over_f_n[on], np.where(limit[on], MU, 0.5 * MU), rtol=1e-12)
    # the same numbers in every frame: no scatter between blocks
    np.testing.assert_allclose(res.contacts_per_frame_err[on], 0.0, atol=1e-12)
    np.testing.assert_allclose(res.slip_err[on], 0.0, atol=1e-12)
    assert np.isnan(res.velocity_ratio[~on]).all() and res.n_frames == 8 and res.n_blocks == 4
    # a flat plateau falls to nothing half a bin past the outer centres: the ends are the ring's
    assert (res.arc_lower_deg, res.arc_upper_deg) == pytest.approx((-40.0, 80.0), abs=1e-9)
    assert res.has_forces and res.n_samples == 8 * 24 * PER_BIN


def test_a_turned_ring_shifts_the_bins_and_the_ends():
    base = _arc(_ring() for _ in range(4))
    turned = _arc(_ring(turn_deg=20.0) for _ in range(4))
    np.testing.assert_array_equal(turned.contacts_per_frame, np.roll(base.contacts_per_frame, 4))
    np.testing.assert_allclose(turned.mobilised_friction, np.roll(base.mobilised_friction, 4), rtol=1e-12)
    assert turned.arc_lower_deg == pytest.approx(base.arc_lower_deg + 20.0, abs=1e-9)
    assert turned.arc_upper_deg == pytest.approx(base.arc_upper_deg + 20.0, abs=1e-9)


def test_a_drum_turning_clockwise_is_mirrored_to_the_rising_side():
    ccw = _arc(_ring() for _ in range(4))
    cw = _arc((_ring(mirror=True) for _ in range(4)), rpm=-RPM)
    for key in ("contacts_per_frame", "velocity_ratio", "spin_over_omega", "mobilised_friction", "f_t_over_f_n"):
        np.testing.assert_allclose(cw[key], ccw[key], rtol=1e-12, equal_nan=True, err_msg=key)
    # read as counter-clockwise, the mirrored bed is on the other side: the wrong answer
    wrong = _arc((_ring(mirror=True) for _ in range(4)), rpm=RPM)
    assert wrong.arc_upper_deg == pytest.approx(40.0, abs=1e-9)


def test_the_steady_cut_and_the_arc_ends_rule():
    arc = WallArc(DrumGeometry(rpm=RPM, diameter_m=2 * R, band_m=None), n_blocks=2, mu_wall=MU)
    frames = [_ring(turn_deg=90.0) for _ in range(3)] + [_ring() for _ in range(4)]
    for i, fr in enumerate(frames):
        fr.step = i
    arc.run(frames)
    assert arc.results.n_frames == 7
    arc.conclude(3)  # the frames after a start-up cut only
    assert arc.results.n_frames == 4 and arc.results.arc_upper_deg == pytest.approx(80.0)
    phi = np.arange(-177.5, 180.0, 5.0)
    # a ramp at the upper end: the level (half the plateau) is crossed between centres
    c = np.where((phi > -30) & (phi < 30), 10.0, 0.0)
    c[phi == 32.5] = 6.0
    assert arc_ends(phi, c) == pytest.approx((-30.0, 32.5 + 5.0 * (6 - 5) / 6))
    assert all(math.isnan(v) for v in arc_ends(phi, np.zeros_like(phi)) + arc_ends(phi, np.ones_like(phi)))
    with pytest.raises(InputError, match="bin_deg"):
        WallArc(DrumGeometry(rpm=RPM, diameter_m=2 * R), bin_deg=7.0)


def test_analyze_writes_the_arc_table_summary_and_figure(tmp_path):
    """A bed in rigid rotation with a wall layer that slips (0.6 ωR, spin 5Ω) over θ ± (ε − a bit)."""
    rng = np.random.default_rng(2)
    theta, r_s = 25.0, 0.0075
    half = math.degrees(math.acos((r_s + 2 * A) / (R - A)))

    def make(k):
        b = segment_bed(3000, rng, theta_deg=theta, r_s_m=r_s)
        b.update(rigid_fields(b, OM))
        phi = np.radians(rng.uniform(theta - half, theta + half, 200))  # from the bottom
        w = {"x": (R - A) * np.sin(phi), "y": -(R - A) * np.cos(phi), "z": rng.uniform(-0.015, 0.015, 200)}
        w.update(radius=np.full(200, A), vx=0.6 * OM * R * np.cos(phi), vy=0.6 * OM * R * np.sin(phi))
        w.update(vz=np.zeros(200), omegaz=np.full(200, 5 * OM))
        return {key: np.concatenate([b[key], w[key]]) for key in w}

    write_bed_dump(tmp_path / "d.txt", 12, make)
    s = analyze_dumps(tmp_path / "d.txt", tmp_path / "out", rpm=RPM, drum_diameter_m=2 * R)  # with figures
    W = s["wall_arc"]
    assert W["n_frames"] == s["n_frames"] == 12 and not W["has_forces"] and W["bin_deg"] == 5.0
    assert len(W["phi_edges_deg"]) == 73 and W["phi_edges_deg"][0] == -180.0
    assert W["arc_lower_deg"] == pytest.approx(theta - half, abs=2.5)
    assert W["arc_upper_deg"] == pytest.approx(theta + half, abs=2.5)
    assert W["theta_plus_eps_deg"] == pytest.approx(s["angle_of_repose_deg"] + s["segment_half_angle_deg"])
    slip = 1 - 0.6 / ((R - A) / R)
    assert W["slip_max"]["slip"] == pytest.approx(slip, rel=1e-6)
    assert W["slip_max"]["spin_over_omega"] == pytest.approx(5.0, rel=1e-6)  # dumps: 8 digits
    ((lo, hi),) = W["slip_above_threshold_deg"]  # one span, the whole arc
    assert W["slip_above_threshold_fraction_of_arc"] == 1.0 and lo < theta - half + 5 and hi > theta + half - 5
    with open(tmp_path / "out" / "wall_arc.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == WALL_ARC_COLUMNS and len(rows) == 72
    full = [r for r in rows if r["contacts_per_frame"] and float(r["contacts_per_frame"]) > 5]
    assert full and all(float(r["slip"]) == pytest.approx(slip, rel=1e-6) for r in full)
    assert all(r["mobilised_friction"] == "" for r in rows)  # no wall forces in these dumps
    saved = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert "wall_arc.png" in saved["figures"] and (tmp_path / "out" / "wall_arc.svg").exists()
