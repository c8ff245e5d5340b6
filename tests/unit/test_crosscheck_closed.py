"""The cross-check's closed forms against independent derivations (Newton's laws integrated numerically).

Each closed form in ``liggghts_drum/crosscheck/closed.py`` and ``clump.py`` is what both engines are
judged against, so it is checked here on its own: the masses from diameter and density by hand,
the contact force integrated as an ODE (``scipy.integrate.solve_ivp``, tight tolerances), and the
quantity measured from the ODE's solution as the cross-check measures it from an engine's run.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from liggghts_drum import physics
from liggghts_drum.crosscheck import clump
from liggghts_drum.crosscheck.closed import (
    crossings,
    head_on_closed_form,
    oblique_closed_form,
    oscillator_velocity,
    rotating_wall_closed_form,
)
from liggghts_drum.crosscheck.common import case_scene

D_M, RHO, KN_PAIR, KT_PAIR = 0.004, 2500.0, 1000.0, 500.0  # case_scene's defaults (pair = half)
MASS_KG = RHO * math.pi * D_M**3 / 6.0
ODE = {"rtol": 1e-11, "atol": 1e-15, "method": "DOP853"}


def _contact(m_eff: float, k: float, c: float, v0: float, clip: bool) -> dict:
    """Normal impact m x'' = -F, F = k x + c x' (clipped at 0 if ``clip``), from x = 0, x' = v0.

    Returns restitution, contact duration (x back to 0) and the time the force first reaches 0.
    """

    def force(y):
        f = k * y[0] + c * y[1]
        return max(f, 0.0) if clip else f

    def rhs(_t, y):
        return [y[1], -force(y) / m_eff]

    t_end = 10 * math.pi * math.sqrt(m_eff / k)

    def ev_force(_t, y):
        return k * y[0] + c * y[1]

    def ev_out(t, y):
        return y[0] if t > 0 else 1.0

    ev_force.direction = -1
    ev_out.terminal, ev_out.direction = True, -1
    sol = solve_ivp(rhs, (0, t_end), [0.0, v0], events=[ev_force, ev_out], max_step=t_end / 2000, **ODE)
    t_out, y_out = sol.t_events[1][0], sol.y_events[1][0]
    return {"e": -y_out[1] / v0, "t_contact": t_out, "t_force_zero": sol.t_events[0][0]}


@pytest.mark.parametrize("eta", [0.0, 0.22, 0.6, 0.9])
@pytest.mark.parametrize("wall", [False, True])
@pytest.mark.parametrize("limit_force", [True, False])
def test_head_on_restitution_and_duration(eta, wall, limit_force):
    cf = head_on_closed_form(case_scene("t", eta_n=eta), wall=wall, limit_force=limit_force)
    m_eff = MASS_KG if wall else MASS_KG / 2  # a wall is infinitely heavy
    assert cf["m_eff"] == pytest.approx(m_eff, rel=1e-12)
    gamma = 2 * eta * math.sqrt(KN_PAIR / m_eff)  # c / m_eff, eta the damping ratio
    ode = _contact(m_eff, KN_PAIR, gamma * m_eff, 0.2, clip=limit_force)
    assert cf["e"] == pytest.approx(ode["e"], rel=1e-7)
    assert cf["t_contact"] == pytest.approx(ode["t_contact"], rel=1e-7)
    # t_col, the time the dt rule refers to: the textbook t_c = pi / sqrt(k/m_eff - (gamma/2)^2)
    assert cf["t_col"] == pytest.approx(math.pi / math.sqrt(KN_PAIR / m_eff - (gamma / 2) ** 2), rel=1e-12)
    if not limit_force:
        assert cf["e"] == pytest.approx(math.exp(-math.pi * eta / math.sqrt(1 - eta**2)), rel=1e-12)


def test_the_clipped_force_gives_more_restitution_than_the_textbook_spring():
    on = head_on_closed_form(case_scene("t"), wall=False)
    off = head_on_closed_form(case_scene("t"), wall=False, limit_force=False)
    assert on["e"] == pytest.approx(0.5442, abs=1e-4) and off["e"] == pytest.approx(0.4924, abs=1e-4)
    assert on["t_contact"] < off["t_contact"] == pytest.approx(on["t_col"])


def test_oscillator_velocity_solves_the_damped_oscillator():
    zeta, w0, u0 = 0.3, 2000.0, 0.05
    sol = solve_ivp(lambda _t, y: [y[1], -(w0**2) * y[0] - 2 * zeta * w0 * y[1]], (0, 3e-3), [0.0, u0], **ODE)
    for t, v in zip(sol.t[::7], sol.y[1][::7]):
        assert oscillator_velocity(u0, zeta, w0, t) == pytest.approx(v, rel=1e-7, abs=1e-12)


def _oblique_ode(v_n: float, v_t: float, mu: float, eta_n: float, eta_t: float) -> dict:
    """Two equal spheres, no initial spin, LIGGGHTS' law in continuous time.

    Normal: m_n x'' = -F_n, F_n = max(0, k_n x + c_n x'), m_n = m/2. Tangential: the spring
    elongation xi of the slip u of the contact points, F_t = -(k_t xi + c_t u) with
    c_t = 2 eta_t sqrt(k_t m_n) (LIGGGHTS scales gamma_t by the normal effective mass), capped at
    mu F_n (the spring is then set so that k_t xi + c_t u = mu F_n). Newton for the two spheres:
    the relative tangential velocity changes at 2 F_t / m, the spins (I = 2/5 m a^2) at a F_t / I
    each, so u changes at F_t (2/m + 2 a^2 / I) = 7 F_t / m.
    """
    m_n = MASS_KG / 2
    c_n = 2 * eta_n * math.sqrt(KN_PAIR * m_n)
    c_t = 2 * eta_t * math.sqrt(KT_PAIR * m_n)
    dt = 1e-8
    x, xd, xi, u = 0.0, v_n, 0.0, v_t
    jn = jt = 0.0
    t = 0.0
    t_force_zero = None
    while True:  # semi-analytic stepping is enough: the step is ~1e-5 of the contact
        fn = max(0.0, KN_PAIR * x + c_n * xd)
        if t > 0 and fn == 0.0 and t_force_zero is None:
            t_force_zero = t
        ft_trial = -(KT_PAIR * xi + c_t * u)
        cap = mu * fn
        if abs(ft_trial) > cap:
            ft = math.copysign(cap, ft_trial)
            xi = (-ft - c_t * u) / KT_PAIR  # spring at the cap
        else:
            ft = ft_trial
        jn += fn * dt
        jt += abs(ft) * dt
        xd -= fn / m_n * dt
        x += xd * dt
        u += 7 * ft / MASS_KG * dt
        xi += u * dt
        t += dt
        if x <= 0 and t > 0:
            break
    return {"u_ratio": u / v_t, "jt_over_jn": jt / jn, "e": xd / -v_n, "t_force_zero": t_force_zero}


def test_oblique_sliding_branch():
    scene = case_scene("oblique")
    v_n = 0.2
    cf = oblique_closed_form(scene, v_n, 5 * v_n)
    assert cf["sliding"] and cf["m_t"] == pytest.approx(MASS_KG / 7)
    ode = _oblique_ode(v_n, 5 * v_n, 0.7, 0.22, 0.2)
    assert ode["jt_over_jn"] == pytest.approx(cf["jt_over_jn"], rel=1e-6)  # = mu: it slides throughout
    assert ode["u_ratio"] == pytest.approx(cf["u_ratio"], rel=1e-4)
    assert ode["e"] == pytest.approx(cf["e"], rel=1e-4)


def test_oblique_sticking_branch():
    scene = case_scene("oblique")
    v_n = 0.2
    cf = oblique_closed_form(scene, v_n, 0.01 * v_n)
    assert not cf["sliding"] and cf["jt_over_jn"] is None
    ode = _oblique_ode(v_n, 0.01 * v_n, 0.7, 0.22, 0.2)
    assert ode["t_force_zero"] == pytest.approx(cf["t_star"], rel=1e-3)
    assert ode["u_ratio"] == pytest.approx(cf["u_ratio"], abs=2e-3)
    # the tangential oscillator the closed form uses: m_t = m/7, damping ratio eta_t sqrt(m_n/m_t)
    assert cf["zeta_t"] == pytest.approx(0.2 * math.sqrt(3.5)) and cf["omega_t"] == pytest.approx(
        math.sqrt(KT_PAIR * 7 / MASS_KG)
    )


def _sphere_in_turning_cylinder(R: float, a: float, omega: float, mu: float, g: float, t_end: float) -> dict:
    """A solid sphere released at rest at the bottom of a cylinder turning at ``omega``.

    Centre at angle phi from the bottom, speed v = (R - a) phi'; spin w. Contact point velocity
    v + a w against the wall's omega R. Sliding: friction f = mu N sign(omega R - v - a w),
    N = m g cos(phi) + m v^2 / (R - a). Rolling: f from the constraint v' + a w' = 0 with
    m v' = f - m g sin(phi), I w' = a f (solved as a linear system each step), as long as |f| <= mu N.
    """
    m, inertia = 1.0, 0.4 * a * a
    L = R - a

    def rhs_slide(_t, y):
        phi, v, w = y
        n = m * g * math.cos(phi) + m * v * v / L
        f = mu * n * math.copysign(1.0, omega * R - v - a * w)
        return [v / L, f / m - g * math.sin(phi), a * f / inertia]

    def rhs_roll(_t, y):
        phi, v, _w = y
        # unknowns v', w', f: m v' - f = -m g sin(phi); I w' - a f = 0; v' + a w' = 0
        A = np.array([[m, 0.0, -1.0], [0.0, inertia, -a], [1.0, a, 0.0]])
        vd, wd, _f = np.linalg.solve(A, [-m * g * math.sin(phi), 0.0, 0.0])
        return [v / L, vd, wd]

    def stuck(_t, y):
        return omega * R - y[1] - a * y[2]

    stuck.terminal = True
    s1 = solve_ivp(rhs_slide, (0, t_end), [0.0, 0.0, 0.0], events=stuck, **ODE)
    t_slip = s1.t_events[0][0]
    s2 = solve_ivp(rhs_roll, (t_slip, t_end), s1.y_events[0][0], dense_output=True, **ODE)
    t = np.linspace(t_slip, t_end, 20001)
    phi, v, w = s2.sol(t)
    x = L * np.sin(phi)
    s = np.flatnonzero(np.sign(x[:-1]) != np.sign(x[1:]))
    tc = t[s] - x[s] * (t[s + 1] - t[s]) / (x[s + 1] - x[s])
    return {
        "t_slip": t_slip,
        "period": 2 * float(np.mean(np.diff(tc))),
        "amplitude": float(np.abs(x).max()),
        "contact_speed_ratio": float(np.mean(v + a * w) / (omega * R)),
    }


def test_sphere_on_the_turning_cylinder():
    scene = case_scene("rotating_wall", rpm=30.0)
    cf = rotating_wall_closed_form(scene)
    R, a, omega = 0.03, D_M / 2, 30 * 2 * math.pi / 60
    assert (cf["R"], cf["a"], cf["wr"]) == pytest.approx((R, a, omega * R))
    ode = _sphere_in_turning_cylinder(R, a, omega, 0.7, 9.81, 4.0)
    assert ode["t_slip"] == pytest.approx(cf["t_slip"], rel=1e-3)
    # small-amplitude pendulum: the ODE is the full nonlinear one (amplitude ~ 0.06 rad)
    assert ode["period"] == pytest.approx(cf["period"], rel=1e-3)
    assert ode["amplitude"] == pytest.approx(cf["amplitude"], rel=5e-3)
    assert ode["contact_speed_ratio"] == pytest.approx(cf["contact_speed_ratio"], abs=1e-9)


def test_clump_drop_on_a_frictionless_plane():
    """The rigid two-sphere body (mass M, transverse inertia I, contact at arm l) hits the plane.

    Newton-Euler with the contact point's vertical speed u = v_z + l w: M v_z' = F, I w' = l F,
    F = max(0, k delta + gamma_n M delta'), delta' = -u (the arm held fixed, as the closed form).
    """
    scene = case_scene("clump_drop", shape="clump")
    cf = clump.closed_form(scene)
    M, it, arm = cf["mass"], cf["inertia_t"], cf["arm"]
    c = cf["zeta"] * 2 * math.sqrt(KN_PAIR * cf["m_c"])  # the damping both codes apply, gamma_n M
    v0 = clump.V0

    def force(y):
        delta, vz, w = y
        return max(0.0, KN_PAIR * delta - c * (vz + arm * w))

    def rhs(_t, y):
        f = force(y)
        return [-(y[1] + arm * y[2]), f / M, arm * f / it]

    def out(t, y):
        return y[0] if t > 0 else 1.0

    out.terminal, out.direction = True, -1
    sol = solve_ivp(rhs, (0, 1.0), [0.0, -v0, 0.0], events=out, max_step=cf["t_col"] / 2000, **ODE)
    _delta, vz, w = sol.y_events[0][0]
    assert sol.t_events[0][0] == pytest.approx(cf["t_contact"], rel=1e-6)
    assert (vz + arm * w) / v0 == pytest.approx(cf["e_c"], rel=1e-6)
    assert vz == pytest.approx(cf["vz_after"], rel=1e-6) and w == pytest.approx(cf["wy_after"], rel=1e-6)
    # the inertia the rebound implies is I whatever e_c is
    assert arm * M * (vz + v0) / w == pytest.approx(it, rel=1e-9)
    # effective mass of the contact point, from the impulse: J = M dv_z, du = J (1/M + l^2/I)
    assert M * (vz + v0) / ((vz + arm * w) + v0) == pytest.approx(cf["m_c"], rel=1e-6)


def test_crossings_interpolates_the_sign_changes():
    t = np.linspace(0.0, 1.0, 101)
    delta = np.sin(2 * math.pi * (t - 0.1234))  # positive on (0.1234, 0.6234)
    t0, t1 = crossings(t, delta)
    assert t0 == pytest.approx(0.1234, abs=2e-3) and t1 == pytest.approx(0.6234, abs=2e-3)
    assert all(math.isnan(v) for v in crossings(t, -np.abs(delta) - 1))
    assert physics.no_attraction_contact(0.0) == (1.0, math.pi)
