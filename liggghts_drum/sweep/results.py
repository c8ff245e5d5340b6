"""A sweep's results: ``summary.csv`` (one row per point) and figures in the paper's style.

* ``summary.csv``: point digest, name, status, reason, series, the swept parameters, every scalar
  quantity of ``analysis/summary.json`` (nested keys dotted: ``wall.velocity_ratio``,
  ``nakagawa.omega_fixed.r0_m``; lists as ``key[0]``, ``key[1]``), and the cost: ``cpu_s``
  and ``wall_s`` of the simulation (``run.json``), ``point_cpu_s`` / ``point_wall_s`` of every
  attempt including the analysis (``point.json``), ``particle_steps``.
* ``figures/<series>_wall.png`` (and ``.svg``): wall-contact velocity and spin ratios, with their
  errors, against the series' swept parameter, one line per combination of the other swept keys
  (the paper's Figs. 9 and 12; the paper's 0.97 line with the paper's drum and speed).
* ``figures/<series>_tvp.png`` (and ``.svg``): the series' TVPs with their errors overlaid with
  ``-Ω r`` (Figs. 5, 7, 10, 11).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from ..io import atomic_write_text, read_json
from ..physics import rpm_to_radps
from ..runfolder import RunFolder
from .spec import is_number
from .workspace import Workspace

LEAD = ("digest", "name", "status", "reason", "series")
COST = ("engine", "n_particles", "cpu_s", "wall_s", "point_cpu_s", "point_wall_s", "particle_steps")
SUMMARY_FIRST = (
    "angle_of_repose_deg",
    "angle_of_repose_err_deg",
    "r_s_m",
    "fill_level",
    "n_frames",
    "steady_from_step",
    "regime",
    "mellmann_mu_w_crit",
)
_SKIP = ("inputs", "figures")


def flatten_summary(summary: dict, prefix: str = "") -> dict:
    """Scalar quantities of a summary as ``{dotted.key: value}`` (prose and the dump list left out)."""
    out = {}
    for key, value in summary.items():
        if not prefix and key in _SKIP:
            continue
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten_summary(value, name + "."))
        elif isinstance(value, list):
            if all(v is None or isinstance(v, (int, float)) for v in value) and len(value) <= 4:
                out.update({f"{name}[{i}]": v for i, v in enumerate(value)})
        elif isinstance(value, str) and len(value) > 60:
            continue
        else:
            out[name] = value
    return out


def point_row(ws: Workspace, entry: dict) -> dict:
    d = ws.point_dir(entry["digest"])
    run = RunFolder(d).record() or {}
    point = read_json(d / "point.json") or {}
    summary = read_json(RunFolder(d).summary_file) or {}
    row = {
        "digest": entry["digest"],
        "name": entry["name"],
        "status": entry.get("status", ""),
        "reason": entry.get("reason", ""),
        "series": ";".join(entry.get("series", [])),
    }
    row.update({k: v for k, v in entry.get("params", {}).items() if k != "name"})
    row.update(flatten_summary(summary))
    row.update(
        engine=run.get("engine", (run.get("scene") or {}).get("engine", {}).get("name")),
        n_particles=(run.get("derived") or {}).get("n_particles"),
        cpu_s=run.get("cpu_s"),
        wall_s=run.get("wall_s"),
        point_cpu_s=point.get("cpu_s_total"),
        point_wall_s=point.get("wall_s_total"),
        particle_steps=run.get("particle_steps"),
    )
    return row


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.9g}"
    return str(v)


def write_summary_csv(ws: Workspace, index: dict | None = None) -> Path:
    """One row per point of the workspace index."""
    index = index or ws.read_index()
    rows = [point_row(ws, e) for e in index["points"]]
    params = list(dict.fromkeys(k for e in index["points"] for k in e.get("params", {}) if k != "name"))
    quantities = list(
        dict.fromkeys(
            [k for k in SUMMARY_FIRST if any(k in r for r in rows)]
            + [k for r in rows for k in r if k not in LEAD and k not in params and k not in COST]
        )
    )
    header = list(LEAD) + params + quantities + list(COST)
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(header)
    for r in rows:
        w.writerow([_cell(r.get(k)) for k in header])
    return atomic_write_text(ws.root / "summary.csv", buf.getvalue())


# ---- figures ---------------------------------------------------------------------------------------


def _label(params: dict, keys) -> str:
    """A legend entry for a group of points: each setting as ``symbol = value`` (figstyle's labels)."""
    from .. import figstyle as fs

    return ", ".join(fs.value_label(k, params[k]) for k in keys if k in params) or "all points"


def _series_points(index: dict, name: str) -> list[dict]:
    return [e for e in index["points"] if name in e.get("series", [])]


def write_figures(ws: Workspace, index: dict | None = None) -> list[Path]:
    """Draw the sweep figures for every series of the index; returns the files written (PNG and SVG).

    Axes carry each swept key's name, symbol and unit (:func:`liggghts_drum.figstyle.axis_label`),
    every point its block-averaged error bar, and legends sit below the axes. With the paper's drum
    and speed the wall chart has the paper's 0.97 rigid-rotation ratio (Fig. 9).
    """
    from .. import figstyle as fs
    from ..analysis.io import AnalysisFolder, read_table

    index = index or ws.read_index()
    out = ws.root / "figures"
    out.mkdir(exist_ok=True)
    written = []
    for series in index["series"]:
        pts = [
            e
            for e in _series_points(index, series["name"])
            if RunFolder(ws.point_dir(e["digest"])).summary_file.exists()
        ]
        if not pts:
            continue
        swept = [k for k in series.get("swept", []) if k != "name"]
        numeric = [k for k in swept if all(is_number(e["params"].get(k)) for e in pts)]
        x = series.get("figures_x") or (numeric[0] if numeric else None)
        others = [k for k in swept if k != x]
        groups: dict[str, list[dict]] = {}
        for e in pts:
            groups.setdefault(_label(e["params"], others), []).append(e)
        summaries = {e["digest"]: read_json(RunFolder(ws.point_dir(e["digest"])).summary_file) or {} for e in pts}
        paper = any(
            fs.is_paper_geometry((s.get("inputs") or {}).get("drum_diameter_m"), (s.get("inputs") or {}).get("rpm"))
            for s in summaries.values()
        )
        # ---- wall ratios against x (Figs. 9, 12)
        if x is not None and x in numeric:
            fig, axes = fs.subplots(1, 2, figsize=(9, 3.6))
            for (label, members), marker, colour in zip(groups.items(), fs.MARKERS, fs.COLOURS):
                members = sorted(members, key=lambda e: e["params"][x])
                xs = [e["params"][x] for e in members]
                for ax, q in zip(axes, ("velocity_ratio", "spin_ratio")):
                    w = [summaries[e["digest"]].get("wall") or {} for e in members]
                    ys = [_num(v.get(q)) for v in w]
                    es = [_num(v.get(q + "_err"), 0.0) for v in w]
                    ax.errorbar(
                        xs,
                        ys,
                        yerr=es,
                        fmt=marker + "-",
                        ms=4,
                        mfc="none",
                        capsize=2,
                        color=colour,
                        label=label if ax is axes[0] else None,
                    )
            rigid = [_num((s.get("wall") or {}).get("velocity_ratio_rigid")) for s in summaries.values()]
            rigid = [r for r in rigid if math.isfinite(r)]
            if rigid:
                axes[0].axhline(
                    sum(rigid) / len(rigid),
                    color="0.5",
                    ls=":",
                    lw=0.9,
                    label="rigid rotation of the wall layer (ours)",
                )
            if paper:
                r97 = fs.paper_value("F9.rolling_0.97")
                fs.paper_hline(axes[0], r97, f"paper (Fig. 9): rolling bed, {r97:g}")
            axes[0].set_ylabel(fs.axis_label("wall.velocity_ratio"))
            axes[1].set_ylabel(fs.axis_label("wall.spin_ratio"))
            for ax in axes:
                ax.set_xlabel(fs.axis_label(x))
            fs.legend_below(list(axes), ncol=3)
            written += _save(
                fig, f"{series['name']}: particles in contact with the wall", out / f"{series['name']}_wall.png"
            )
        # ---- TVPs overlaid (Figs. 5, 7, 10, 11)
        fig, axes = fs.subplots(1, len(groups), figsize=(4.6 * len(groups), 4.0), squeeze=False)
        for ax, (label, members) in zip(axes[0], groups.items()):
            if x is not None:
                members = sorted(members, key=lambda e: (str(type(e["params"].get(x))), e["params"].get(x)))
            omega, r_max = None, 0.0
            for e, marker, colour in zip(members, fs.MARKERS * 4, fs.COLOURS * 4):
                prof = AnalysisFolder(RunFolder(ws.point_dir(e["digest"])).analysis_dir).profile_file
                if not prof.exists() or prof.stat().st_size == 0:
                    continue
                P = read_table(prof)
                if len(P.get("r_m", [])) == 0:
                    continue
                tag = fs.value_label(x, e["params"][x]) if x in e["params"] else e["name"]
                fs.profile_errorbar(
                    ax, P["r_m"], P["v_t_mps"], P["v_t_err_mps"], colour=colour, marker=marker, label=tag
                )
                rpm = (summaries[e["digest"]].get("inputs") or {}).get("rpm")
                omega = rpm_to_radps(abs(rpm)) if rpm else omega
                r_max = max(r_max, float(max(P["r_m"])))
            if omega:
                fs.rigid_rotation(ax, omega, r_max)
            ax.axhline(0, color="0.85", lw=0.6, zorder=0)
            ax.set_xlabel(fs.axis_label("r_mm"))
            ax.set_ylabel(fs.axis_label("v_t_mps"))
            ax.set_title(label)
            fs.legend_below([ax], ncol=2)
        written += _save(fig, f"{series['name']}: tangential velocity profiles", out / f"{series['name']}_tvp.png")
    return written


def _save(fig, title: str, path: Path) -> list[Path]:
    from .. import figstyle as fs

    fig.suptitle(title, fontsize=9)
    return fs.save(fig, path)


def _num(v, default=math.nan) -> float:
    return float(v) if is_number(v) else default


def collect(ws: Workspace) -> dict:
    """Refresh the index, write ``summary.csv`` and the figures; returns paths and counts."""
    index = ws.update_index()
    csv_path = write_summary_csv(ws, index)
    figures = write_figures(ws, index)
    counts = {
        s: sum(e["status"] == s for e in index["points"])
        for s in ("done", "failed", "interrupted", "running", "pending")
    }
    return {"summary_csv": csv_path, "figures": figures, "counts": counts, "index": index}
