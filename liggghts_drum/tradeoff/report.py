"""The study's table (CSV), Pareto fronts and charts."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .. import data
from ..analysis.io import AnalysisFolder
from ..io import read_json, write_json
from ..runfolder import RunFolder
from ..sweep import Workspace
from .metrics import ALPHA, QUANTITIES, agrees, compare, load_point, matched_bins, point_result, tolerance_needed
from .runner import STUDY_JSON
from .study import POINTS, RESEED_SUFFIX, point_folder

QUANTITY_LABEL = {
    "tvp": "TVP v_t(r): RMS Δ / ωR",
    "spin": "spin(r): RMS Δ / Ω",
    "theta": "θ: |Δθ| / θ",
    "wall": "wall ratios: RMS Δ",
}
COST_COLUMNS = (
    "n_particles",
    "simulated_s",
    "cpu_s",
    "wall_s",
    "particle_steps",
    "cpu_s_per_sim_s",
    "particle_steps_per_sim_s",
    "particle_steps_per_cpu_s",
)
METRIC_COLUMNS = (
    "n",
    "n_eff",
    "chi2",
    "chi2_red",
    "chi2_eff",
    "p",
    "max_abs_z",
    "rms_rel",
    "sigma_rel",
    "agrees",
    "tol_needed",
    "agrees_calibrated",
    "pareto",
)


def pareto_front(costs: Sequence[float], errors: Sequence[float]) -> list[bool]:
    """True for the points no other point beats on both cost and error (lower is better).

    A point is dominated when another has cost ≤ and error ≤ with at least one strictly lower.
    Points with a non-finite cost or error are never on the front.
    """
    pts = [(c, e) for c, e in zip(costs, errors)]
    ok = [math.isfinite(c) and math.isfinite(e) for c, e in pts]
    front = []
    for i, (c, e) in enumerate(pts):
        if not ok[i]:
            front.append(False)
            continue
        dominated = any(
            ok[j] and cj <= c and ej <= e and (cj < c or ej < e) for j, (cj, ej) in enumerate(pts) if j != i
        )
        front.append(not dominated)
    return front


def table(study_dir: str | Path, *, min_count_fraction: float = 0.05) -> list[dict]:
    """One row per variant of ``study.json``: cost, speed-up and every quantity's error metrics."""
    root = Path(study_dir)
    study = read_json(root / STUDY_JSON)
    if not study:
        return []
    ws = Workspace(root)
    variants = study["variants"]
    ref_v = next((v for v in variants if v["knob"] == "reference"), None)
    ref = load_point(ws.point_dir(ref_v["digest"])) if ref_v else None
    rows = []
    for v in variants:
        status, reason = ws.status(v["digest"])
        res = load_point(ws.point_dir(v["digest"])) if status == "done" else None
        row = {
            "variant": v["name"],
            "knob": v["knob"],
            "setting": v["setting"],
            "digest": v["digest"],
            "params": v.get("params", {}),
            "status": status if res or status != "done" else "not averaged",
            "reason": reason,
        }
        if res is not None:
            row.update({k: res.cost.get(k, math.nan) for k in COST_COLUMNS})
            # every claim quantity with its block error: the campaign's adequacy rule reads the bias
            from ..check import claim_quantities, result_of

            r_obj = result_of(ws.point_dir(v["digest"]))
            row["quantities"] = claim_quantities(r_obj) if r_obj is not None else {}
        if res is not None and ref is not None:
            rc = ref.cost
            row["speedup_cpu"] = rc["cpu_s_per_sim_s"] / res.cost["cpu_s_per_sim_s"]
            row["speedup_particle_steps"] = rc["particle_steps_per_sim_s"] / res.cost["particle_steps_per_sim_s"]
            if v["knob"] != "reference":
                for q, m in compare(res, ref, min_count_fraction=min_count_fraction).items():
                    m["agrees"] = agrees(m)
                    m["tol_needed"] = tolerance_needed(m)
                    row.update({f"{q}_{k}": val for k, val in m.items()})
        rows.append(row)
    cal = calibration(rows)
    for r in rows:
        for q in QUANTITIES:
            if f"{q}_tol_needed" in r:
                t = r[f"{q}_tol_needed"]
                r[f"{q}_agrees_calibrated"] = bool(math.isfinite(t) and t <= max(1.0, cal.get(q, 1.0)))
    for q in QUANTITIES:
        cand = [r for r in rows if f"{q}_rms_rel" in r]
        front = pareto_front([r["cpu_s_per_sim_s"] for r in cand], [r[f"{q}_rms_rel"] for r in cand])
        for r, f in zip(cand, front):
            r[f"{q}_pareto"] = f
    return rows


NULL_KNOBS = ("replicate", "skin", "dump", "window", "ranks")


def calibration(rows: list[dict]) -> dict[str, float]:
    """Per quantity, the widening of the block errors the null tests need: the largest
    ``tol_needed`` among the rows of ``NULL_KNOBS`` (knobs that leave the equations of motion alone:
    another seed, neighbour skin, dump interval, averaging window, MPI ranks; in LIGGGHTS a skin
    or rank change only reorders floating-point sums, so the run is another sample of the same
    flow), at least 1. Block errors that describe the run-to-run scatter give about 1."""
    out = {}
    for q in QUANTITIES:
        ts = [
            r[f"{q}_tol_needed"]
            for r in rows
            if r.get("knob") in NULL_KNOBS and f"{q}_tol_needed" in r and math.isfinite(r[f"{q}_tol_needed"])
        ]
        out[q] = max([1.0] + ts) if ts else math.nan
    return out


def columns() -> list[str]:
    cols = ["variant", "knob", "setting", "status", *COST_COLUMNS, "speedup_cpu", "speedup_particle_steps"]
    cols += [f"{q}_{k}" for q in QUANTITIES for k in METRIC_COLUMNS]
    return cols + ["digest", "reason"]


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.5g}"
    return "" if v is None else str(v)


def write_csv(rows: list[dict], path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        cols = columns()
        w.writerow(cols)
        for r in rows:
            w.writerow([_fmt(r.get(c)) for c in cols])
    return path


def markdown(rows: list[dict]) -> str:
    """A compact Markdown table (for docs/tradeoff.md).

    For each quantity: the widening of the combined error bars needed for the difference to be
    consistent (``tol_needed``; ≤ 1 is within the error bars), bold when on that quantity's Pareto front.
    """
    cal = calibration(rows)
    head = (
        "| variant | knob | CPU s / sim s | speed-up CPU | speed-up p-steps | TVP RMS Δ/ωR | tol. TVP | tol. spin "
        "| tol. θ | tol. wall | within block-error bars | within calibrated bars |"
    )
    lines = [head, "|" + "|".join(["---"] * 12) + "|"]

    def tol(r, q):
        t = r.get(f"{q}_tol_needed")
        if t is None or not math.isfinite(t):
            return "—"
        b = "**" if r.get(f"{q}_pareto") else ""
        return f"{b}{t:.2f}{b}"

    for r in rows:
        if "cpu_s_per_sim_s" not in r:
            lines.append(f"| {r['variant']} | {r['knob']} | {r['status']} | | | | | | | | | |")
            continue

        def verdict(key, r=r):
            if "tvp_tol_needed" not in r:
                return "—"
            bad = [q for q in QUANTITIES if not r.get(f"{q}_{key}")]
            return "all" if not bad else ("none" if len(bad) == len(QUANTITIES) else "not " + ", ".join(bad))

        lines.append(
            f"| {r['variant']} | {r['knob']} | {r['cpu_s_per_sim_s']:.3g} | {r.get('speedup_cpu', math.nan):.2f} | "
            f"{r.get('speedup_particle_steps', math.nan):.2f} | {_fmt(r.get('tvp_rms_rel'))} | {tol(r, 'tvp')} | "
            f"{tol(r, 'spin')} | {tol(r, 'theta')} | {tol(r, 'wall')} | {verdict('agrees')} | "
            f"{verdict('agrees_calibrated')} |"
        )
    lines.append("")
    lines.append(
        "calibration (largest tol. among the null tests "
        + "/".join(NULL_KNOBS)
        + ", at least 1): "
        + ", ".join(f"{q} {v:.2f}" for q, v in cal.items() if math.isfinite(v))
    )
    return "\n".join(lines) + "\n"


def charts(rows: list[dict], out_dir: str | Path, *, title: str = "") -> list[Path]:
    """Error against cost for each quantity, Pareto front joined; filled = agrees within the error bars.

    Each point's bar is the median combined block error of its comparison (``sigma_rel``), so a
    difference below it is noise. One legend below the panels. Written as PNG and SVG.
    """
    from .. import figstyle as fs

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = fs.subplots(2, 2, figsize=(11, 8.5))
    for ax, q in zip(axes.flat, QUANTITIES):
        pts = [r for r in rows if f"{q}_rms_rel" in r and math.isfinite(r.get(f"{q}_rms_rel", math.nan))]
        ref = next((r for r in rows if r["knob"] == "reference" and "cpu_s_per_sim_s" in r), None)
        for r in pts:
            ok = r.get(f"{q}_agrees_calibrated")
            y, sig = r[f"{q}_rms_rel"], r.get(f"{q}_sigma_rel", math.nan)
            if math.isfinite(sig) and sig > 0:  # clipped above zero on the log axis
                ax.errorbar(
                    r["cpu_s_per_sim_s"], y, yerr=[[min(sig, 0.9 * y)], [sig]], fmt="none", ecolor="0.6", lw=0.8
                )
            ax.scatter(
                r["cpu_s_per_sim_s"],
                y,
                s=40,
                zorder=3,
                facecolors="C1" if ok else "none",
                edgecolors="C1" if ok else "C4",
            )
        front = sorted((r for r in pts if r.get(f"{q}_pareto")), key=lambda r: r["cpu_s_per_sim_s"])
        if front:
            ax.step(
                [r["cpu_s_per_sim_s"] for r in front],
                [r[f"{q}_rms_rel"] for r in front],
                where="post",
                color="C2",
                lw=1.5,
                label="Pareto front",
                zorder=2,
            )
        rep = next((r for r in pts if r["knob"] == "replicate"), None)
        if rep:
            ax.axhline(rep[f"{q}_rms_rel"], color="grey", ls=":", lw=1, label="replicate (noise floor)")
        if ref:
            ax.axvline(ref["cpu_s_per_sim_s"], color="grey", ls="--", lw=1, label="reference cost")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(fs.axis_label("cpu_s_per_sim_s"))
        ax.set_ylabel(QUANTITY_LABEL[q])
        ax.grid(True, which="both", alpha=0.3)
        fs.annotate_apart(
            ax, [r["cpu_s_per_sim_s"] for r in pts], [r[f"{q}_rms_rel"] for r in pts], [r["variant"] for r in pts]
        )
    handles = {}
    for ax in axes.flat:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    from matplotlib.lines import Line2D

    for lab, face, edge in (("agrees (calibrated error bars)", "C1", "C1"), ("does not agree", "none", "C4")):
        handles[lab] = Line2D([], [], ls="none", marker="o", ms=7, mfc=face, mec=edge)
    handles["bar: median combined block error"] = Line2D([], [], color="0.6", lw=0.8, marker="|", ms=8)
    fig.legend(handles.values(), handles.keys(), loc="lower center", ncol=len(handles), bbox_to_anchor=(0.5, -0.01))
    fig.suptitle(
        (title + ": " if title else "") + f"error against cost (filled: agrees within the combined "
        f"error bars widened by the null tests' calibration, χ² p ≥ {ALPHA}; open: does not)",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return fs.save(fig, out / "tradeoff_pareto.png")


def profile_charts(
    study_dir: str | Path, rows: list[dict], out_dir: str | Path, *, title: str = "", min_count_fraction: float = 0.05
) -> list[Path]:
    """The profiles themselves: TVP, its difference from the reference, and spin, for every finished variant.

    The error-against-cost chart condenses each profile to one number; this one shows where along
    the radius a variant departs, against the reference's ±1σ band (block errors); each variant's
    own block errors are its bars. Written as PNG and SVG, one legend below the panels.
    """
    ws = Workspace(Path(study_dir))
    points = {}
    for r in rows:
        if r.get("status") == "done":
            p = load_point(ws.point_dir(r["digest"]))
            if p is not None:
                points[r["variant"]] = (r, p)
    return _profile_chart(points, out_dir, title=title, min_count_fraction=min_count_fraction)


def _profile_chart(points: dict, out_dir: str | Path, *, title: str, min_count_fraction: float) -> list[Path]:
    """:func:`profile_charts` from ``{variant: (row, PointResult)}``."""
    from .. import figstyle as fs

    ref = next(((r, p) for r, p in points.values() if r["knob"] == "reference"), None)
    if ref is None:
        return []
    _, rp = ref
    keep = rp.count >= min_count_fraction * np.nanmax(rp.count)
    scale_v, scale_w = rp.wall_speed_mps, rp.omega_radps
    x = rp.r_m[keep] * 1e3
    fig, axes = fs.subplots(1, 3, figsize=(15, 5.2))
    ax_v, ax_d, ax_s = axes
    for ax, y, e, s in ((ax_v, rp.v_t, rp.v_t_err, scale_v), (ax_s, rp.spin, rp.spin_err, scale_w)):
        ax.fill_between(x, (y - e)[keep] / s, (y + e)[keep] / s, color="k", alpha=0.2, lw=0)
        ax.plot(x, y[keep] / s, color="k", lw=2, label="reference" if ax is ax_v else None)
    ax_d.fill_between(
        x, -rp.v_t_err[keep] / scale_v, rp.v_t_err[keep] / scale_v, color="k", alpha=0.2, lw=0, label="reference ±1σ"
    )
    ax_d.axhline(0, color="k", lw=1)

    def is_repeat(name: str, r: dict) -> bool:  # a replicate of the reference, or another seed of a variant
        return r["knob"] == "replicate" or name.endswith(RESEED_SUFFIX)

    dotted = False
    bars = dict(elinewidth=0.5, capsize=0, lw=1)
    for i, (name, (r, p)) in enumerate((n, v) for n, v in points.items() if v[0]["knob"] != "reference"):
        color = fs.COLOURS[1 + i % (len(fs.COLOURS) - 1)]
        ls = ":" if is_repeat(name, r) else "-"
        dotted |= ls == ":"
        k = p.count >= min_count_fraction * np.nanmax(p.count)
        ax_v.errorbar(
            p.r_m[k] * 1e3,
            p.v_t[k] / scale_v,
            np.nan_to_num(p.v_t_err[k] / scale_v),
            color=color,
            ls=ls,
            label=name,
            **bars,
        )
        ax_s.errorbar(
            p.r_m[k] * 1e3, p.spin[k] / scale_w, np.nan_to_num(p.spin_err[k] / scale_w), color=color, ls=ls, **bars
        )
        iv, ir = matched_bins(p, rp, min_count_fraction)  # the slices the TVP metric compares
        if iv.size:
            ax_d.errorbar(
                rp.r_m[ir] * 1e3,
                (p.v_t[iv] - rp.v_t[ir]) / scale_v,
                np.nan_to_num(p.v_t_err[iv] / scale_v),
                color=color,
                ls=ls,
                **bars,
            )
    ax_v.set_ylabel(r"tangential velocity $v_t/\omega R$ (positive downslope)")
    ax_d.set_ylabel(r"difference from the reference $(v_t - v_{t,ref})/\omega R$")
    ax_s.set_ylabel(r"spin $\omega_z/\Omega$")
    for ax in axes:
        ax.set_xlabel(fs.axis_label("r_mm"))
        ax.grid(True, alpha=0.3)
    fs.legend_below([ax_d, ax_v], ncol=6, offset=-0.13)
    fig.suptitle(
        (title + ": " if title else "") + "profiles of every finished variant against the reference "
        "(grey: reference ±1σ block error; bars: the variant's block errors"
        + ("; dotted: another seed or a replicate)" if dotted else ")"),
        fontsize=10,
    )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return fs.save(fig, out / "tradeoff_profiles.png")


def portable(path: str | Path) -> str:
    """``path`` as a published record names it: relative to the working directory or the checkout
    (``docs/tradeoff/<study>``), never an absolute path of this machine (records outlive it)."""
    p = Path(path).resolve()
    for base in (Path.cwd().resolve(), data.studies_dir().resolve().parent.parent):
        try:
            return str(p.relative_to(base))
        except ValueError:
            pass
    parts = p.parts
    for i in range(len(parts) - 1):  # a study folder in some other checkout: keep the layout from docs/ on
        if parts[i : i + 2] == ("docs", "tradeoff"):
            return str(Path(*parts[i:]))
    return p.name


def figure_list(paths) -> list[str]:
    """The ``figures`` of a ``tradeoff.json``: every chart file written (PNG and SVG), by
    :func:`portable` path, sorted."""
    return sorted(portable(p) for p in paths)


def rerender(published_dir: str | Path, out_dir: str | Path | None = None) -> list[Path]:
    """Draw a published study's charts again from what it ships (no run folders needed).

    ``tradeoff_pareto`` from the rows of ``tradeoff.json``; ``tradeoff_profiles`` from the variants'
    analyses under ``points/`` when the study keeps them (:func:`liggghts_drum.tradeoff.cli.publish`).
    Written to ``out_dir`` (default: the study's ``figures/``), PNG and SVG; drawn into the study's
    own ``figures/``, they are listed in its ``tradeoff.json`` (``figures``, :func:`figure_list`).
    """
    from ..data import STUDY_FILE

    root = Path(published_dir)
    study = read_json(root / STUDY_FILE) or {}
    rows = study.get("rows") or []
    design = study.get("design") or ("quick" if study.get("quick") else "full")
    title = f"{study.get('scene', root.name)} ({design} design)"
    out = Path(out_dir) if out_dir is not None else root / "figures"
    written = charts(rows, out, title=title) if any("tvp_rms_rel" in r for r in rows) else []
    points = {}
    for r in rows:
        d = root / POINTS / point_folder(r["variant"])
        record = read_json(d / "record.json") or {}
        cost = record.get("cost") or {}
        run = {"derived": record.get("derived") or {}, "np": record.get("np", 1), **cost}
        p = point_result(AnalysisFolder(d).read_summary() or {}, AnalysisFolder(d).profile_file, run)
        if p is not None:
            points[r["variant"]] = (r, p)
    if points:
        written += _profile_chart(points, out, title=title, min_count_fraction=0.05)
    if study and out.resolve() == (root / "figures").resolve():
        study["figures"] = figure_list(written)
        write_json(root / STUDY_FILE, study)
    return written


def values_markdown(study_dir: str | Path, rows: list[dict]) -> str:
    """The measured values behind the verdicts, one line per finished variant (from its summary.json).

    θ, the wall-contact ratios, the Nakagawa fit with Ω̂ fixed (r0, V_m) and the regime, each
    ± its block error, so a reader sees how large a difference the verdicts are about.
    """
    ws = Workspace(study_dir)
    lines = [
        "| variant | θ (°) | wall velocity ratio | wall spin / Ω | r0 (mm) | V_m (m/s) | regime | steady frames |",
        "|" + "|".join(["---"] * 8) + "|",
    ]

    def pm(v, e, scale=1.0, digits=3):
        if v is None or not math.isfinite(float(v)):
            return ""
        e = float(e) if e is not None and math.isfinite(float(e)) else math.nan
        return (
            f"{float(v) * scale:.{digits}f} ± {e * scale:.{digits}f}"
            if math.isfinite(e)
            else f"{float(v) * scale:.{digits}f}"
        )

    for r in rows:
        if r.get("status") != "done":
            continue
        s = read_json(RunFolder(ws.point_dir(r["digest"])).summary_file) or {}
        if not s.get("averaged"):
            continue
        w = s.get("wall") or {}
        nk = (s.get("nakagawa") or {}).get("omega_fixed") or {}
        lines.append(
            f"| {r['variant']} | {pm(s.get('angle_of_repose_deg'), s.get('angle_of_repose_err_deg'), digits=2)} | "
            f"{pm(w.get('velocity_ratio'), w.get('velocity_ratio_err'), digits=4)} | "
            f"{pm(w.get('spin_over_omega'), w.get('spin_over_omega_err'), digits=2)} | "
            f"{pm(nk.get('r0_m'), nk.get('r0_err_m'), 1e3, 1) if nk.get('ok') else ''} | "
            f"{pm(nk.get('vm_mps'), nk.get('vm_err_mps')) if nk.get('ok') else ''} | {s.get('regime', '')} | "
            f"{s.get('n_frames', '')} |"
        )
    return "\n".join(lines) + "\n"
