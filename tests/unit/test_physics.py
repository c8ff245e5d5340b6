"""Closed forms against independent calculations (ODE integration, Monte Carlo, KS test)."""

import math

import numpy as np
import pytest
from scipy import integrate, stats

from liggghts_drum import physics
from liggghts_drum.scene import derive, from_dict


def _simulate_contact(k, m, c):
    """Integrate m x'' = -(k x + c x') (x = overlap) from x'=1 until x returns to 0."""

    def rhs(t, y):
        return [y[1], -(k * y[0] + c * y[1]) / m]

    end = lambda t, y: y[0]  # noqa: E731
    end.terminal, end.direction = True, -1
    sol = integrate.solve_ivp(
        rhs, [0, 1.0], [0.0, 1.0], events=end, rtol=1e-11, atol=1e-14, first_step=1e-9, max_step=1e-5
    )
    t_c = sol.t_events[0][0]
    return t_c, -sol.y_events[0][0][1]


@pytest.mark.parametrize("eta", [0.0, 0.1, 0.22, 0.5, 0.8])
def test_collision_time_and_restitution_match_ode(eta):
    k, m = 1000.0, 1.767e-5
    c = physics.dashpot_coefficient(eta, m, k)
    t_c, e = _simulate_contact(k, m, c)
    assert t_c == pytest.approx(physics.collision_time(k, m, eta), rel=1e-6)
    assert e == pytest.approx(physics.restitution(eta), rel=1e-6)


def _simulate_clipped(eta):
    """omega_0 = 1, v0 = 1: x'' = -max(0, x + 2 eta x') until x = 0."""

    def rhs(t, y):
        return [y[1], -max(0.0, y[0] + 2 * eta * y[1])]

    end = lambda t, y: y[0]  # noqa: E731
    end.terminal, end.direction = True, -1
    sol = integrate.solve_ivp(
        rhs, [0, 20.0], [0.0, 1.0], events=end, rtol=1e-10, atol=1e-13, first_step=1e-6, max_step=1e-3
    )
    return -sol.y_events[0][0][1], sol.t_events[0][0]


@pytest.mark.parametrize("eta", [0.0, 0.05, 0.22, 0.5, 0.69, 0.9])
def test_no_attraction_closed_form_matches_ode(eta):
    e, tau = physics.no_attraction_contact(eta)
    e_num, tau_num = _simulate_clipped(eta)
    assert e == pytest.approx(e_num, rel=1e-5)
    assert tau == pytest.approx(tau_num, rel=1e-5)
    assert e >= physics.restitution(eta)  # the cap only removes the attractive pull


def test_no_attraction_base_case_is_the_measured_liggghts_value():
    # docs/liggghts-3.8-notes.md §2: a head-on collision with limitForce on gave e = 0.543.
    assert physics.no_attraction_contact(0.22)[0] == pytest.approx(0.543, abs=0.002)


def test_gamma_gives_the_damping_ratio():
    # LIGGGHTS multiplies gamma by m_eff: c = gamma m_eff must equal 2 eta sqrt(m_eff k).
    k, m, eta = 1000.0, 1.767e-5, 0.22
    g = physics.gamma_per_mass(eta, m, k)
    assert g * m / (2 * math.sqrt(m * k)) == pytest.approx(eta, rel=1e-12)


def test_pair_rules():
    assert physics.pair_stiffness(2000.0) == 1000.0
    assert physics.pair_stiffness(2000.0, 1000.0) == pytest.approx(2000.0 / 3.0)
    assert physics.effective_mass(2.0, 2.0) == 1.0
    assert physics.effective_mass(2.0) == 2.0  # wall: infinite mass


def test_base_case_derived_numbers():
    d = derive(from_dict({"particles": {"count": 19380}}))
    m = 2500 * math.pi / 6 * 0.003**3
    assert d.particle_mass_kg == pytest.approx(m)
    assert d.kn_pair_npm == 1000.0 and d.kt_pair_npm == 500.0
    assert d.t_col_s == pytest.approx(math.pi / (math.sqrt(1000.0 / (m / 2)) * math.sqrt(1 - 0.22**2)))
    # dt = t_col/30 for the smallest pair (d_min = 0.95 d): t_col scales with m^0.5, m with d^3.
    assert d.dt_s == pytest.approx(d.t_col_s * 0.95**1.5 / 30.0, rel=1e-12)
    assert d.restitution_linear == pytest.approx(0.4924, abs=1e-4)
    assert d.restitution == pytest.approx(0.544, abs=1e-3)  # eq. (2) never attracts
    assert d.fill_level == pytest.approx(0.42, abs=0.005)  # the paper's 19,380 <-> 42 %


def test_fill_level_and_count_round_trip():
    for n in (300, 11220, 19380):
        f = derive(from_dict({"particles": {"count": n}})).fill_level
        back = derive(from_dict({"particles": {"fill_level": f}})).n_particles
        assert back == n


def test_size_distribution_ks():
    rng = np.random.default_rng(1)
    d = physics.sample_sizes(20000, 2.85e-3, 3.15e-3, rng)
    assert d.min() >= 2.85e-3 and d.max() <= 3.15e-3
    res = stats.kstest(d, lambda x: physics.size_distribution_cdf(x, 2.85e-3, 3.15e-3))
    assert res.pvalue > 0.01
    # And the pdf integrates to one, its third moment matches the closed form.
    grid = np.linspace(2.85e-3, 3.15e-3, 20001)
    pdf = physics.size_distribution_pdf(grid, 2.85e-3, 3.15e-3)
    assert np.trapezoid(pdf, grid) == pytest.approx(1.0, rel=1e-6)
    assert np.trapezoid(pdf * grid**3, grid) == pytest.approx(physics.size_moment(3, 2.85e-3, 3.15e-3), rel=1e-6)


def test_clump_properties_against_monte_carlo():
    d_p, d_b, rho = 3e-3, 1.5e-3, 2500.0
    p = physics.clump_properties(d_p, d_b, rho)
    a, b = d_p / 2, d_b / 2
    rng = np.random.default_rng(2)
    pts = rng.uniform([-a, -a, -a], [a + 2 * b, a, a], size=(2_000_000, 3))
    inside = (np.sum(pts**2, 1) <= a * a) | (np.sum((pts - [a + b, 0, 0]) ** 2, 1) <= b * b)
    box = (a + 2 * b + a) * (2 * a) ** 2
    vol = box * inside.mean()
    q = pts[inside]
    com = q.mean(0)
    r = q - com
    m = rho * vol
    i_axial = m * np.mean(r[:, 1] ** 2 + r[:, 2] ** 2)
    i_trans = m * np.mean(r[:, 0] ** 2 + r[:, 2] ** 2)
    assert p["volume_m3"] == pytest.approx(vol, rel=3e-3)
    assert p["com_m"] == pytest.approx(com[0], abs=2e-6)
    assert p["inertia_kgm2"][0] == pytest.approx(i_axial, rel=5e-3)
    assert p["inertia_kgm2"][1] == pytest.approx(i_trans, rel=5e-3)
    # Offsets are relative to the centre of mass and the spheres touch.
    o1, o2 = p["offsets_m"]
    assert o2 - o1 == pytest.approx(a + b)
    assert (4 / 3 * math.pi * a**3) * o1 + (4 / 3 * math.pi * b**3) * o2 == pytest.approx(0, abs=1e-18)


def test_equal_volume_clump_is_paper_value():
    # Paper: d_b = d_p/2 with the volume of a 3 mm sphere gives d_p = 2.88 mm.
    assert physics.equal_volume_big_diameter(3e-3, 0.5) == pytest.approx(2.88e-3, abs=5e-6)


def test_segment_geometry_and_mellmann():
    # Paper, f = 26 %: eps = 67 deg, theta = 25 deg -> mu_w* = 0.27 at 10 rpm in a 100 mm drum.
    eps = math.radians(67)
    assert physics.segment_fill_fraction(eps) == pytest.approx(0.258, abs=0.002)
    assert physics.segment_half_angle(physics.segment_fill_fraction(eps)) == pytest.approx(eps, abs=1e-10)
    fr = physics.froude_number(physics.rpm_to_radps(10), 0.1, 9.81)
    assert fr == pytest.approx((math.pi / 3) ** 2 * 0.1 / (2 * 9.81))
    mu = physics.mellmann_critical_wall_friction(eps, math.radians(25), 0.26, fr)
    assert mu == pytest.approx(0.27, abs=0.005)


def test_polygon_area_matches_circle():
    for n in (12, 60, 500):
        rv = physics.polygon_vertex_radius(0.05, n)
        assert 0.5 * n * rv**2 * math.sin(2 * math.pi / n) == pytest.approx(math.pi * 0.05**2, rel=1e-12)
