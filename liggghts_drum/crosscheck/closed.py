"""Level 1: single contacts against closed forms, each run in LIGGGHTS (tiny decks) and the numpy engine.

Cases (docs/crosscheck.md gives the derivations):

- head-on sphere-sphere and sphere-wall: restitution and contact duration against
  :func:`physics.no_attraction_contact` (``limitForce on``) or the textbook linear spring (off);
- oblique sphere-sphere with friction: sliding branch (tangential impulse = mu x normal impulse,
  LIGGGHTS caps with mu|Fn|) and sticking branch (the tangential spring-dashpot oscillator over the
  normal contact time);
- a sphere on the turning cylinder (primitive wall with the deck's ``shear x V``): end of the
  slip phase at ``2/7 omega R``, rolling-pendulum period ``2 pi sqrt(7 (R - a) / 5 g)``, contact
  point carried at ``omega R``;
- a two-sphere clump hitting a frictionless plane: mass, the inertia the rebound implies,
  contact-point restitution (see :mod:`.clump`).

Every measurement function also reports a failure (NaN, lost particle, overlap above
``MAX_OVERLAP`` of the diameter, energy growth) instead of a number; the stability scan reuses
them at other time steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import physics
from ..errors import RunFailure
from ..scene import Scene, derive
from .common import (
    Record,
    case_scene,
    deck_context,
    frames_to_arrays,
    numpy_spheres,
    record_numpy,
    run_tiny,
    write_sphere_data,
)

#: Overlap, as a fraction of the diameter, above which a run counts as failed (as the numpy engine's check).
MAX_OVERLAP = 0.20

V_IMPACT = 0.2  # m/s, relative normal speed of the head-on cases


@dataclass
class Collision:
    """What one engine measured in one collision (or why it failed)."""

    e: float = math.nan
    t_contact: float = math.nan
    max_overlap: float = math.nan
    failure: str | None = None
    extra: dict | None = None


def crossings(t: np.ndarray, delta: np.ndarray) -> tuple[float, float]:
    """First and last time ``delta`` is positive, by linear interpolation across the sign changes."""
    pos = np.flatnonzero(delta > 0)
    if not len(pos):
        return math.nan, math.nan
    i, j = pos[0], pos[-1]
    t0 = t[i] if i == 0 else t[i - 1] + (t[i] - t[i - 1]) * (-delta[i - 1]) / (delta[i] - delta[i - 1])
    t1 = t[j] if j == len(t) - 1 else t[j] + (t[j + 1] - t[j]) * delta[j] / (delta[j] - delta[j + 1])
    return float(t0), float(t1)


def failure_of(
    pos: np.ndarray, vel: np.ndarray, delta: np.ndarray, diameter: float, ke0: float, ke: np.ndarray
) -> str | None:
    """The reason a contact run failed, or None: NaN, overlap above the limit, energy growth."""
    if not (np.isfinite(pos).all() and np.isfinite(vel).all()):
        return "non-finite positions or velocities (NaN)"
    if np.nanmax(delta) > MAX_OVERLAP * diameter:
        return f"overlap {np.nanmax(delta) / diameter:.0%} of d above the limit {MAX_OVERLAP:.0%}"
    if ke[-1] > ke0 * (1.0 + 1e-9):
        return f"kinetic energy grew in a dissipative contact ({ke[-1] / ke0:.3g} x, unstable integrator)"
    if delta[-1] > 0:
        return "still in contact at the end of the run (stuck or exploded)"
    return None


def _measure(t, delta, vrel_n0, vrel_n1, diameter, ke, pos, vel) -> Collision:
    c = Collision(max_overlap=float(np.nanmax(delta)) / diameter if np.isfinite(delta).any() else math.nan)
    c.failure = failure_of(pos, vel, delta, diameter, ke[0], ke)
    if c.failure is None:
        c.e = float(-vrel_n1 / vrel_n0)
        t0, t1 = crossings(t, delta)
        c.t_contact = t1 - t0
    return c


# --- head-on ----------------------------------------------------------------------------------------


def head_on_closed_form(scene: Scene, wall: bool, limit_force: bool = True) -> dict:
    """Restitution and contact time of a head-on contact of the scene's nominal spheres."""
    d = derive(scene)
    m_eff = d.m_pw_kg if wall else d.m_pp_kg
    eta = scene.contact.eta_n  # gamma is set for exactly this effective mass (monodisperse case)
    if limit_force:
        e, tau = physics.no_attraction_contact(eta)
        t_c = tau * math.sqrt(m_eff / d.kn_pair_npm)
    else:
        e, t_c = physics.restitution(eta), physics.collision_time(d.kn_pair_npm, m_eff, eta)
    return {"e": e, "t_contact": t_c, "t_col": physics.collision_time(d.kn_pair_npm, m_eff, eta), "m_eff": m_eff}


def _head_on_setup(scene: Scene, wall: bool, dt: float):
    d = derive(scene)
    a = 0.5 * d.d_p_m
    cf = head_on_closed_form(scene, wall)
    # A whole number of steps plus 0.37 to the first contact: never touching exactly at a step
    # (LIGGGHTS' primitive wall counts delta = 0 as a contact and kicks with the dashpot alone;
    # the numpy engine needs delta > 0 — a measure-zero difference, seen with an integer gap).
    gap = V_IMPACT * dt * (math.ceil(cf["t_col"] / 5.0 / dt) + 0.37)
    steps = int(math.ceil((cf["t_col"] / 5.0 + 1.6 * cf["t_col"]) / dt)) + 2
    if wall:
        z_wall = 0.01
        x = [[0.0, 0.0, z_wall - a - gap]]
        v = [[0.0, 0.0, V_IMPACT]]
        dia = [d.d_p_m]
    else:
        z_wall = None
        x = [[-(a + 0.5 * gap), 0.0, 0.0], [a + 0.5 * gap, 0.0, 0.0]]
        v = [[0.5 * V_IMPACT, 0.0, 0.0], [-0.5 * V_IMPACT, 0.0, 0.0]]
        dia = [d.d_p_m, d.d_p_m]
    return d, a, np.array(x), np.array(v), dia, z_wall, steps


def _head_on_measure(rec: dict, d, a: float, wall: bool, z_wall, dt: float) -> Collision:
    pos, vel = rec["pos"], rec["vel"]
    t = (rec["step"] - rec["step"][0]) * dt
    mass = d.particle_mass_kg
    ke = 0.5 * mass * (vel**2).sum(axis=(1, 2))
    if wall:
        delta = a - (z_wall - pos[:, 0, 2])
        vn0, vn1 = -vel[0, 0, 2], -vel[-1, 0, 2]
    else:
        delta = 2 * a - np.linalg.norm(pos[:, 1] - pos[:, 0], axis=1)
        vn0, vn1 = vel[0, 1, 0] - vel[0, 0, 0], vel[-1, 1, 0] - vel[-1, 0, 0]
    return _measure(t, delta, vn0, vn1, 2 * a, ke, pos, vel)


def head_on_liggghts(scene: Scene, run_dir: Path, *, wall: bool, dt: float, limit_force: bool = True) -> Collision:
    """A head-on collision in a tiny LIGGGHTS deck (two spheres, or one on a frictionless zplane)."""
    d, a, x, v, dia, z_wall, steps = _head_on_setup(scene, wall, dt)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    write_sphere_data(run_dir / "data.txt", dia, scene.particles.density_kgpm3, x, v)
    walls = [{"type": 3, "geometry": f"zplane {z_wall!r}"}] if wall else []
    ctx = deck_context(
        scene,
        case=run_dir.name,
        walls=walls,
        gravity=0.0,
        gravity_vector="0 0 -1",
        limit_force="on" if limit_force else "off",
        dump_every=1,
        steps=steps,
    )
    ctx["dt"] = dt
    try:
        out = run_tiny(run_dir, "crosscheck_pair.j2", ctx)
        rec = frames_to_arrays(out["frames"], len(dia))
    except RunFailure as exc:
        return Collision(failure=exc.reason)
    return _head_on_measure(rec, d, a, wall, z_wall, dt)


def head_on_numpy(
    scene: Scene, *, wall: bool, dt: float, integrator: str = "verlet", law: str = "liggghts", limit_force: bool = True
) -> Collision:
    """The same head-on collision in the numpy engine (its public Simulation API)."""
    d, a, x, v, dia, z_wall, steps = _head_on_setup(scene, wall, dt)
    kw = dict(dt=dt, integrator=integrator, law=law, limit_force=limit_force, wall="none", gravity=(0.0, 0.0, 0.0))
    kw.update(end_caps="flat", length=2 * z_wall) if wall else kw.update(end_caps="none")
    with np.errstate(all="ignore"):
        sim = numpy_spheres(scene, dia, x, v, **kw)
        rec = record_numpy(sim, steps)
    return _head_on_measure(rec, d, a, wall, z_wall, dt)


def head_on_records(out_dir: Path, *, wall: bool, dt_fraction: float = 1.0 / 30.0) -> list[Record]:
    """Restitution and contact time of the head-on case in both engines, against the closed form."""
    scene = case_scene("wall" if wall else "pair")
    cf = head_on_closed_form(scene, wall)
    dt = dt_fraction * cf["t_col"]
    name = "head-on sphere-wall" if wall else "head-on sphere-sphere"
    lig = head_on_liggghts(scene, Path(out_dir) / ("head_on_wall" if wall else "head_on_pair"), wall=wall, dt=dt)
    num = head_on_numpy(scene, wall=wall, dt=dt)
    ab3 = head_on_numpy(scene, wall=wall, dt=dt, integrator="ab3")
    eta = scene.contact.eta_n
    tol_e = 2 * math.pi * eta * dt_fraction
    basis_e = (
        f"first-order integrator error 2 pi eta dt/t_col = {tol_e:.3g} at dt = t_col/{1 / dt_fraction:.0f} "
        "(docs/numpy-engine.md: the dashpot sees half-step velocities; onset/end jump)"
    )
    tol_t = dt / cf["t_contact"]
    basis_t = "one timestep (the overlap crosses zero between steps; dashpot jump at onset/end)"
    detail = f"eta = {eta}, k = {derive(scene).kn_pair_npm:g} N/m, m_eff = {cf['m_eff']:.4g} kg, v = {V_IMPACT} m/s"
    recs = [
        Record(1, name, "restitution e", _val(lig, "e"), _val(num, "e"), cf["e"], tol_e, basis_e, detail=detail),
        Record(
            1,
            name,
            "contact time (s)",
            _val(lig, "t_contact"),
            _val(num, "t_contact"),
            cf["t_contact"],
            tol_t,
            basis_t,
            detail=detail,
        ),
        Record(
            1,
            name,
            "e, LIGGGHTS - numpy (same Verlet map)",
            _val(lig, "e"),
            _val(num, "e"),
            None,
            1e-9,
            "round-off: both run velocity Verlet on identical %.17g input",
            detail=detail,
        ),
        Record(
            1,
            name + " (numpy AB3)",
            "restitution e",
            None,
            _val(ab3, "e"),
            cf["e"],
            tol_e,
            basis_e,
            detail="paper integrator, Adams-Bashforth 3",
        ),
    ]
    return [_note_failures(r, lig, num if "AB3" not in r.case else ab3) for r in recs]


def _val(c: Collision, key: str) -> float:
    return math.nan if c.failure else float(getattr(c, key))


def _note_failures(rec: Record, lig: Collision | None, num: Collision | None) -> Record:
    reasons = [f"{n}: {c.failure}" for n, c in (("LIGGGHTS", lig), ("numpy", num)) if c is not None and c.failure]
    if reasons:
        rec.detail = (rec.detail + "; " if rec.detail else "") + "run failed: " + "; ".join(reasons)
    return rec


# --- oblique frictional impact (sphere-sphere) -------------------------------------------------------


def oscillator_velocity(u0: float, zeta: float, omega0: float, t: float) -> float:
    """Velocity at ``t`` of a damped oscillator released from zero displacement at velocity ``u0``."""
    wd = omega0 * math.sqrt(1.0 - zeta * zeta)
    return u0 * math.exp(-zeta * omega0 * t) * (math.cos(wd * t) - zeta * omega0 / wd * math.sin(wd * t))


def oblique_closed_form(scene: Scene, v_n: float, v_t: float) -> dict:
    """Closed forms of an oblique impact of two equal spheres without initial spin.

    Slip velocity of the contact points ``u = v_t,rel + a (w1 + w2)``; a tangential force ``F``
    changes it at ``-F (2/m)(1 + m a^2/I) = -F 7/m``, i.e. the tangential effective mass is
    ``m_t = m/7`` (arm ``a``; LIGGGHTS uses ``a - delta/2``, a ``delta_max/a`` effect).

    - sliding branch (``u0 > 7/2 mu (1+e) v_n``): LIGGGHTS caps the spring with ``mu |F_n|``
      (dashpot included, clipped at 0), whose integral is the normal impulse, so
      ``J_t = mu J_n`` and ``u1 = u0 - 7/2 mu (1 + e) v_n``;
    - sticking branch (``u0 << mu v_n``): ``u`` is the velocity of the spring-dashpot
      ``m_t u' = -k_t xi - c_t u``, ``c_t = gamma_t m_n = 2 eta_t sqrt(k_t m_n)`` (LIGGGHTS scales
      gamma_t by the *normal* effective mass): damping ratio ``eta_t sqrt(m_n/m_t)``. It runs
      until the clipped normal force reaches zero at ``t*`` (before the overlap ends); from then
      the cap ``mu |F_n|`` is zero, so the contact points separate at ``u(t*)``.
    """
    d = derive(scene)
    m = d.particle_mass_kg
    m_n, m_t = 0.5 * m, m / 7.0
    e, tau = physics.no_attraction_contact(scene.contact.eta_n)
    t_c = tau * math.sqrt(m_n / d.kn_pair_npm)
    mu = scene.contact.mu_p
    zeta = scene.contact.eta_t * math.sqrt(m_n / m_t)
    w_t = math.sqrt(d.kt_pair_npm / m_t)
    sliding = v_t > 3.5 * mu * (1 + e) * v_n
    eta = scene.contact.eta_n
    wd = math.sqrt(1.0 - eta * eta)
    t_star = (math.pi - math.atan2(2.0 * eta * wd, 1.0 - 2.0 * eta * eta)) / wd * math.sqrt(m_n / d.kn_pair_npm)
    u1 = v_t - 3.5 * mu * (1 + e) * v_n if sliding else oscillator_velocity(v_t, zeta, w_t, t_star)
    return {
        "e": e,
        "t_contact": t_c,
        "t_star": t_star,
        "sliding": sliding,
        "jt_over_jn": mu if sliding else None,
        "u_ratio": u1 / v_t,
        "zeta_t": zeta,
        "omega_t": w_t,
        "m_t": m_t,
        "delta_max": v_n * math.sqrt(m_n / d.kn_pair_npm),
    }


def _oblique_setup(scene: Scene, v_n: float, v_t: float, dt: float):
    d = derive(scene)
    a = 0.5 * d.d_p_m
    cf = oblique_closed_form(scene, v_n, v_t)
    gap = v_n * dt * (math.ceil(0.2 * cf["t_contact"] / dt) + 0.37)
    # Line of centres along x at mid-contact, so the normal turns symmetrically (first order cancels).
    y_off = v_t * (gap / v_n + 0.5 * cf["t_contact"])
    x = np.array([[-(a + 0.5 * gap), -0.5 * y_off, 0.0], [a + 0.5 * gap, 0.5 * y_off, 0.0]])
    v = np.array([[0.5 * v_n, 0.5 * v_t, 0.0], [-0.5 * v_n, -0.5 * v_t, 0.0]])
    steps = int(math.ceil((gap / v_n + 1.5 * cf["t_contact"]) / dt)) + 2
    return d, a, x, v, steps, cf


def _oblique_measure(rec, a: float, m: float) -> dict:
    v0, v1, w1 = rec["vel"][0], rec["vel"][-1], rec["omg"][-1]
    if not (np.isfinite(v1).all() and np.isfinite(w1).all()):
        return {"failure": "non-finite velocities (NaN)"}
    jn = m * abs(v1[0, 0] - v0[0, 0])
    jt = m * abs(v1[0, 1] - v0[0, 1])
    u0 = v0[0, 1] - v0[1, 1]
    u1 = (v1[0, 1] + a * w1[0, 2]) - (v1[1, 1] - a * w1[1, 2])
    e = -(v1[1, 0] - v1[0, 0]) / (v0[1, 0] - v0[0, 0])
    return {"jt_over_jn": jt / jn, "u_ratio": u1 / u0, "e": e, "failure": None}


def oblique_records(out_dir: Path, branch: str) -> list[Record]:
    """Oblique impact, ``branch`` 'sliding' (v_t = 5 v_n) or 'sticking' (v_t = 0.01 v_n)."""
    scene = case_scene("oblique")
    v_n = 0.04 if branch == "sliding" else 0.1
    v_t = 5.0 * v_n if branch == "sliding" else 0.01 * v_n
    d = derive(scene)
    dt = d.dt_s
    dd, a, x, v, steps, cf = _oblique_setup(scene, v_n, v_t, dt)
    assert cf["sliding"] == (branch == "sliding")
    m = d.particle_mass_kg
    run_dir = Path(out_dir) / f"oblique_{branch}"
    run_dir.mkdir(parents=True, exist_ok=True)
    write_sphere_data(run_dir / "data.txt", [d.d_p_m] * 2, scene.particles.density_kgpm3, x, v)
    ctx = deck_context(
        scene,
        case=run_dir.name,
        walls=[],
        gravity=0.0,
        gravity_vector="0 0 -1",
        limit_force="on",
        dump_every=steps,
        steps=steps,
    )
    try:
        lig = _oblique_measure(frames_to_arrays(run_tiny(run_dir, "crosscheck_pair.j2", ctx)["frames"], 2), a, m)
    except RunFailure as exc:
        lig = {"failure": exc.reason}
    sim = numpy_spheres(scene, [d.d_p_m] * 2, x, v, wall="none", end_caps="none", gravity=(0.0, 0.0, 0.0))
    num = _oblique_measure(record_numpy(sim, steps, every=steps), a, m)
    g = lambda r, k: math.nan if r.get("failure") else r[k]  # noqa: E731
    name = f"oblique sphere-sphere, {branch}"
    detail = f"v_n = {v_n} m/s, v_t = {v_t:g} m/s, mu = {scene.contact.mu_p}"
    frac = dt / cf["t_contact"]
    theta = v_t * cf["t_contact"] / (2 * a)  # turn of the contact normal during the contact
    if branch == "sliding":
        # The first contact step may stick (k_t v_t dt < mu F_n, F_n = the dashpot's jump): the
        # tangential dashpot then acts for one step at the full slip speed, on top of mu F_n
        # (LIGGGHTS adds it while sticking; measured: it happens at this phase of the first step).
        jn = 0.5 * m * (1 + cf["e"]) * v_n
        kick = d.gammat_pp * 0.5 * m * v_t * dt / (scene.contact.mu_p * jn)
        tol = kick + 2 * frac + theta**2
        basis = (
            f"one sticking first step, tangential dashpot c_t v_t dt / (mu J_n) = {kick:.3g}, plus "
            f"O(dt/t_c) 2 x {frac:.3g} and the normal's turn theta^2 = {theta**2:.2g}"
        )
        dslip = 3.5 * scene.contact.mu_p * v_n / v_t
        recs = [
            Record(
                1,
                name,
                "J_t / J_n",
                g(lig, "jt_over_jn"),
                g(num, "jt_over_jn"),
                cf["jt_over_jn"],
                tol,
                basis,
                detail=detail,
            ),
            Record(
                1,
                name,
                "slip ratio u1/u0",
                g(lig, "u_ratio"),
                g(num, "u_ratio"),
                cf["u_ratio"],
                (tol + 2 * math.pi * scene.contact.eta_n * frac) * dslip * (1 + cf["e"]),
                "J_t/J_n tolerance and the e tolerance, times 7/2 mu (1+e) v_n/u0 (absolute)",
                relative=False,
                detail=detail,
            ),
        ]
    else:
        # One timestep of contact duration moves u(t_c); the arm a - delta/2 changes m_t by ~delta/a.
        ts = cf["t_star"]
        h = 1e-6 * ts
        du_dt = (
            oscillator_velocity(1.0, cf["zeta_t"], cf["omega_t"], ts + h)
            - oscillator_velocity(1.0, cf["zeta_t"], cf["omega_t"], ts - h)
        ) / (2 * h)
        dm = cf["delta_max"] / a
        w2 = cf["omega_t"] / math.sqrt(1 + dm)
        du_dm = abs(oscillator_velocity(1.0, cf["zeta_t"] / math.sqrt(1 + dm), w2, ts) - cf["u_ratio"])
        tol = abs(du_dt) * dt + du_dm + 2 * v_t / (scene.contact.mu_p * v_n)
        basis = (
            f"one step of the stick time t* |du/dt| dt = {abs(du_dt) * dt:.3g}, arm a - delta/2 "
            f"(m_t by delta_max/a = {dm:.3g}) {du_dm:.3g}, end slip 2 v_t/(mu v_n) (absolute)"
        )
        recs = [
            Record(
                1,
                name,
                "slip ratio u1/u0",
                g(lig, "u_ratio"),
                g(num, "u_ratio"),
                cf["u_ratio"],
                tol,
                basis,
                relative=False,
                detail=detail + f", zeta_t = {cf['zeta_t']:.3f}",
            )
        ]
    recs.append(
        Record(
            1,
            name,
            "u1/u0, LIGGGHTS - numpy (same law, same Verlet map)",
            g(lig, "u_ratio"),
            g(num, "u_ratio"),
            None,
            1e-9,
            "round-off",
            relative=False,
            detail=detail,
        )
    )
    for r in recs:
        r.extra = {"liggghts_failure": lig.get("failure"), "numpy_failure": num.get("failure")}
    return recs


# --- a sphere on the turning cylinder ---------------------------------------------------------------


def rotating_wall_closed_form(scene: Scene) -> dict:
    """A sphere at rest at the bottom of a cylinder turning at omega (wall friction mu, gravity g).

    The wall drags the contact point at ``omega R``; while it slips, friction ``mu m g`` speeds the
    centre up at ``mu g`` and the contact point at ``mu g (1 + m a^2 / I) = 7/2 mu g``, so slip ends
    at ``t_s = omega R / (7/2 mu g)`` with the centre at ``2/7 omega R``. From then it rolls: a
    pendulum of period ``T = 2 pi sqrt(7 (R - a) / (5 g))`` (the moving wall only adds a constant
    spin) and amplitude ``A = (2/7) omega R / Omega``, ``Omega = 2 pi / T``; the contact point
    moves with the wall, ``v_x + a omega_z = omega R`` on average.
    """
    d = derive(scene)
    R, a, g = 0.5 * scene.drum.diameter_m, 0.5 * d.d_p_m, scene.run.gravity_mps2
    wr = abs(d.omega_radps) * R
    mu = d.mu_wall
    t_s = wr / (3.5 * mu * g)
    big_omega = math.sqrt(5 * g / (7 * (R - a)))
    return {
        "t_slip": t_s,
        "period": 2 * math.pi / big_omega,
        "amplitude": (2 / 7) * wr / big_omega,
        "contact_speed_ratio": 1.0,
        "wr": wr,
        "R": R,
        "a": a,
    }


def _rotating_wall_measure(t, pos, vel, omg, a: float, cf: dict) -> dict:
    if not (np.isfinite(pos).all() and np.isfinite(vel).all()):
        return {"failure": "non-finite positions or velocities (NaN)"}
    x = pos[:, 0, 0]
    rolling = t > 3 * cf["t_slip"]
    # Zero crossings of x after the slip phase: two per period.
    s = np.flatnonzero((np.sign(x[:-1]) != np.sign(x[1:])) & rolling[:-1])
    tc = t[s] + (t[s + 1] - t[s]) * (-x[s]) / (x[s + 1] - x[s])
    period = 2.0 * float(np.mean(np.diff(tc))) if len(tc) >= 2 else math.nan
    first = t <= (tc[1] if len(tc) >= 2 else t[-1])
    amp = float(np.abs(x[first]).max())
    u = vel[:, 0, 0] + a * omg[:, 0, 2]
    return {
        "period": period,
        "amplitude": amp,
        "contact_speed_ratio": float(u[rolling].mean() / cf["wr"]),
        "failure": None,
    }


def rotating_wall_records(out_dir: Path, *, rpm: float = 30.0) -> list[Record]:
    """One sphere on the turning primitive cylinder in both engines (the drum deck's wall law)."""
    scene = case_scene("rotating_wall", rpm=rpm)
    d = derive(scene)
    cf = rotating_wall_closed_form(scene)
    R, a = cf["R"], cf["a"]
    dt = d.dt_s
    every = 5
    steps = every * int(math.ceil((3 * cf["t_slip"] + 1.1 * cf["period"]) / dt / every))
    sink = d.particle_mass_kg * scene.run.gravity_mps2 / d.kn_pair_npm
    x0 = np.array([[0.0, -(R - a + sink), 0.0]])
    v0 = np.zeros((1, 3))
    # The deck's primitive wall speed: 'shear x V' with V = omega R / (R - a) (deck.render.primitive_shear).
    from ..deck.render import primitive_shear

    shear = primitive_shear(d.omega_radps, R, a)["primitive_shear"]
    run_dir = Path(out_dir) / "rotating_wall"
    run_dir.mkdir(parents=True, exist_ok=True)
    write_sphere_data(run_dir / "data.txt", [d.d_p_m], scene.particles.density_kgpm3, x0, v0)
    ctx = deck_context(
        scene,
        case=run_dir.name,
        limit_force="on",
        dump_every=every,
        steps=steps,
        walls=[{"type": 2, "geometry": f"zcylinder {R!r} 0.0 0.0 shear x {shear}"}],
        gravity=scene.run.gravity_mps2,
        gravity_vector="0.0 -1.0 0.0",
        thermo_every=10000,
    )
    try:
        rec = frames_to_arrays(run_tiny(run_dir, "crosscheck_pair.j2", ctx)["frames"], 1)
        lig = _rotating_wall_measure(rec["step"] * dt, rec["pos"], rec["vel"], rec["omg"], a, cf)
    except RunFailure as exc:
        lig = {"failure": exc.reason}
    sim = numpy_spheres(scene, [d.d_p_m], x0, v0, end_caps="none", settle_steps=0)
    nr = record_numpy(sim, steps, every=every)
    num = _rotating_wall_measure(nr["step"] * dt, nr["pos"], nr["vel"], nr["omg"], a, cf)
    g = lambda r, k: math.nan if r.get("failure") else r[k]  # noqa: E731
    name = f"sphere on turning cylinder ({rpm:g} rpm)"
    detail = f"R = {R} m, a = {a} m, mu_w = {d.mu_wall}, omega R = {cf['wr']:.4g} m/s, t_slip = {cf['t_slip']:.3g} s"
    n_slip = cf["t_slip"] / dt
    recs = [
        Record(
            1,
            name,
            "rolling period (s)",
            g(lig, "period"),
            g(num, "period"),
            cf["period"],
            0.005 + every * dt / cf["period"],
            f"finite amplitude (theta^2/16 < 1e-3), tangential-spring compliance; crossings "
            f"interpolated between dumps every {every} steps",
            detail=detail,
        ),
        Record(
            1,
            name,
            "pendulum amplitude (m)",
            g(lig, "amplitude"),
            g(num, "amplitude"),
            cf["amplitude"],
            2.0 / n_slip + every * dt / cf["period"] * 2 * math.pi,
            f"slip phase ends within a step: 2 dt / t_slip ({n_slip:.0f} steps), plus dump sampling",
            detail=detail,
        ),
        Record(
            1,
            name,
            "contact speed / (omega R)",
            g(lig, "contact_speed_ratio"),
            g(num, "contact_speed_ratio"),
            1.0,
            2e-3,
            "wall speed at the centre radius R - a + delta (delta/R ~ 1e-5) and the arm a - delta/2; "
            "the tangential spring's oscillation averages out",
            detail=detail,
        ),
        Record(
            1,
            name,
            "period, LIGGGHTS - numpy",
            g(lig, "period"),
            g(num, "period"),
            None,
            1e-6,
            "same map; only the drum's first step differs (numpy turns from step 1)",
            detail=detail,
        ),
    ]
    for r in recs:
        r.extra = {"liggghts_failure": lig.get("failure"), "numpy_failure": num.get("failure")}
    return recs
