"""Deck rendering: golden decks, strict templates, mesh geometry, initial state."""

import math
import os
from pathlib import Path

import jinja2
import numpy as np
import pytest
from scipy.spatial import cKDTree

from liggghts_drum.deck import initial, mesh, render
from liggghts_drum.errors import InputError
from liggghts_drum.scene import derive, from_dict, load

GOLDEN = Path(__file__).resolve().parent.parent / "data" / "golden"
SCENES = Path(__file__).resolve().parent.parent.parent / "reference" / "third2010" / "scenes"

VARIANTS = {
    "small": {},
    "small_mesh_lifters": {
        "drum.wall": "mesh",
        "drum.end_caps": "flat",
        "drum.length_m": 0.02,
        "lifters.enabled": True,
    },
    "small_clumps": {"particles.shape": "clump", "particles.count": 40, "particles.db_ratio": 0.5},
    "small_ccw_negative": {"drum.rpm": -10.0},
}


def _scene(name):
    base = load(SCENES / "small.toml")
    return base.replace(name=name, **VARIANTS[name]) if VARIANTS[name] else base


@pytest.mark.parametrize("name", list(VARIANTS))
def test_golden_deck(name):
    """The rendered deck is byte-identical to the committed one (set REGEN_GOLDEN=1 to update)."""
    deck = render.render_deck(_scene(name))
    golden = GOLDEN / f"{name}.in"
    if os.environ.get("REGEN_GOLDEN"):
        golden.write_text(deck)
    assert deck == golden.read_text()


def test_deck_is_a_pure_function():
    s = _scene("small_clumps")
    assert render.render_deck(s) == render.render_deck(s)


def test_strict_undefined():
    env = render._env()
    with pytest.raises(jinja2.UndefinedError):
        env.from_string("{{ not_there }}").render()


def test_contact_tables_follow_the_paper():
    s = load(SCENES / "f26_mu0.7_lifters.toml")
    d = derive(s)
    t = render.contact_tables(s, d)
    mu = np.array(t["friction"].split(), dtype=float).reshape(4, 4)
    assert mu[0, 0] == 0.7 and mu[0, 1] == d.mu_wall and mu[0, 3] == d.mu_wall
    assert mu[0, 2] == 0.0  # end caps frictionless
    kn = np.array(t["kn"].split(), dtype=float).reshape(4, 4)
    assert np.all(kn == 1000.0)  # k_n/2 for every pair, walls have the particles' stiffness
    gn = np.array(t["gamman"].split(), dtype=float).reshape(4, 4)
    # gamma * m_eff = 2 eta sqrt(m_eff k): grain-grain m_eff = m/2, grain-wall m_eff = m.
    m = d.particle_mass_kg
    assert gn[0, 0] * m / 2 == pytest.approx(2 * 0.22 * math.sqrt(m / 2 * 1000.0))
    assert gn[0, 1] * m == pytest.approx(2 * 0.22 * math.sqrt(m * 1000.0))
    assert np.allclose(gn, gn.T)


def test_primitive_shear_value():
    # Angular velocity evaluated at the particle centre: omega R / (R - a).
    ctx = render.context(load(SCENES / "base.toml"))
    assert float(ctx["primitive_shear"]) == pytest.approx(math.pi / 3 * 0.05 / (0.05 - 0.0015))


def test_stl_mesh(tmp_path):
    tris = mesh.cylinder_triangles(0.05, 0.152, 60, n_axial=3)
    assert tris.shape == (2 * 60 * 3, 3, 3)
    path = mesh.write_ascii_stl(tmp_path / "d.stl", tris)
    text = path.read_text()
    assert text.count("facet normal") == 360
    normals = np.array([ln.split()[2:] for ln in text.splitlines() if "facet normal" in ln], dtype=float)
    centres = tris.mean(axis=1)
    radial = centres[:, :2] / np.linalg.norm(centres[:, :2], axis=1, keepdims=True)
    assert np.all(np.einsum("ij,ij->i", normals[:, :2], radial) < -0.99)  # inward
    # Cross-section area equals the circle's.
    xy = tris[:: 2 * 3, 0, :2] if False else tris[:120:2, 0, :2]
    ang = np.arctan2(xy[:, 1], xy[:, 0])
    order = np.argsort(ang)
    poly = xy[order]
    area = 0.5 * abs(np.dot(poly[:, 0], np.roll(poly[:, 1], -1)) - np.dot(poly[:, 1], np.roll(poly[:, 0], -1)))
    assert area == pytest.approx(math.pi * 0.05**2, rel=1e-9)
    assert np.all(np.abs(tris[:, :, 2]) <= 0.076 + 1e-12)


def test_mesh_rows_keep_triangles_above_curvature():
    rows = render.mesh_axial_segments(0.05, 0.152, 72, 6.0)
    w = 2 * 0.05 * 1.0 * math.sin(math.pi / 72)
    assert math.degrees(math.atan(w / (0.152 / rows))) > 6.0
    assert rows >= 4  # measured: 4 rows were needed at curvature 6 (docs/liggghts-3.8-notes.md)


@pytest.mark.parametrize("scene_file", ["base.toml", "base_lifters.toml", "clumps_mu0.7.toml", "small.toml"])
def test_initial_state_is_sound(scene_file):
    s = load(SCENES / scene_file)
    d = derive(s)
    st = initial.generate(s)
    assert st.n_bodies == d.n_particles
    p, r = st.sphere_pos_m, 0.5 * st.sphere_diameter_m
    pairs = cKDTree(p).query_pairs(2.5 * r.max(), output_type="ndarray")
    other = st.sphere_body[pairs[:, 0]] != st.sphere_body[pairs[:, 1]]
    gap = np.linalg.norm(p[pairs[:, 0]] - p[pairs[:, 1]], axis=1) - r[pairs[:, 0]] - r[pairs[:, 1]]
    assert gap[other].min() > 0  # no overlaps between bodies
    assert np.all(np.hypot(p[:, 0], p[:, 1]) + r < 0.5 * s.drum.diameter_m)
    assert np.all(np.abs(p[:, 2]) + r <= 0.5 * s.drum.length_m + 1e-12)
    if s.particles.shape == "clump":
        assert np.allclose(gap[~other], 0, atol=1e-12)  # the two spheres touch
    # Deterministic for a seed.
    again = initial.generate(s)
    assert np.array_equal(again.sphere_pos_m, st.sphere_pos_m)


def test_too_many_particles_is_an_input_error():
    with pytest.raises(InputError) as err:
        initial.generate(from_dict({"particles": {"count": 60000}}))
    assert err.value.key == "particles.count" and "fit" in err.value.allowed


def test_lifters_follow_the_paper():
    s = load(SCENES / "f26_mu0.7_lifters.toml")
    pos = initial.lifter_positions(s)
    d = derive(s)
    assert len(pos) == d.n_lifter_lines * d.n_lifter_per_line
    assert np.allclose(np.hypot(pos[:, 0], pos[:, 1]), 0.05)  # centres at D/2: half protrudes
    # Neighbouring lines 2 pi R / 21 = 14.96 mm apart, i.e. 5 d_p to within a quantisation of the circle.
    assert 2 * math.pi * 0.05 / d.n_lifter_lines / 0.003 == pytest.approx(5.0, abs=0.05)


def test_clump_sizes_are_eq4_classes():
    s = load(SCENES / "clumps_mu0.7.toml")
    st = initial.generate(s)
    edges, reps = initial.size_classes(0.95, 1.05)
    assert set(np.unique(st.scale)) <= set(reps)
    counts = np.bincount(st.size_class, minlength=len(reps)) / st.n_bodies
    from liggghts_drum import physics

    expected = np.diff(physics.size_distribution_cdf(edges, 0.95, 1.05))
    assert np.allclose(counts, expected, atol=0.015)
