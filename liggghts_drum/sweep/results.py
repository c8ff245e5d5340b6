"""A sweep's results: ``summary.csv`` (one row per point) and figures in the paper's style.

* ``summary.csv``: point digest, name, status, reason, series, the swept parameters, every scalar
  quantity of ``analysis/summary.json`` (nested keys dotted: ``wall.velocity_ratio``,
  ``nakagawa.omega_fixed.r0_m``; lists as ``key[0]``, ``key[1]``), and the cost: ``cpu_s``
  and ``wall_s`` of the simulation (``run.json``), ``point_cpu_s`` / ``point_wall_s`` of every
  attempt including the analysis (``point.json``), ``particle_steps``.
* ``figures/<series>_wall.png``: wall-contact velocity and spin ratios against the series' swept
  parameter, one line per combination of the other swept keys (the paper's Figs. 9 and 12).
* ``figures/<series>_tvp.png``: the series' TVPs overlaid with ``-Ω r`` (Figs. 5, 7, 10, 11).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from ..io import atomic_write_text, read_json
from ..runfolder import RunFolder
from .spec import format_value, is_number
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
    return ", ".join(f"{k} = {format_value(params[k])}" for k in keys if k in params) or "all"


def _series_points(index: dict, name: str) -> list[dict]:
    return [e for e in index["points"] if name in e.get("series", [])]


def write_figures(ws: Workspace, index: dict | None = None) -> list[Path]:
    """Draw the sweep figures for every series of the index; returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..plots import read_profile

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
        # ---- wall ratios against x (Figs. 9, 12)
        if x is not None and x in numeric:
            fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
            for (label, members), marker in zip(groups.items(), "osD^v<>ph*"):
                members = sorted(members, key=lambda e: e["params"][x])
                xs = [e["params"][x] for e in members]
                for ax, q in zip(axes, ("velocity_ratio", "spin_ratio")):
                    w = [summaries[e["digest"]].get("wall") or {} for e in members]
                    ys = [_num(v.get(q)) for v in w]
                    es = [_num(v.get(q + "_err"), 0.0) for v in w]
                    ax.errorbar(xs, ys, yerr=es, marker=marker, ms=4, mfc="none", capsize=2, label=label)
            rigid = [_num((s.get("wall") or {}).get("velocity_ratio_rigid")) for s in summaries.values()]
            rigid = [r for r in rigid if math.isfinite(r)]
            if rigid:
                axes[0].axhline(sum(rigid) / len(rigid), color="0.5", ls="--", lw=0.8, label="rigid rotation")
            axes[0].set_ylabel("wall-contact tangential velocity / wall speed")
            axes[1].set_ylabel("wall-contact spin speed / wall speed")
            for ax in axes:
                ax.set_xlabel(x)
                ax.legend(fontsize=7)
            written.append(
                _save(fig, f"{series['name']}: particles in contact with the wall", out / f"{series['name']}_wall.png")
            )
        # ---- TVPs overlaid (Figs. 5, 7, 10, 11)
        fig, axes = plt.subplots(1, len(groups), figsize=(4.6 * len(groups), 3.8), squeeze=False)
        for ax, (label, members) in zip(axes[0], groups.items()):
            if x is not None:
                members = sorted(members, key=lambda e: (str(type(e["params"].get(x))), e["params"].get(x)))
            omega, r_max = None, 0.0
            for e in members:
                prof = ws.point_dir(e["digest"]) / "analysis" / "profile.csv"
                if not prof.exists() or prof.stat().st_size == 0:
                    continue
                P = read_profile(prof)
                if len(P.get("r_m", [])) == 0:
                    continue
                tag = f"{x} = {format_value(e['params'][x])}" if x in e["params"] else e["name"]
                ax.plot(P["r_m"] * 1e3, P["v_t_mps"], ".-", ms=3, lw=0.7, label=tag)
                rpm = (summaries[e["digest"]].get("inputs") or {}).get("rpm")
                omega = abs(rpm) * math.pi / 30 if rpm else omega
                r_max = max(r_max, float(max(P["r_m"])))
            if omega:
                ax.plot([0, r_max * 1e3], [0, -omega * r_max], "k-", lw=0.8, label="$-\\Omega r$")
            ax.set_xlabel("r (mm)")
            ax.set_ylabel("tangential velocity (m/s)")
            ax.set_title(label, fontsize=8)
            ax.legend(fontsize=7)
        written.append(_save(fig, f"{series['name']}: tangential velocity profiles", out / f"{series['name']}_tvp.png"))
    return written


def _save(fig, title: str, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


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
