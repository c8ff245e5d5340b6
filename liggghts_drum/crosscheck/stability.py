"""Stability: where each integrator in each engine stops working, against dt/t_col, stiffness, damping.

Two scans, each run in LIGGGHTS (velocity Verlet), the numpy engine with velocity Verlet and with
Adams-Bashforth 3 (both with the LIGGGHTS law):

- the head-on collision of level 1 for dt/t_col from 1/100 to 1/2, at the scene's eta = 0.22 and at
  extreme damping (eta = 0.9; full set also 0.98), and at an extreme stiffness (k x 400 with the
  scene's dt, i.e. dt/t_col = 20/30): error of e against the closed form;
- the small drum of level 3 at dt/t_col = 1/10 and 1/3 (full set: more): TVP error against the
  same engine's run at 1/30.

The linear contact law has one time scale, so stiffness and mass enter only through dt/t_col and
eta: "extreme stiffness" is a point on the dt/t_col axis. A run that fails (NaN, particles lost or
out of the drum, an overlap above 20 % of d, kinetic-energy growth in a dissipative collision) is
reported with verdict ``unstable`` and its reason, never with a number; only the scene's own
dt = t_col/30 is required to be stable (verdict pass/FAIL).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .closed import head_on_closed_form, head_on_liggghts, head_on_numpy
from .common import FAIL, PASS, Record, case_scene
from .statistics import drum_run, statistics_scene

UNSTABLE = "unstable"
ENGINES = (("LIGGGHTS", "liggghts", "verlet"), ("numpy Verlet", "numpy", "verlet"), ("numpy AB3", "numpy", "ab3"))


def _fractions(quick: bool) -> list[float]:
    return (
        [1 / 100, 1 / 30, 1 / 10, 1 / 5, 1 / 3, 1 / 2]
        if quick
        else [1 / 100, 1 / 50, 1 / 30, 1 / 20, 1 / 10, 1 / 7, 1 / 5, 1 / 4, 1 / 3, 0.4, 1 / 2]
    )


def _collision(scene, run_dir: Path, engine: str, integrator: str, dt: float):
    if engine == "liggghts":
        return head_on_liggghts(scene, run_dir, wall=False, dt=dt)
    return head_on_numpy(scene, wall=False, dt=dt, integrator=integrator)


def restitution_scan(out_dir: Path, quick: bool) -> tuple[list[Record], dict]:
    recs, curves = [], {}
    etas = [0.22, 0.9] if quick else [0.22, 0.9, 0.98]
    for eta in etas:
        scene = case_scene(f"stab_eta{eta}", eta_n=eta)
        cf = head_on_closed_form(scene, wall=False)
        for label, engine, integ in ENGINES:
            xs, ys, fails = [], [], []
            for frac in _fractions(quick):
                dt = frac * cf["t_col"]
                c = _collision(scene, Path(out_dir) / f"eta{eta}_{engine}_{integ}_{frac:.4f}", engine, integ, dt)
                err = (c.e - cf["e"]) / cf["e"] if not c.failure else math.nan
                xs.append(frac)
                ys.append(err)
                fails.append(c.failure)
                rec = Record(
                    4,
                    f"stability e, eta = {eta}, {label}",
                    f"rel. error of e at dt/t_col = {frac:.3g}",
                    None if engine == "numpy" else err,
                    err if engine == "numpy" else None,
                    None,
                    None,
                    detail=f"failed: {c.failure}" if c.failure else "",
                )
                if c.failure:
                    rec.verdict = UNSTABLE
                    rec.liggghts = math.nan if engine == "liggghts" else None
                    rec.numpy = math.nan if engine == "numpy" else None
                elif abs(frac - 1 / 30) < 1e-9:
                    tol = 2 * math.pi * eta * frac
                    rec.tolerance, rec.tolerance_basis = tol, "first-order bound 2 pi eta dt/t_col (level 1)"
                    rec.relative = False
                    rec.verdict = PASS if abs(err) <= tol else FAIL
                else:
                    rec.verdict = "info"
                recs.append(rec)
            curves[(eta, label)] = (xs, ys, fails)
    # Extreme stiffness at the scene's time step: k x 400 -> dt/t_col x 20.
    soft = case_scene("stab_stiff_ref")
    dt0 = head_on_closed_form(soft, wall=False)["t_col"] / 30.0
    stiff = case_scene("stab_stiff", kn_npm=2000.0 * 400, kt_npm=1000.0 * 400)
    frac = dt0 / head_on_closed_form(stiff, wall=False)["t_col"]
    for label, engine, integ in ENGINES:
        c = _collision(stiff, Path(out_dir) / f"stiff_{engine}_{integ}", engine, integ, dt0)
        cf = head_on_closed_form(stiff, wall=False)
        err = (c.e - cf["e"]) / cf["e"] if not c.failure else math.nan
        recs.append(
            Record(
                4,
                f"stability e, k x 400 at the scene's dt, {label}",
                f"rel. error of e (dt/t_col = {frac:.3g})",
                (math.nan if c.failure else err) if engine == "liggghts" else None,
                (math.nan if c.failure else err) if engine == "numpy" else None,
                None,
                None,
                verdict=UNSTABLE if c.failure else "info",
                detail=f"failed: {c.failure}" if c.failure else "",
            )
        )
    return recs, curves


def tvp_scan(out_dir: Path, quick: bool) -> tuple[list[Record], dict]:
    """TVP error against the engine's own 1/30 run, on the level-3 drum."""
    out_dir = Path(out_dir)
    base = statistics_scene(quick)
    level3 = out_dir.parent / "level3"
    refs = {
        "liggghts": drum_run(base, level3 / "liggghts", "liggghts"),
        "numpy": drum_run(base, level3 / "numpy", "numpy"),
    }
    fracs = [1 / 5, 1 / 2] if quick else [1 / 20, 1 / 10, 1 / 5, 1 / 3, 1 / 2]
    recs, curves = [], {}
    wr = math.pi * base.drum.rpm / 30.0 * 0.5 * base.drum.diameter_m
    # Statistical floor: two runs at the same dt that differ only by chaos (level 3's pair).
    if not (refs["liggghts"].get("failure") or refs["numpy"].get("failure")):
        floor = _tvp_rms(refs["liggghts"]["profile"], refs["numpy"]["profile"]) / wr
        recs.append(
            Record(
                4,
                "stability TVP, noise floor",
                "RMS TVP difference / (omega R), LIGGGHTS vs numpy at dt/t_col = 1/30",
                floor,
                floor,
                None,
                None,
                verdict="info",
                detail="errors below this are not resolved by runs this short",
            )
        )
    for label, engine, integ in ENGINES:
        ref = refs[engine]
        xs, ys, fails = [], [], []
        for frac in fracs:
            sc = base.replace(**{"run.dt_fraction": frac})
            res = drum_run(sc, out_dir / f"drum_{engine}_{integ}_{frac:.4f}", engine, integ)
            why = res.get("failure") or (f"reference failed: {ref['failure']}" if ref.get("failure") else None)
            err = math.nan if why else _tvp_rms(res["profile"], ref["profile"]) / wr
            xs.append(frac)
            ys.append(err)
            fails.append(why)
            recs.append(
                Record(
                    4,
                    f"stability TVP, {label}",
                    f"RMS TVP error / (omega R) at dt/t_col = {frac:.3g}",
                    (math.nan if why else err) if engine == "liggghts" else None,
                    (math.nan if why else err) if engine == "numpy" else None,
                    None,
                    None,
                    verdict=UNSTABLE if why else "info",
                    detail=(f"failed: {why}" if why else "against the same engine's Verlet run at dt/t_col = 1/30"),
                )
            )
        curves[label] = (xs, ys, fails)
    return recs, curves


def _tvp_rms(a: list[dict], b: list[dict]) -> float:
    ib = {round(r["r_m"], 6): r for r in b}
    diffs = [
        r["v_t_mps"] - ib[round(r["r_m"], 6)]["v_t_mps"]
        for r in a
        if round(r["r_m"], 6) in ib and r.get("count", 0) >= 20 and ib[round(r["r_m"], 6)].get("count", 0) >= 20
    ]
    diffs = [x for x in diffs if math.isfinite(x)]
    return float(np.sqrt(np.mean(np.square(diffs)))) if diffs else math.nan


def records(out_dir: Path, quick: bool) -> list[Record]:
    out_dir = Path(out_dir)
    r1, c1 = restitution_scan(out_dir / "collisions", quick)
    r2, c2 = tvp_scan(out_dir / "drums", quick)
    _chart(out_dir, c1, c2)
    return r1 + r2


def _curve(ax, xs, ys, fails, marker: str, label: str, fail_y: float, log_y: bool) -> None:
    """One integrator's error against dt/t_col; failed runs as crosses at ``fail_y``."""
    ok = [(x, abs(y) if log_y else y) for x, y, f in zip(xs, ys, fails) if not f and math.isfinite(y)]
    draw = ax.loglog if log_y else ax.semilogx
    (line,) = draw(
        [p[0] for p in ok], [max(p[1], 1e-6) if log_y else p[1] for p in ok], marker + "-", ms=4, label=label
    )
    bad = [x for x, f in zip(xs, fails) if f]
    if bad:
        ax.plot(bad, [fail_y] * len(bad), "x", color=line.get_color(), ms=9, mew=2)


def _chart(out_dir: Path, c1: dict, c2: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    markers = {"LIGGGHTS": "o", "numpy Verlet": "s", "numpy AB3": "^"}
    for (eta, label), curve in c1.items():
        _curve(axes[0], *curve, markers[label], f"{label}, eta={eta}", 1.0, True)
    for label, curve in c2.items():
        _curve(axes[1], *curve, markers[label], label, 0.0, False)
    for ax, ylabel, size in (
        (axes[0], "|relative error of e|  (x at 1 = run failed)", 6),
        (axes[1], "RMS TVP error / (omega R) vs own 1/30 run  (x = failed)", 7),
    ):
        ax.axvline(1 / 30, color="grey", lw=0.8, ls=":")
        ax.set_xlabel("dt / t_col")
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=size)
    fig.suptitle("Stability: error against dt/t_col per integrator and engine", fontsize=9)
    fig.tight_layout()
    out_dir.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_dir / "stability.png", dpi=120)
    plt.close(fig)
