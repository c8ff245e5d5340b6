"""The slip map's table: one row per point from its ``summary.json`` (``wall``, ``wall_mechanics``).

Every quantity is read from the point's analysis, never recomputed from other numbers, except:

* ``wall_slip = 1 − velocity_ratio / velocity_ratio_rigid`` (the regime rule's *s*,
  :data:`~liggghts_drum.analysis.wall.REGIME_RULE`), its error the velocity ratio's over the rigid one;
* ``mobilised_wall_friction = μ_w × mobilised_friction`` (the mean ``√(F_t² + F_z²)/F_n`` of the
  wall contacts: what the wall actually uses, against the μ_w it could);
* ``mu_w_over_crit = μ_w / μ_w*`` (Mellmann's eq. (5) from the measured θ, ε and fill, as the
  analysis writes it: ``summary.mellmann_mu_w_crit``; < 1 predicts slip).

``arc_upper_deg`` is the measured upper (rising-side) end of the wall layer's arc
(``summary.wall_arc``, :mod:`liggghts_drum.analysis.wall_arc`; empty for a point analysed before it).

``source`` says where a point's numbers come from: ``workspace`` (its run folder) or ``store``
(its published analysis, :mod:`.published`); empty when it has none yet.

``regime`` is the analysis' label by the one rule (:func:`~liggghts_drum.analysis.wall.classify_regime`);
``regime_class`` groups it for the map: ``no slip`` (rolling, cascading, cataracting, slumping),
``wall-layer slip`` (slipping), ``bulk slide`` (sliding), else the label itself.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from ..analysis.wall import wall_slip
from ..io import atomic_write_text
from ..scene import derive

#: The regime rule's labels grouped for the map.
REGIME_CLASS = {
    "rolling": "no slip",
    "cascading": "no slip",
    "cataracting": "no slip",
    "slumping": "no slip",
    "slipping": "wall-layer slip",
    "sliding": "bulk slide",
}

#: ``wall_mechanics`` quantities copied with their ``_err`` (column = key).
MECHANICS = (
    "layer_slip",
    "layer1_angular_velocity_ratio",
    "layer2_angular_velocity_ratio",
    "mobilised_friction",
    "sliding_fraction",
    "contact_slip",
    "f_n_over_weight",
    "f_t_over_weight",
    "wall_torque_nm",
    "bed_weight_torque_nm",
    "layer_wall_torque_nm_per_m",
    "layer_weight_torque_nm_per_m",
    "layer_torque_from_bed_nm_per_m",
)

COLUMNS = (
    "name",
    "series",
    "status",
    "source",
    "shape",
    "db_ratio",
    "fill_nominal",
    "fill",
    "mu_p",
    "mu_w",
    "rpm",
    "froude",
    "n_particles",
    "regime",
    "regime_class",
    "wall_slip",
    "wall_slip_err",
    "wall_velocity_ratio",
    "wall_velocity_ratio_err",
    "wall_velocity_ratio_rigid",
    "spin_over_omega",
    "spin_over_omega_err",
    *(c for k in MECHANICS for c in (k, k + "_err")),
    "mobilised_wall_friction",
    "mobilised_wall_friction_err",
    "torque_balance",
    "theta_deg",
    "theta_err_deg",
    "eps_deg",
    "arc_upper_deg",
    "arc_upper_err_deg",
    "mellmann_mu_w_crit",
    "mu_w_over_crit",
    "mellmann_predicts",
    "model",
    "model_why",
    "predicted_cpu_s",
    "cpu_s",
    "digest",
)


def _num(v) -> float:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan


def row(point, result: dict, rates: dict | None = None) -> dict:
    """One point's row (``point``: a :class:`~liggghts_drum.slipmap.PlannedPoint`; ``result``: its
    :func:`~liggghts_drum.slipmap.published.result`, from the workspace or the store)."""
    from . import why

    w = point.written
    d = derive(w)
    summary = result["summary"]
    wall = summary.get("wall") or {}
    mech = summary.get("wall_mechanics") or {}
    arc = summary.get("wall_arc") or {}
    out = {
        "name": point.name,
        "series": ";".join(point.series),
        "status": result["status"],
        "source": result["source"],
        "shape": w.particles.shape,
        "db_ratio": w.particles.db_ratio if w.particles.shape == "clump" else math.nan,
        "fill_nominal": d.fill_level,
        "fill": _num(summary.get("fill_level")),
        "mu_p": w.contact.mu_p,
        "mu_w": d.mu_wall,
        "rpm": w.drum.rpm,
        "froude": d.froude,
        "n_particles": derive(point.scene).n_particles,
        "regime": summary.get("regime", ""),
        "model": point.model_name,
        "model_why": why(point),
        "predicted_cpu_s": point.cpu_s(rates) if rates else math.nan,
        "cpu_s": _num(result["cpu_s"]),
        "digest": point.digest,
        "wall_arc_csv": result.get("wall_arc"),  # not a column: the figures' along-the-arc table
    }
    out["regime_class"] = REGIME_CLASS.get(out["regime"], out["regime"])
    v, ve, vr = (_num(wall.get(k)) for k in ("velocity_ratio", "velocity_ratio_err", "velocity_ratio_rigid"))
    out.update(
        wall_velocity_ratio=v,
        wall_velocity_ratio_err=ve,
        wall_velocity_ratio_rigid=vr,
        wall_slip=wall_slip(v, vr),
        wall_slip_err=ve / vr if vr > 0 else math.nan,
        spin_over_omega=_num(wall.get("spin_over_omega")),
        spin_over_omega_err=_num(wall.get("spin_over_omega_err")),
    )
    for k in MECHANICS:
        out[k] = _num(mech.get(k))
        out[k + "_err"] = _num(mech.get(k + "_err"))
    out["mobilised_wall_friction"] = d.mu_wall * out["mobilised_friction"]
    out["mobilised_wall_friction_err"] = d.mu_wall * out["mobilised_friction_err"]
    out["torque_balance"] = _num(mech.get("torque_balance"))
    crit = _num(summary.get("mellmann_mu_w_crit"))
    out.update(
        theta_deg=_num(summary.get("angle_of_repose_deg")),
        theta_err_deg=_num(summary.get("angle_of_repose_err_deg")),
        eps_deg=_num(summary.get("segment_half_angle_deg")),
        arc_upper_deg=_num(arc.get("arc_upper_deg")),
        arc_upper_err_deg=_num(arc.get("arc_upper_err_deg")),
        mellmann_mu_w_crit=crit,
        mu_w_over_crit=d.mu_wall / crit if crit > 0 else math.nan,
        mellmann_predicts=summary.get("mellmann_predicts", ""),
    )
    return out


def rows(ws, points, store: str | Path | None = None) -> list[dict]:
    """Every planned point's row, in the plan's order, from the workspace and the results store."""
    from . import rates
    from .published import result

    r = rates()
    return [row(p, result(ws, p, store), r) for p in points]


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.6g}"
    return str(v)


def write_csv(path: Path, table: list[dict]) -> Path:
    """``slipmap.csv``: :data:`COLUMNS`, one row per point (empty cell: not measured yet)."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(COLUMNS)
    for r in table:
        w.writerow([_cell(r.get(k)) for k in COLUMNS])
    return atomic_write_text(path, buf.getvalue())


def _pm(r: dict, key: str, err: str | None = None, fmt: str = ".3f") -> str:
    v, e = r.get(key, math.nan), r.get(err or key + "_err", math.nan)
    if not (isinstance(v, float) and math.isfinite(v)):
        return "—"
    return f"{v:{fmt}} ± {e:{fmt}}" if isinstance(e, float) and math.isfinite(e) else f"{v:{fmt}}"


def write_md(path: Path, table: list[dict]) -> Path:
    """``slipmap.md``: the map as a Markdown table (the columns a reader compares)."""
    head = (
        "| point | shape | f | μ_w | Fr | regime | s (wall slip) | layer slip | spin/Ω | mobilised friction "
        "| sliding fraction | torque balance | θ (°) | μ_w* | μ_w/μ_w* | model | CPU h |"
    )
    lines = [
        "# Slip map",
        "",
        "One row per point (`slipmap.csv` has every column and error). s = 1 − v/v_rigid of the wall "
        "layer; layer slip = (Ω_1 − Ω_2)/ω between the wall layer and the second layer; μ_w* is "
        "Mellmann's eq. (5) from the measured θ, ε and f (μ_w/μ_w* < 1 predicts slip). ± block errors.",
        "",
        head,
        "|" + "|".join("---" for _ in range(head.count("|") - 1)) + "|",
    ]
    for r in table:
        shape = r["shape"] if r["shape"] != "clump" else f"clump d_b/d_p {r['db_ratio']:g}"
        fill = f"{r['fill']:.3f}" if math.isfinite(r["fill"]) else f"({r['fill_nominal']:.2f})"
        cells = [
            r["name"],
            shape,
            fill,
            f"{r['mu_w']:g}",
            f"{r['froude']:.3g}",
            r["regime"] or r["status"],
            _pm(r, "wall_slip"),
            _pm(r, "layer_slip"),
            _pm(r, "spin_over_omega", fmt=".2f"),
            _pm(r, "mobilised_friction"),
            _pm(r, "sliding_fraction"),
            _pm(r, "torque_balance"),
            _pm(r, "theta_deg", "theta_err_deg", ".2f"),
            _pm(r, "mellmann_mu_w_crit", "-", ".3f"),
            _pm(r, "mu_w_over_crit", "-", ".2f"),
            r["model"],
            f"{r['cpu_s'] / 3600:.2f}" if math.isfinite(r.get("cpu_s", math.nan)) else "—",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", cost_line(table)]
    return atomic_write_text(path, "\n".join(lines) + "\n")


def cost_line(table: list[dict]) -> str:
    """The map's cost: CPU h measured over the finished points (simulation and analysis), predicted for the rest.

    Examples
    --------
    >>> line = cost_line([{"cpu_s": 3600.0}, {"cpu_s": math.nan, "predicted_cpu_s": 1800.0}])
    >>> line.split(" (")[0], line.split("), ")[1]
    ('Cost: 1.00 CPU h measured over 1 finished point', '0.50 CPU h predicted for the 1 not finished.')
    """
    done = [r["cpu_s"] for r in table if math.isfinite(r.get("cpu_s", math.nan))]
    todo = [r.get("predicted_cpu_s", math.nan) for r in table if not math.isfinite(r.get("cpu_s", math.nan))]
    text = f"Cost: {sum(done) / 3600:.2f} CPU h measured over {len(done)} finished point{'s' * (len(done) != 1)}"
    text += " (simulation and analysis)"
    if todo:
        pred = sum(v for v in todo if math.isfinite(v))
        text += f", {pred / 3600:.2f} CPU h predicted for the {len(todo)} not finished"
    return text + "."
