"""Level 1: a two-sphere clump hitting a frictionless plane, LIGGGHTS multisphere vs the numpy engine.

The clump's axis (big -> small sphere) is tilted by ``alpha`` above the horizontal, so the big
sphere touches first, at a horizontal arm ``l = x_c cos(alpha)`` from the centre of mass. For a
vertical contact force through the big sphere's centre, the contact point moves like a mass
``m_c = 1 / (1/M + l^2 / I_t)`` on the spring ``k``; both codes damp wall contacts of a body with
``gamma_n M`` (body mass), so the damping ratio is ``eta sqrt(M / m_c)`` and the contact-point
restitution ``e_c`` is :func:`physics.no_attraction_contact` of it. The normal impulse
``J = m_c (1 + e_c) v0`` gives ``v_z' = -v0 + J/M`` and ``omega_y' = l J / I_t``; the inertia the
rebound implies, ``l M (v_z' + v0) / omega_y'``, must be ``I_t`` whatever ``e_c`` is.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import physics
from ..deck.initial import axis_quaternion
from ..errors import RunFailure
from ..scene import derive
from .common import Record, case_scene, deck_context, record_numpy, run_tiny

ALPHA_DEG = 30.0
V0 = 0.2
Z_PLANE = -0.01


def closed_form(scene, alpha_deg: float = ALPHA_DEG) -> dict:
    d = derive(scene)
    p = physics.clump_properties(d.d_p_m, d.d_b_m, scene.particles.density_kgpm3)
    M, (ia, it, _) = p["mass_kg"], p["inertia_kgm2"]
    lx = p["com_m"] * math.cos(math.radians(alpha_deg))
    m_c = 1.0 / (1.0 / M + lx * lx / it)
    zeta = d.gamman_pw * M / (2.0 * math.sqrt(d.kn_pair_npm * m_c))
    e_c, tau = physics.no_attraction_contact(zeta)
    t_c = tau * math.sqrt(m_c / d.kn_pair_npm)
    j = m_c * (1 + e_c) * V0
    return {
        "props": p,
        "mass": M,
        "inertia_t": it,
        "inertia_a": ia,
        "arm": lx,
        "m_c": m_c,
        "zeta": zeta,
        "e_c": e_c,
        "t_contact": t_c,
        "vz_after": -V0 + j / M,
        "wy_after": lx * j / it,
        "t_col": physics.collision_time(d.kn_pair_npm, m_c, zeta),
    }


def _initial(scene, cf):
    d = derive(scene)
    a = math.radians(ALPHA_DEG)
    axis = np.array([math.cos(a), 0.0, math.sin(a)])
    x1 = cf["props"]["offsets_m"][0]
    r1 = 0.5 * d.d_p_m
    big_z_rel = x1 * axis[2]
    dt = d.dt_s
    gap = V0 * dt * (math.ceil(0.2 * cf["t_col"] / dt) + 0.37)
    com = np.array([0.0, 0.0, Z_PLANE + r1 + gap - big_z_rel])
    return axis, com


def _measure(rec: dict, radii: np.ndarray, cf: dict) -> dict:
    pos, vel, omg = rec["pos"], rec["vel"], rec["omg"]
    if not (np.isfinite(pos).all() and np.isfinite(vel).all() and np.isfinite(omg).all()):
        return {"failure": "non-finite positions or velocities (NaN)"}
    m = 4.0 / 3.0 * math.pi * radii**3
    w = m / m.sum()
    v_com = np.einsum("tsk,s->tk", vel, w)
    big = int(np.argmax(radii))
    vz0, vz1 = v_com[0, 2], v_com[-1, 2]
    wy = omg[-1, big, 1]
    mass = cf["mass"]
    return {
        "vz_after": float(vz1),
        "wy_after": float(wy),
        "e_c": float(-vel[-1, big, 2] / vel[0, big, 2]),
        "inertia_t": float(cf["arm"] * mass * (vz1 - vz0) / wy) if wy else math.nan,
        "failure": None,
        "mass": float(rec["mass"][0, big]) if "mass" in rec else math.nan,
    }


def clump_records(out_dir: Path) -> list[Record]:
    scene = case_scene("clump_drop", shape="clump")
    d = derive(scene)
    cf = closed_form(scene)
    axis, com = _initial(scene, cf)
    dt = d.dt_s
    steps = int(math.ceil((0.25 * cf["t_col"] + 1.5 * cf["t_contact"]) / dt)) + 2
    p = cf["props"]
    (x1, x2), (ia, it, _) = p["offsets_m"], p["inertia_kgm2"]
    r1, r2 = 0.5 * d.d_p_m, 0.5 * d.d_b_m
    q = axis_quaternion(axis[None, :])[0]
    h = 1e-10
    run_dir = Path(out_dir) / "clump_drop"
    ctx = deck_context(
        scene,
        case=run_dir.name,
        box="-0.02 0.02 -0.02 0.02 -0.02 0.02",
        density=scene.particles.density_kgpm3,
        x1=f"{x1:.17g}",
        x2=f"{x2:.17g}",
        r1=f"{r1:.17g}",
        r2=f"{r2:.17g}",
        mass=f"{p['mass_kg']:.17g}",
        ixx=f"{ia:.17g}",
        iyy=f"{it:.17g}",
        z_plane=Z_PLANE,
        com_box=" ".join(f"{c - h:.17g} {c + h:.17g}" for c in com),
        velocity=f"0. 0. {-V0!r}",
        quat=" ".join(f"{v:.17g}" for v in q),
        dump_every=1,
        steps=steps,
    )
    radii = np.array([r1, r2])
    try:
        out = run_tiny(run_dir, "crosscheck_clump.j2", ctx)
        fr = out["frames"]
        rec = {k: np.array([np.asarray(f[c], float)[np.argsort(f["id"])] for f in fr]) for k, c in (("mass", "mass"),)}
        for key, cols in (
            ("pos", ("x", "y", "z")),
            ("vel", ("vx", "vy", "vz")),
            ("omg", ("omegax", "omegay", "omegaz")),
        ):
            rec[key] = np.array(
                [np.column_stack([np.asarray(f[c], float)[np.argsort(f["id"])] for c in cols]) for f in fr]
            )
        if rec["pos"].shape[1] != 2:
            raise RunFailure(f"{rec['pos'].shape[1]} atoms in the dump, expected the clump's 2")
        lig = _measure(rec, np.array([f["radius"][np.argsort(f["id"])] for f in fr[:1]])[0], cf)
    except RunFailure as exc:
        lig = {"failure": exc.reason}
    from ..engine import Bodies, Simulation, State, model_from_scene

    bodies = Bodies(
        np.array([p["mass_kg"]]),
        np.array([[ia, it, it]]),
        np.array([0, 0]),
        radii,
        4.0 / 3.0 * math.pi * radii**3 * scene.particles.density_kgpm3,
        np.array([[x1, 0.0, 0.0], [x2, 0.0, 0.0]]),
        True,
    )
    model = model_from_scene(scene, d).replace(
        wall="none", end_caps="flat", length=2 * abs(Z_PLANE), gravity=(0.0, 0.0, 0.0)
    )
    sim = Simulation(
        model, bodies, State(0, com[None, :].copy(), np.array([[0.0, 0.0, -V0]]), np.zeros((1, 3)), q[None, :].copy())
    )
    nrec = record_numpy(sim, steps, every=steps)
    nrec["mass"] = np.full((len(nrec["step"]), 2), sim.bodies.mass[0])
    num = _measure(nrec, radii, cf)
    g = lambda r, k: math.nan if r.get("failure") else r[k]  # noqa: E731
    name = "clump on a frictionless plane"
    frac = dt / cf["t_col"]
    tol_e = 2 * math.pi * cf["zeta"] * frac
    turn = math.tan(math.radians(ALPHA_DEG)) * cf["wy_after"] * cf["t_contact"]
    detail = (
        f"d_p = {d.d_p_m} m, d_b/d_p = {scene.particles.db_ratio}, axis {ALPHA_DEG:g} deg above horizontal, "
        f"v0 = {V0} m/s, m_c/M = {cf['m_c'] / cf['mass']:.4f}, zeta = {cf['zeta']:.4f}"
    )
    basis_e = (
        f"O(dt) 2 pi zeta dt/t_col = {tol_e:.3g} plus the arm's change as the body turns, "
        f"tan(alpha) omega' t_c = {turn:.2g}"
    )
    recs = [
        Record(
            1,
            name,
            "body mass (kg)",
            g(lig, "mass"),
            g(num, "mass"),
            cf["mass"],
            1e-9,
            "exact input (%.17g template; LIGGGHTS dumps the body mass on each row)",
            detail=detail,
        ),
        Record(
            1,
            name,
            "inertia from the rebound (kg m^2)",
            g(lig, "inertia_t"),
            g(num, "inertia_t"),
            cf["inertia_t"],
            2 * turn + 1e-6,
            "independent of e: only the arm's change, 2 tan(alpha) omega' t_c",
            detail=detail,
        ),
        Record(
            1,
            name,
            "contact-point restitution",
            g(lig, "e_c"),
            g(num, "e_c"),
            cf["e_c"],
            tol_e + turn,
            basis_e,
            detail=detail,
        ),
        Record(
            1,
            name,
            "omega_y after (rad/s)",
            g(lig, "wy_after"),
            g(num, "wy_after"),
            cf["wy_after"],
            (tol_e + turn) * cf["e_c"] / (1 + cf["e_c"]) + turn,
            "e tolerance x e/(1+e), plus the arm's change",
            detail=detail,
        ),
        Record(
            1,
            name,
            "omega_y, LIGGGHTS - numpy",
            g(lig, "wy_after"),
            g(num, "wy_after"),
            None,
            tol_e * cf["e_c"] / (1 + cf["e_c"]),
            "different integrators (LIGGGHTS multisphere vs numpy Verlet + midpoint rotation): O(dt)",
            detail=detail,
        ),
    ]
    for r in recs:
        r.extra = {"liggghts_failure": lig.get("failure"), "numpy_failure": num.get("failure")}
    return recs
