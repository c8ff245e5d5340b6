"""Stability: where each integrator in each engine stops working, against dt/t_col, stiffness, damping.

Two scans, each run in LIGGGHTS (velocity Verlet), the numpy engine with velocity Verlet and with
Adams-Bashforth 3 (both with the LIGGGHTS law):

- the head-on collision of level 1 for dt/t_col from 1/100 to 1/2, at the scene's eta = 0.22 and at
  extreme damping (eta = 0.9; full set also 0.98), and at an extreme stiffness (k x 400 with the
  scene's dt, i.e. dt/t_col = 20/30): error of e against the closed form;
- the small drum of level 3 at dt/t_col = 1/2, where every engine fails (full set: 1/20 ... 1/2):
  TVP error against the same engine's run at 1/30. The drum errors where the runs succeed are
  information only (no verdict) and are measured by the full set; the quick set keeps the failure.

The linear contact law has one time scale, so stiffness and mass enter only through dt/t_col and
eta: "extreme stiffness" is a point on the dt/t_col axis. A run that fails (NaN, particles lost or
out of the drum, an overlap above 20 % of d, kinetic-energy growth in a dissipative collision) is
reported with verdict ``unstable`` and its reason, never with a number; only the scene's own
dt = t_col/30 is required to be stable (verdict pass/FAIL).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from ..physics import rpm_to_radps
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
    """TVP error against the engine's own 1/30 run, on the level-3 drum.

    The references are level 3's own run folders (``out_dir`` is ``<out>/level4/drums``, level 3
    runs in ``<out>/level3``): after level 3 they are finished and are not run again; with level 4
    alone they are run there once.
    """
    out_dir = Path(out_dir)
    base = statistics_scene(quick)
    level3 = out_dir.parent.parent / "level3"
    refs = {
        "liggghts": drum_run(base, level3 / "liggghts", "liggghts"),
        "numpy": drum_run(base, level3 / "numpy", "numpy"),
    }
    # quick: the failure at 1/2 only (its 1/5 point cost three drums, ~12 CPU s, for information records)
    fracs = [1 / 2] if quick else [1 / 20, 1 / 10, 1 / 5, 1 / 3, 1 / 2]
    recs, curves = [], {}
    wr = rpm_to_radps(base.drum.rpm) * 0.5 * base.drum.diameter_m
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
    _chart(out_dir, c1, c2, _noise_floor(r2))
    return r1 + r2


# ---- the chart -------------------------------------------------------------------------------------

NOISE_CASE = "stability TVP, noise floor"
_FRACTION_TICKS = (1 / 100, 1 / 50, 1 / 30, 1 / 10, 1 / 5, 1 / 3, 1 / 2)
_MARKERS = {"LIGGGHTS": "o", "numpy Verlet": "s", "numpy AB3": "^"}
_ETA_COLOURS = {0.22: "black", 0.9: "tab:blue", 0.98: "tab:red"}


def _noise_floor(recs) -> float:
    for r in recs:
        case = r.case if isinstance(r, Record) else r.get("case")
        if case == NOISE_CASE:
            v = r.liggghts if isinstance(r, Record) else r.get("liggghts")
            return float(v) if v is not None else math.nan
    return math.nan


def curves_from_records(recs: list[dict]) -> tuple[dict, dict, float]:
    """The chart's curves back from ``crosscheck.json``'s records: ``(c1, c2, noise_floor)``.

    ``c1`` maps ``(eta, engine label)`` to ``(dt/t_col list, relative error of e, failures)``, ``c2``
    maps an engine label to the same for the RMS TVP error over ωR; the dt/t_col is read from each
    record's quantity (``... at dt/t_col = 0.0333``).
    """
    c1: dict = {}
    c2: dict = {}
    for r in recs:
        case, q = r.get("case", ""), r.get("quantity", "")
        m = re.search(r"at dt/t_col = ([0-9.]+)$", q)
        if not m or not case.startswith("stability "):
            continue
        frac = float(m.group(1))
        value = r.get("liggghts") if r.get("liggghts") is not None else r.get("numpy")
        why = r.get("detail", "") if r.get("verdict") == UNSTABLE else None
        me = re.match(r"stability e, eta = ([0-9.]+), (.+)$", case)
        mt = re.match(r"stability TVP, (.+)$", case)
        if me:
            key, store = (float(me.group(1)), me.group(2)), c1
        elif mt and mt.group(1) != "noise floor":
            key, store = mt.group(1), c2
        else:
            continue
        xs, ys, fails = store.setdefault(key, ([], [], []))
        xs.append(frac)
        ys.append(math.nan if value is None else float(value))
        fails.append(why)
    return c1, c2, _noise_floor(recs)


def chart_from_json(crosscheck_json: str | Path, out_dir: str | Path | None = None) -> list[Path]:
    """Draw ``stability.png``/``.svg`` again from a ``crosscheck.json`` (no run): beside it by default."""
    import json

    path = Path(crosscheck_json)
    data = json.loads(path.read_text())
    c1, c2, floor = curves_from_records(data["records"])
    out = Path(out_dir) if out_dir is not None else path.parent
    return _chart(out, c1, c2, floor)


def _dt_axis(ax, fs) -> None:
    from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator

    ax.set_xscale("log")
    ax.xaxis.set_major_locator(FixedLocator(_FRACTION_TICKS))
    ax.set_xticklabels([f"1/{round(1 / f)}" for f in _FRACTION_TICKS])
    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlim(0.008, 0.75)
    ax.axvline(1 / 30, color="0.5", lw=0.8, ls=":", label="the scene's dt = t_col/30")
    ax.set_xlabel(fs.axis_label("dt_over_t_col"))


def _curve(ax, xs, ys, fails, *, marker: str, colour: str, label: str, fail_y: float, open_marker: bool) -> None:
    """One integrator's error against dt/t_col; failed runs as crosses at ``fail_y`` (the "failed" row)."""
    ok = [(x, abs(y)) for x, y, f in zip(xs, ys, fails) if not f and math.isfinite(y)]
    ax.plot(
        [p[0] for p in ok],
        [max(p[1], 1e-6) for p in ok],
        marker + "-",
        color=colour,
        ms=7 if open_marker else 4,
        mfc="none" if open_marker else colour,
        lw=0.9,
        label=label,
    )
    bad = [x for x, f in zip(xs, fails) if f]
    if bad:
        ax.plot(bad, [fail_y] * len(bad), "x", color=colour, ms=8, mew=1.6)


_FAIL_STEP = 1.3


def _fail_row(ax, y: float) -> None:
    ax.axhline(y / 1.6, color="0.8", lw=0.6)
    ax.text(0.009, y, "run failed", va="bottom", ha="left", fontsize=7, color="0.3")


def _chart(out_dir: Path, c1: dict, c2: dict, floor: float = math.nan) -> list[Path]:
    """Left: |relative error of e| of the head-on collision against dt/t_col (colour: damping eta,
    marker: engine and integrator; LIGGGHTS open, so the numpy Verlet points it covers show).
    Right: the drum's RMS TVP error against its own 1/30 run in units of the noise floor (two
    runs at 1/30 that differ only by chaos), on a log axis: below 1 is not resolved; the right-hand
    axis gives the same in ωR. Failed runs are crosses in a "run failed" row above the data."""
    from .. import figstyle as fs

    fig, axes = fs.subplots(1, 2, figsize=(11, 4.6))
    fail_e = 20.0
    for k, ((eta, label), curve) in enumerate(sorted(c1.items())):
        _curve(
            axes[0],
            *curve,
            marker=_MARKERS.get(label, "o"),
            colour=_ETA_COLOURS.get(eta, "tab:gray"),
            label=f"{label}, η = {eta:g}",
            fail_y=fail_e * _FAIL_STEP**k,  # one row per curve: crosses at the same dt stay apart
            open_marker=label == "LIGGGHTS",
        )
    axes[0].set_yscale("log")
    axes[0].set_ylim(5e-5, fail_e * _FAIL_STEP ** len(c1) * 1.5)
    _fail_row(axes[0], fail_e)
    axes[0].set_ylabel(r"$|e - e_{closed}|/e_{closed}$, head-on collision")
    axes[0].set_title("restitution coefficient e against the closed form")
    unit = floor if math.isfinite(floor) and floor > 0 else 1.0
    fail_t = 30.0
    for k, (label, (xs, ys, fails)) in enumerate(c2.items()):
        _curve(
            axes[1],
            xs,
            [y / unit for y in ys],
            fails,
            marker=_MARKERS.get(label, "o"),
            colour={"LIGGGHTS": "black", "numpy Verlet": "tab:blue", "numpy AB3": "tab:orange"}.get(label, "tab:gray"),
            label=label,
            fail_y=fail_t * _FAIL_STEP**k,
            open_marker=label == "LIGGGHTS",
        )
    axes[1].set_yscale("log")
    axes[1].set_ylim(0.3, fail_t * _FAIL_STEP ** len(c2) * 1.5)
    _fail_row(axes[1], fail_t)
    if unit != 1.0:
        axes[1].axhspan(0.3, 1.0, color="0.9", zorder=0, label="below the noise floor: not resolved")
        axes[1].axhline(1.0, color="0.4", lw=0.9, ls="--", label=f"noise floor = {floor:.3f} ωR")
        axes[1].set_ylabel("RMS TVP error against the own 1/30 run / noise floor")
        sec = axes[1].secondary_yaxis("right", functions=(lambda v: v * unit, lambda v: v / unit))
        sec.set_ylabel(r"RMS TVP error / $\omega R$")
    else:
        axes[1].set_ylabel(r"RMS TVP error against the own 1/30 run / $\omega R$")
    axes[1].set_title("small drum: TVP against the same engine at dt = t_col/30")
    for ax in axes:
        _dt_axis(ax, fs)
        fs.legend_below([ax], ncol=2, offset=-0.15)
    fig.suptitle("Stability: error against dt/t_col per integrator and engine", fontsize=10)
    out_dir = Path(out_dir)
    return fs.save(fig, out_dir / "stability.png")
