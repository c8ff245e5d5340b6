"""Physics of the numpy engine against closed forms (restitution, contact time, Coulomb sliding
and the 5/7 rolling law, torque-free symmetric top, energy conservation) and its building blocks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from liggghts_drum import physics
from liggghts_drum.engine import Bodies, Model, Simulation, State, clumps, contacts, walls
from liggghts_drum.engine.neighbours import NeighbourList, remap

RHO, D, KN, KT = 2500.0, 0.003, 1000.0, 500.0
M = RHO * math.pi / 6 * D**3
LAWS_INTEGRATORS = [(law, integ) for law in ("paper", "liggghts") for integ in ("verlet", "ab3")]


def make_model(m_eff: float, eta_n=0.22, eta_t=0.2, mu=0.5, dt_fraction=1 / 30, **kw) -> Model:
    """A model whose LIGGGHTS gammas are exact for effective mass ``m_eff``."""
    t_col = physics.collision_time(KN, m_eff, eta_n)
    base = dict(
        dt=dt_fraction * t_col,
        kn=KN,
        kt=KT,
        eta_n=eta_n,
        eta_t=eta_t,
        mu_p=mu,
        mu_wall=mu,
        gamman_pp=physics.gamma_per_mass(eta_n, m_eff, KN),
        gammat_pp=physics.gamma_per_mass(eta_t, m_eff, KT),
        gamman_pw=physics.gamma_per_mass(eta_n, m_eff, KN),
        gammat_pw=physics.gamma_per_mass(eta_t, m_eff, KT),
        gravity=(0.0, 0.0, 0.0),
        wall="none",
        end_caps="none",
        skin=0.5 * D,
    )
    base.update(kw)
    return Model(**base)


def spheres(x, v, d=D, model=None, omega=None):
    x = np.asarray(x, float)
    b = Bodies.spheres(np.full(len(x), d) if np.ndim(d) == 0 else d, RHO)
    ang = np.zeros_like(x) if omega is None else b.inertia * np.asarray(omega, float)
    return Simulation(model, b, State(0, x.copy(), np.asarray(v, float).copy(), ang, None))


def collide(model: Model, d=(D, D), v0=0.1):
    """Head-on collision along x; returns (restitution, contact duration)."""
    r = 0.5 * (d[0] + d[1])
    sim = spheres(
        [[-0.5 * r - 1e-5, 0, 0], [0.5 * r + 1e-5, 0, 0]], [[v0, 0, 0], [-v0, 0, 0]], d=np.asarray(d), model=model
    )
    overlapping = []
    for _ in range(4000):
        sim.advance(1)
        gap = sim.state.x[1, 0] - sim.state.x[0, 0] - r
        overlapping.append(gap < 0.0)
        if gap > 1e-5 and any(overlapping):
            break
    steps = np.flatnonzero(overlapping)
    v = sim.state.v[:, 0]
    return (v[1] - v[0]) / (2 * v0), (steps[-1] - steps[0] + 1) * model.dt, model.dt


@pytest.mark.parametrize("law,integrator", LAWS_INTEGRATORS)
@pytest.mark.parametrize("limit_force", [False, True])
@pytest.mark.parametrize("dt_fraction,tol", [(1 / 30, 0.03), (1 / 120, 0.008)])
def test_head_on_restitution_and_contact_time(law, integrator, limit_force, dt_fraction, tol):
    """e and t_col against the closed forms; without ``limit_force`` e = exp(-pi eta / sqrt(1 - eta^2)).

    Measured errors in e (docs/numpy-engine.md): Verlet +2.4 % at dt = t_col/30 and +0.6 % at
    t_col/120 (first order: its dashpot sees half-step velocities), AB3 -0.15 % and 0.00 %;
    with the force cap 1.9-2.3 % and 0.4-0.6 %.
    """
    m_eff = 0.5 * M
    model = make_model(m_eff, law=law, integrator=integrator, limit_force=limit_force, dt_fraction=dt_fraction)
    e, t_col, dt = collide(model)
    w0 = math.sqrt(KN / m_eff)
    if limit_force:
        e_ref, t_ref = physics.no_attraction_contact(0.22)
        t_ref /= w0
    else:
        e_ref, t_ref = physics.restitution(0.22), physics.collision_time(KN, m_eff, 0.22)
    # The overlap is sampled once per step, at each end of the contact: two steps of slack.
    assert abs(t_col - t_ref) <= 2.0 * dt
    assert e == pytest.approx(e_ref, rel=tol)


def test_liggghts_damping_ratio_follows_the_pair_mass():
    """LIGGGHTS' gamma is per unit mass for the nominal pair: a lighter pair is damped less."""
    m_nom = 0.5 * M
    d_small = 0.9 * D
    m_small = 0.5 * RHO * math.pi / 6 * d_small**3
    for law, eta_eff in (("paper", 0.22), ("liggghts", 0.22 * math.sqrt(m_small / m_nom))):
        # dt from the small pair's own collision time; gammas for the nominal pair, as in a deck.
        nominal = make_model(m_nom)
        model = make_model(
            m_small,
            law=law,
            integrator="ab3",
            limit_force=False,
            dt_fraction=1 / 60,
            gamman_pp=nominal.gamman_pp,
            gammat_pp=nominal.gammat_pp,
        )
        e, _, _ = collide(model, d=(d_small, d_small))
        assert e == pytest.approx(physics.restitution(eta_eff), rel=0.01), law


def plane_sim(law, integrator, mu=0.3, v0=0.2, omega0=0.0):
    """A sphere resting on facet 0 of a big 12-gon, gravity into the facet, launched along it."""
    model = make_model(
        M, mu=mu, law=law, integrator=integrator, wall="mesh", facets=12, drum_radius=1.0, gravity=(0.0, 0.0, 0.0)
    )
    apothem, _ = walls.polygon(model.vertex_radius, 12)
    u = np.array([math.cos(math.pi / 12), math.sin(math.pi / 12), 0.0])  # outward facet normal
    t = np.array([-u[1], u[0], 0.0])  # along the facet
    g = 9.81
    x0 = (apothem - 0.5 * D + M * g / KN) * u
    sim = spheres([x0], [v0 * t], model=model.replace(gravity=tuple(g * u)), omega=[np.cross(u, t) * omega0])
    return sim, t, u, g


@pytest.mark.parametrize("law,integrator", LAWS_INTEGRATORS)
def test_sliding_then_rolling_on_a_plane(law, integrator):
    """Slides at deceleration mu g until v = 5/7 v0 at t = 2 v0 / (7 mu g), then rolls with omega R = v."""
    mu, v0 = 0.3, 0.2
    sim, t, u, g = plane_sim(law, integrator, mu, v0)
    t_slip = 2 * v0 / (7 * mu * g)
    n_steps = int(1.6 * t_slip / sim.model.dt)
    times, vel = [], []
    for k in range(n_steps):
        sim.advance(1)
        times.append((k + 1) * sim.model.dt)
        vel.append(sim.state.v[0] @ t)
    times, vel = np.array(times), np.array(vel)
    sel = (times > 0.2 * t_slip) & (times < 0.8 * t_slip)
    decel = -np.polyfit(times[sel], vel[sel], 1)[0]
    assert decel == pytest.approx(mu * g, rel=0.01)
    assert vel[-1] == pytest.approx(5 / 7 * v0, rel=0.005)
    spin = sim.omega()[0] @ np.cross(u, t)
    assert -spin * 0.5 * D == pytest.approx(vel[-1], rel=0.005)  # rolling: contact point at rest
    # Sticking leaves at most spring-scale wiggles: no further deceleration.
    late = times > 1.3 * t_slip
    assert np.ptp(vel[late]) < 1e-3 * v0


def test_static_friction_holds_below_the_coulomb_limit():
    """A sphere launched in pure rolling keeps its speed: friction does no work without slip."""
    v0, g = 0.1, 9.81
    sim, t, u, g = plane_sim("paper", "verlet", 0.3, v0, omega0=-v0 / (0.5 * D - 0.5 * M * g / KN))
    sim.advance(1000)
    assert sim.state.v[0] @ t == pytest.approx(v0, rel=1e-3)


def free_clump(integrator, n_turns=3.0):
    d_p, d_b = D, 0.5 * D
    props = clumps.clump_bodies(d_p, d_b, RHO, np.array([1.0]))
    b = Bodies(
        props["mass"],
        props["inertia"],
        np.array([0, 0]),
        np.array([0.5 * d_p, 0.5 * d_b]),
        RHO * physics.sphere_volume(np.array([d_p, d_b])),
        props["offsets"],
        True,
    )
    q = clumps.quat_from_axis(np.array([[0.6, 0.0, 0.8]]))
    i_a, i_t = props["inertia"][0, 0], props["inertia"][0, 1]
    angmom = np.array([[0.0, 0.0, 1.0]]) * i_t * 50.0  # not along the axis
    model = make_model(M, integrator=integrator)
    return Simulation(model, b, State(0, np.zeros((1, 3)), np.zeros((1, 3)), angmom, q)), i_a, i_t


@pytest.mark.parametrize("integrator", ["verlet", "ab3"])
def test_free_clump_precesses_as_a_symmetric_top(integrator):
    sim, i_a, i_t = free_clump(integrator)
    L = sim.state.angmom[0].copy()
    lhat = L / np.linalg.norm(L)
    rate = np.linalg.norm(L) / i_t  # precession of the axis about L
    steps = int(round(2.0 * 2 * math.pi / rate / sim.model.dt / 7.3)) * 7  # ~2/7.3 of a turn... any angle
    e0 = clumps.quat_to_matrix(sim.state.q)[0][:, 0]
    ke0 = sim.kinetic_energy()
    sim.advance(steps)
    e1 = clumps.quat_to_matrix(sim.state.q)[0][:, 0]
    np.testing.assert_allclose(sim.state.angmom[0], L, rtol=1e-12)
    assert sim.kinetic_energy() == pytest.approx(ke0, rel=1e-6)
    assert e1 @ lhat == pytest.approx(e0 @ lhat, abs=1e-6)  # constant cone angle
    # Precession angle of the axis about L against rate * t.
    p0, p1 = e0 - (e0 @ lhat) * lhat, e1 - (e1 @ lhat) * lhat
    angle = math.atan2(np.cross(p0, p1) @ lhat, p0 @ p1)
    expected = math.remainder(rate * steps * sim.model.dt, 2 * math.pi)
    assert angle == pytest.approx(expected, abs=1e-4)


def test_clump_collision_conserves_momentum_and_angular_momentum():
    """Two clumps hit off-centre with friction: torques from r x F keep the total L exact."""
    props = clumps.clump_bodies(D, 0.5 * D, RHO, np.array([1.0, 1.0]))
    b = Bodies(
        props["mass"],
        props["inertia"],
        np.array([0, 0, 1, 1]),
        np.array([0.5 * D, 0.25 * D] * 2),
        RHO * physics.sphere_volume(np.array([D, 0.5 * D] * 2)),
        props["offsets"],
        True,
    )
    q = clumps.quat_from_axis(np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
    x = np.array([[-0.0016, 0.0, 0.0], [0.0016, 0.0011, 0.0]])
    v = np.array([[0.2, 0.0, 0.0], [-0.2, 0.0, 0.0]])
    sim = Simulation(make_model(0.5 * M, mu=0.5), b, State(0, x, v, np.zeros((2, 3)), q))

    def totals():
        st = sim.state
        p = (b.mass[:, None] * st.v).sum(0)
        return p, (np.cross(st.x, b.mass[:, None] * st.v) + st.angmom).sum(0)

    p0, l0 = totals()
    sim.advance(600)
    p1, l1 = totals()
    assert np.abs(sim.state.angmom).max() > 1e-12  # the clumps were set spinning
    np.testing.assert_allclose(p1, p0, atol=1e-15)
    np.testing.assert_allclose(l1, l0, atol=1e-18)


@pytest.mark.parametrize("integrator,tol", [("verlet", 5e-4), ("ab3", 5e-3)])
def test_energy_conserved_without_damping_or_friction(integrator, tol):
    """20 spheres dropped in a drum with flat caps: E = KE + m g h + kn δ²/2 stays put.

    Measured over 6000 steps (dt = t_col/30): Verlet |ΔE| <= 1.9e-4 M g D (bounded, symplectic),
    AB3 2.2e-3 M g D (AB3 is slightly dissipative on the imaginary axis, and each contact's onset
    is a force discontinuity a multistep method smears).
    """
    rng = np.random.default_rng(3)
    model = make_model(
        0.5 * M,
        eta_n=0.0,
        eta_t=0.0,
        mu=0.0,
        integrator=integrator,
        wall="primitive",
        drum_radius=0.012,
        end_caps="flat",
        length=0.009,
        gravity=(0.0, -9.81, 0.0),
    )
    xy = rng.uniform(-0.006, 0.006, size=(60, 2))
    x = np.column_stack([xy, rng.uniform(-0.002, 0.002, 60)])
    keep = [0]
    for k in range(1, 60):
        if np.linalg.norm(x[keep] - x[k], axis=1).min() > 1.1 * D:
            keep.append(k)
    x = x[keep[:20]]
    sim = spheres(x, rng.normal(0, 0.05, size=x.shape), model=model)
    e0 = sim.kinetic_energy() + sim.potential_energy()
    scale = sim.bodies.mass.sum() * 9.81 * 0.024  # m g D
    drift = []
    for _ in range(20):
        sim.advance(300)
        drift.append(sim.kinetic_energy() + sim.potential_energy() - e0)
    assert sim.kinetic_energy() > 0.01 * scale  # still bouncing: no hidden damping
    print(integrator, "max |dE| / (M g D) =", np.abs(drift).max() / scale)
    assert np.abs(drift).max() / scale < tol


# --- building blocks -----------------------------------------------------------------------------


def test_history_is_rotated_by_paper_law_and_projected_by_liggghts():
    n = np.array([[0.0, 0.0, 1.0]]).T  # one contact, component-first (3, K)
    tilt = 0.3
    xi = np.array([[math.cos(tilt) * 1e-5, 0.0, math.sin(tilt) * 1e-5]]).T  # from a tilted old plane
    zero = np.zeros((3, 1))
    args = dict(
        delta=np.array([1e-4]),
        n=n,
        v_rel=zero,
        xi=xi,
        kn=KN,
        kt=KT,
        mu=np.array([1.0]),
        cn=np.zeros(1),
        ct=np.zeros(1),
        dt=1e-5,
    )
    _, _, xp = contacts.contact_forces("paper", **args)
    _, _, xl = contacts.contact_forces("liggghts", **args)
    assert np.linalg.norm(xp) == pytest.approx(1e-5)
    assert np.linalg.norm(xl) == pytest.approx(1e-5 * math.cos(tilt))
    assert abs(xp[2, 0]) < 1e-20 and abs(xl[2, 0]) < 1e-20


def test_coulomb_cap_differs_between_laws():
    """Paper: |Ft| <= mu kn δ for spring + dashpot. LIGGGHTS: only the spring is compared, with mu |Fn|."""
    n = np.array([[0.0, 0.0, 1.0]]).T
    delta, mu, cn, ct = 1e-4, 0.5, 0.01, 0.05
    vrel = np.array([[-0.2, 0.0, -0.1]]).T  # approaching: the normal dashpot adds to Fn
    xi = np.array([[-0.9e-4, 0.0, 0.0]]).T  # spring alone (0.045 N) below the cap (0.05 N)
    args = dict(
        delta=np.array([delta]),
        n=n,
        v_rel=vrel,
        xi=xi,
        kn=KN,
        kt=KT,
        mu=np.array([mu]),
        cn=np.array([cn]),
        ct=np.array([ct]),
        dt=0.0,
    )
    fp, ftp, _ = contacts.contact_forces("paper", **args)
    fl, ftl, _ = contacts.contact_forces("liggghts", **args)
    assert np.linalg.norm(ftp) == pytest.approx(mu * KN * delta)
    fn_l = KN * delta + cn * 0.1
    assert fl[2, 0] == pytest.approx(fn_l)
    # LIGGGHTS: spring 0.045 < mu |Fn| = 0.0505, so the dashpot is added on top, past the cap.
    assert np.linalg.norm(ftl) == pytest.approx(KT * 0.9e-4 + ct * 0.2)
    assert np.linalg.norm(ftl) > mu * abs(fl[2, 0])


def test_neighbour_list_keeps_history_and_sees_periodic_images():
    pos = np.array([[0.0, 0.0, -0.0049], [0.0, 0.0, 0.0049], [0.02, 0.0, 0.0]])
    nl = NeighbourList(0.001, np.arange(3), period_z=0.01)
    nl.build(pos, np.full(3, 0.0006))
    assert list(zip(nl.i, nl.j)) == [(0, 1)]  # 0.2 mm apart across the boundary
    hist = np.array([[1.0, 2.0, 3.0]])
    assert not nl.needs_rebuild(pos + [0.0, 0.0004, 0.0])
    assert nl.needs_rebuild(pos + [0.0, 0.0006, 0.0])
    pos2 = pos.copy()
    pos2[2] = [0.0, 0.0011, 0.0049]
    (h2,) = nl.build(pos2, np.full(3, 0.0006), hist)
    pairs = list(zip(nl.i, nl.j))
    assert (0, 1) in pairs and (1, 2) in pairs
    np.testing.assert_array_equal(h2[pairs.index((0, 1))], [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(h2[pairs.index((1, 2))], 0.0)
    np.testing.assert_array_equal(remap(np.array([5, 9]), np.array([1, 9]), np.array([[1.0], [2.0]])), [[0.0], [2.0]])


def test_mesh_wall_corner_touches_two_facets_and_face_gives_exact_overlap():
    rv, n_f = 0.03, 12
    apothem, _ = walls.polygon(rv, n_f)
    r = np.array([0.002])
    # Deep in the corner at vertex 1 (angle 30°), both adjacent facets are touched.
    p_corner = np.array([[(rv - 0.002) * math.cos(math.pi / 6), (rv - 0.002) * math.sin(math.pi / 6), 0.0]])
    idx, slot, fid, delta, n, _ = walls.cylinder_mesh(p_corner, r, rv, n_f, 0.0)
    assert sorted(fid.tolist()) == [0, 1]
    # On the middle of facet 0, the overlap is radius - distance to the plane.
    mid = math.pi / 12
    p = np.array([[(apothem - 0.0015) * math.cos(mid), (apothem - 0.0015) * math.sin(mid), 0.0]])
    idx, slot, fid, delta, n, pt = walls.cylinder_mesh(p, r, rv, n_f, 0.0)
    assert fid.tolist() == [0] and delta[0] == pytest.approx(0.0005)
    np.testing.assert_allclose(n[0], [-math.cos(mid), -math.sin(mid), 0.0])
    # Turning the drum by a facet moves the facet ids along.
    _, _, fid2, _, _, _ = walls.cylinder_mesh(walls.rotate_z(p, 2 * math.pi / n_f), r, rv, n_f, 2 * math.pi / n_f)
    assert fid2.tolist() == [0]


def test_quaternions_and_clump_properties():
    axis = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.6, 0.0, 0.8]])
    r = clumps.quat_to_matrix(clumps.quat_from_axis(axis))
    np.testing.assert_allclose(r[:, :, 0], axis, atol=1e-15)
    np.testing.assert_allclose(np.einsum("nij,nkj->nik", r, r), np.broadcast_to(np.eye(3), r.shape), atol=1e-15)
    q = clumps.rotate(np.array([[1.0, 0, 0, 0]]), np.array([[0.0, 0.0, math.pi / 2]]))
    np.testing.assert_allclose(clumps.quat_to_matrix(q)[0] @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    props = clumps.clump_bodies(D, 0.5 * D, RHO, np.array([1.0, 2.0]))
    ref = physics.clump_properties(D, 0.5 * D, RHO)
    assert props["mass"][1] == pytest.approx(8 * ref["mass_kg"])
    assert props["inertia"][1, 1] == pytest.approx(32 * ref["inertia_kgm2"][1])
    # The centre of mass is the mass-weighted mean of the offsets.
    m_s = RHO * physics.sphere_volume(np.array([D, 0.5 * D]))
    assert m_s @ props["offsets"][:2, 0] == pytest.approx(0.0, abs=1e-20)


@pytest.mark.parametrize("law,wall", [("paper", "primitive"), ("liggghts", "primitive"), ("paper", "mesh")])
def test_sphere_on_rotating_wall_is_carried_at_the_wall_speed(law, wall):
    """A sphere at the bottom of the turning drum ends up with its contact point moving at omega R."""
    r_drum, a, omega = 0.03, 0.5 * D, 2.0
    model = make_model(
        M,
        law=law,
        wall=wall,
        facets=600,
        drum_radius=r_drum,
        omega=omega,
        gravity=(0.0, -9.81, 0.0),
        primitive_factor=r_drum / (r_drum - a),
    )
    sim = spheres([[0.0, -(r_drum - a), 0.0]], [[0.0, 0.0, 0.0]], model=model)
    sim.advance(4000)
    x, v, w = sim.state.x[0], sim.state.v[0], sim.omega()[0]
    n = -x / np.linalg.norm(x)  # wall -> sphere
    vc = v + np.cross(w, -a * n)
    assert np.linalg.norm(vc) == pytest.approx(omega * r_drum, rel=5e-3)
