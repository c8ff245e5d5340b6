"""The opt-in wall-force output (scene ``run.wall_forces``) from both engines, and its analysis.

* Off by default: every scene keeps its digest and its deck.
* A sphere on the turning smooth cylinder, closed forms exact for the Hookean model with
  Coulomb friction and no rolling resistance, on the real LIGGGHTS binary and the numpy engine:
  at rest at the bottom F_n = m g, F_t = 0; while the wall spins it up it slides,
  |F_t| = μ_w F_n (LIGGGHTS' law caps the spring at μ|F_n|, no dashpot while sliding) and
  F_n = m g cos φ; once it rolls, F_t = (2/7) m g sin φ (the tangential equation with the
  rolling constraint and I = 2/5 m a²) and the friction is far from the limit.
* A small bed: the wall torque balances the bed's weight torque in each engine, and the two
  engines agree on the mean wall F_n, the mobilised friction and the sliding fraction within
  their block errors; the wall layer along the arc (``wall_arc.csv``) adds up to the whole-arc means.
"""

import csv
import json
import math
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest
from proc import run

from liggghts_drum import scene as scene_mod
from liggghts_drum.analysis.base import DrumGeometry
from liggghts_drum.analysis.wallforce import (
    SLIDING_TOL,
    WALL_FORCE_COLUMNS,
    WallMechanics,
    decompose,
    mobilised_friction,
)
from liggghts_drum.deck import render as deck
from liggghts_drum.deck.initial import InitialState
from liggghts_drum.engine import runner
from liggghts_drum.frames import iter_frames
from liggghts_drum.liggghts.runner import LiggghtsEngine
from liggghts_drum.workflow import run_scene

DATA = Path(__file__).resolve().parents[1] / "data"
SCENES = Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes"


def test_off_by_default_keeps_digests_and_decks():
    for path in sorted(SCENES.glob("*.toml")):
        s = scene_mod.load(path)
        assert "wall_forces" not in s.canonical_json() and "wall_forces" not in scene_mod.dumps_toml(s)
    s = scene_mod.load(SCENES / "small.toml")  # the golden decks pin every deck byte (tests/unit/test_deck.py)
    assert "store_force" not in deck.render_deck(s)
    on = s.replace(**{"run.wall_forces": True})
    assert on.digest() != s.digest() and on.replace(**{"run.wall_forces": False}).digest() == s.digest()
    assert scene_mod.from_dict(tomllib.loads(scene_mod.dumps_toml(on))).digest() == on.digest()
    text = deck.render_deck(on)
    walls = [line for line in text.splitlines() if line.startswith("fix             drum ")]
    assert len(walls) == 2 and all(" store_force yes limitForce on" in w for w in walls)  # settle and rotate
    (dump,) = [line for line in text.splitlines() if line.startswith("dump            dmp ")]
    assert dump.endswith("radius mass " + " ".join(WALL_FORCE_COLUMNS))


def test_no_wall_force_columns_no_key():
    frames = iter_frames([str(DATA / "liggghts_tiny" / "dump.tiny.txt.gz")])
    wm = WallMechanics(DrumGeometry(rpm=30, diameter_m=0.05, band_m=None), mu_wall=0.7).run(frames)
    assert wm.has_forces is False and wm.summary() is None


def test_decomposition_signs():
    # at the bottom the inward radius is +y and the counter-clockwise tangent is +x
    f_n, f_t, rho = decompose(np.array([0.0, 1.0]), np.array([-1.0, 0.0]), np.array([0.3, -2.0]), np.array([2.0, 0.1]))
    np.testing.assert_allclose(f_n, [2.0, 2.0])
    np.testing.assert_allclose(f_t, [0.3, 0.1])
    np.testing.assert_allclose(mobilised_friction(f_n, f_t, np.array([0.4, 0.0]), 0.5), [0.5, 0.1])
    assert np.isnan(mobilised_friction(np.array([0.0]), np.array([1.0]), np.array([0.0]), 0.5)).all()


# --- one sphere on the turning cylinder --------------------------------------------------------

MU_W, RPM, D_DRUM, D_P = 0.1, 30.0, 0.06, 0.004


def _sphere_scene(engine: str):
    return scene_mod.from_dict(
        {
            "name": f"wall_force_sphere_{engine}",
            "drum": {
                "diameter_m": D_DRUM,
                "length_m": 0.012,
                "rpm": RPM,
                "wall": "primitive",
                "end_caps": "periodic",
                "mu_wall": MU_W,
            },
            "particles": {"count": 1, "diameter_m": D_P, "d_min_ratio": 1.0, "d_max_ratio": 1.0},
            "run": {"settle_s": 0.005, "revolutions": 0.03, "dump_interval_s": 0.001, "wall_forces": True},
            "engine": {"name": engine},
        }
    )


def _at_bottom(scene, folder: Path) -> None:
    """Replace the generated start by the sphere at rest at the bottom, pressed in by m g / k_n."""
    d = scene_mod.derive(scene)
    R, a = 0.5 * D_DRUM, 0.5 * D_P
    pos = np.array([[0.0, -(R - a + d.particle_mass_kg * scene.run.gravity_mps2 / d.kn_pair_npm), 0.0]])
    st = InitialState(
        centre_m=pos,
        scale=np.ones(1),
        axis=np.array([[1.0, 0.0, 0.0]]),
        sphere_pos_m=pos,
        sphere_diameter_m=np.array([D_P]),
        sphere_body=np.array([1]),
        lifter_pos_m=np.zeros((0, 3)),
        lifter_diameter_m=D_P,
        size_class=np.zeros(1, dtype=int),
    )
    deck.write_data_file(folder / deck.DATA, scene, st)
    deck.save_initial(folder / "initial.npz", st)


@pytest.mark.parametrize("engine", [pytest.param("liggghts", marks=pytest.mark.liggghts), "numpy"])
def test_single_sphere_closed_forms(engine, tmp_path):
    scene = _sphere_scene(engine)
    d = scene_mod.derive(scene)
    if engine == "liggghts":
        LiggghtsEngine().write_input(scene, tmp_path)
        _at_bottom(scene, tmp_path)
        run([shutil.which("liggghts"), "-in", deck.DECK, "-log", "log.liggghts"], cwd=tmp_path, timeout=120)
    else:
        _at_bottom(scene, tmp_path)
        runner.run(scene, tmp_path)
    m, g = d.particle_mass_kg, scene.run.gravity_mps2
    wR = RPM * 2 * math.pi / 60 * 0.5 * D_DRUM
    t_slip = wR / (3.5 * MU_W * g)  # contact point caught up with the wall (crosscheck.closed)
    geom = DrumGeometry(rpm=RPM, diameter_m=D_DRUM, band_m=None)
    frames = list(iter_frames(sorted(str(p) for p in (tmp_path / "dumps").glob("dump.*.txt"))))
    assert all(c in frames[0] for c in WALL_FORCE_COLUMNS)
    phase = {"rest": [], "sliding": [], "rolling": []}
    for fr in frames:
        t = (fr.step - d.settle_steps) * d.dt_s
        x, y = fr["x"][0], fr["y"][0]
        f_n, f_t, _ = decompose(fr["x"], fr["y"], fr[WALL_FORCE_COLUMNS[0]], fr[WALL_FORCE_COLUMNS[1]])
        f_n, f_t, phi = float(f_n[0]), float(f_t[0]), math.atan2(x, -y)
        ratio = float(mobilised_friction([f_n], [f_t], [fr[WALL_FORCE_COLUMNS[2]][0]], MU_W)[0])
        if t < 0:
            phase["rest"].append(fr)
            assert f_n / (m * g) == pytest.approx(1.0, abs=1e-4)
            assert abs(f_t) < 1e-5 * m * g
        elif 0 < t < 0.8 * t_slip:
            phase["sliding"].append(fr)
            assert ratio == pytest.approx(1.0, abs=1e-4) and f_t > 0  # the wall drags it along
            assert f_n / (m * g * math.cos(phi)) == pytest.approx(1.0, abs=5e-3)
        elif t > 1.5 * t_slip:
            phase["rolling"].append(fr)
            assert f_t / (m * g) == pytest.approx(2.0 / 7.0 * math.sin(phi), abs=2e-4)
            assert ratio < 0.5
    assert len(phase["rest"]) >= 3 and len(phase["sliding"]) >= 15 and len(phase["rolling"]) >= 15
    assert max(abs(math.atan2(f["x"][0], -f["y"][0])) for f in phase["rolling"]) > 0.03  # a real swing

    def mechanics(frs):
        return WallMechanics(geom, mu_wall=MU_W, n_blocks=3, g_mps2=g).run(frs).summary()

    slide, roll = mechanics(phase["sliding"]), mechanics(phase["rolling"])
    assert slide["sliding_fraction"] == 1.0 and roll["sliding_fraction"] == 0.0
    assert slide["mobilised_friction"] == pytest.approx(1.0, abs=1e-4)
    assert slide["f_t_over_weight"] == pytest.approx(MU_W, rel=5e-3)
    assert slide["n_contacts"] == 1.0 and slide["fraction_of_layer_in_contact"] == 1.0
    # rolling on the wall: the contact point moves with it (LIGGGHTS: the wall speed at the centre, V (R - a))
    assert abs(roll["contact_slip"]) < 0.02
    # the wall's torque about the axis, (rho + a) F_t: R F_t to the overlap
    assert slide["wall_torque_nm"] == pytest.approx(0.5 * D_DRUM * slide["f_t_n"], rel=1e-4)
    assert 1.0 - SLIDING_TOL > roll["mobilised_friction"]


# --- a small bed, both engines ------------------------------------------------------------------


def _bed_scene(engine: str):
    return scene_mod.from_dict(
        {
            "name": f"wall_force_bed_{engine}",
            "drum": {
                "diameter_m": 0.05,
                "length_m": 0.016,
                "rpm": 30.0,
                "wall": "primitive",
                "end_caps": "periodic",
                "mu_wall": 0.3,
            },
            "particles": {"count": 110, "diameter_m": 0.005},
            "contact": {"kn_npm": 500.0, "kt_npm": 250.0},
            "run": {"settle_s": 0.15, "revolutions": 0.6, "dump_interval_s": 0.01, "wall_forces": True},
            "engine": {"name": engine},
        }
    )


@pytest.mark.liggghts
@pytest.mark.slow
def test_bed_wall_mechanics_agree_between_engines(tmp_path):
    """~15 s LIGGGHTS and ~45 s numpy engine (110 spheres of 5 mm, 1.35 s of a 50 mm drum)."""
    mech = {}
    for engine in ("liggghts", "numpy"):
        run_scene(_bed_scene(engine), tmp_path / engine, progress=False)
        summary = json.loads((tmp_path / engine / "analysis" / "summary.json").read_text())
        assert summary["steady"], summary["steady_detection"]
        w = mech[engine] = summary["wall_mechanics"]
        assert w["n_frames"] == summary["n_frames"] and w["n_force_outside_rule"] == 0
        # steady state: the wall's friction torque carries the bed's weight torque (caps: none, periodic)
        err = math.hypot(w["wall_torque_nm_err"], w["bed_weight_torque_nm_err"]) / -w["bed_weight_torque_nm"]
        assert w["torque_balance"] == pytest.approx(1.0, abs=3 * err + 0.01)
        assert 0.0 < w["sliding_fraction"] < 1.0 and 0.5 < w["mobilised_friction"] <= 1.0 + SLIDING_TOL
        assert w["layer_torque_from_bed_nm_per_m"] < 0  # the bed above holds the layer back
        # the wall layer along the arc (wall_arc.csv) adds up to the whole-arc means
        arc = summary["wall_arc"]
        assert arc["has_forces"] and arc["n_frames"] == w["n_frames"]
        assert -90.0 < arc["arc_lower_deg"] < arc["arc_upper_deg"] < 180.0
        with open(tmp_path / engine / "analysis" / "wall_arc.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
        col = {k: np.array([float(r[k]) if r[k] else np.nan for r in rows]) for k in rows[0]}
        pressed = np.nan_to_num(col["pressed_per_frame"])
        assert pressed.sum() == pytest.approx(w["n_contacts"], rel=1e-6)
        mobilised = np.nansum(pressed * col["mobilised_friction"]) / pressed.sum()
        assert mobilised == pytest.approx(w["mobilised_friction"], rel=1e-6)
        assert (tmp_path / engine / "analysis" / "wall_arc.png").exists()
    lig, num = mech["liggghts"], mech["numpy"]
    for key in ("f_n_n", "mobilised_friction", "sliding_fraction", "f_t_over_weight"):
        sigma = math.hypot(lig[key + "_err"], num[key + "_err"])
        assert abs(lig[key] - num[key]) < 3 * sigma, (key, lig[key], num[key], sigma)
