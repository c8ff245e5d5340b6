"""A criterion for the wall layer's transition, fitted on part of the points, tested on the rest.

``python -m liggghts_drum slipmap --criterion [--from DIR ...] -o DIR``

**Points** (:func:`load`) come from any mix of sources, each a folder of one of two layouts:

* a results store (:mod:`liggghts_drum.campaign.store`: ``<point>/record.json``, ``scene.toml``,
  ``summary.json``): the campaign's ``reference/third2010/results``, the map's
  ``reference/slipmap/results``;
* a sweep workspace (``<digest>/scene.toml``, ``point.json``, ``analysis/summary.json``, done by
  :class:`~liggghts_drum.runfolder.RunFolder`'s rule): ``runs/slipmap``, a quick map's folder.

Each becomes one row (:func:`point_row`): the regime by the one rule
(:func:`~liggghts_drum.analysis.wall.classify_regime`, grouped by :data:`~.table.REGIME_CLASS`),
the wall slip s, fill, μ_p, μ_w, Fr, shape, lifters, θ, ε and, where the dumps had wall forces,
the wall mechanics (mobilised friction, sliding fraction, layer slip, the wall layer's torques).

**Dimensionless groups**, from the drum's geometry and the measured θ, ε, f (so any point has them):

* Mellmann, eq. (5): ``μ_w* = 2 sin³ε sin θ / (3π f (1 + Fr))``; the bed slides when μ_w < μ_w*.
* ``pi_layer_torque`` Π_L = 3 d / (R sin²ε): the wall layer's own weight torque over the bed's.
  The layer is one grain thick (d at the bed's bulk density ρ_b) on the arc 2ε turned by θ:
  its weight torque per unit length is ``ρ_b g d R² ∫ sin(φ + θ) dφ = 2 ρ_b g d R² sin ε sin θ``;
  the segment's is ``ρ_b g A r_c sin θ = (2/3) ρ_b g R³ sin³ε sin θ`` (A r_c = (2/3) R³ sin³ε);
  θ cancels. The wall friction on a layer grain must carry, beyond what the grain passes on to
  the bed above, the layer's own weight; the normal forces of spheres have no moment about their
  centres, so that excess spins the grains unless their neighbours' friction holds them. The
  layer is predicted to slip when Π_L > Π_c (fitted).
* ``pi_wall_grip`` Π_G = (μ_w / μ_p) / (1 − φ_L), φ_L = 2 ε d / (π f R): the friction the wall can
  mobilise on the layer, μ_w N (N ≈ the bed's weight, Mellmann's approximation), over the grip of
  the bed above on it, μ_p (1 − φ_L) N (the bed's weight less the layer's, φ_L the layer's share
  of the segment's area). The wall overpowers the grip and the layer spins when Π_G > Π_c.
* ``upper_arc_deg`` φ_u = ε + θ: the angular position, from the drum's bottom, of the upper end of
  the bed's contact with the wall (the surface's chord is tilted by θ, so its two ends sit at
  θ − ε and θ + ε). Where the bed meets the rising wall well above the axis (φ_u > 90°), the wall
  layer there is held by the weight of the bed above it rather than carried by the wall alone.
  Slip when φ_u < φ_c (fitted). Fill enters through ε, the material (friction, shape) through θ.
* ``arc_end_deg``: the measured end of the wetted arc on the rising side
  (``summary.wall_arc.arc_upper_deg``, :mod:`liggghts_drum.analysis.wall_arc`; only for points
  analysed since it exists): the observation φ_u stands for. Slip when below a_c (fitted).
* ``fill`` alone (a control, not a mechanism): slip when f < f_c.
* ``mobilised_friction`` ⟨|F_t|/(μ_w F_n)⟩ of the wall contacts (only where forces were
  measured): slip when above m_c.

**Fit and test** (:func:`fit_threshold`, :func:`evaluate`): each candidate has one constant, the
threshold, fitted on the training points only (:func:`split`: spheres without lifters in the
training drum at the training rotation rate and friction, μ_p = μ_w = 0.7: the fill series) to
the most hits of the binary truth *slip* (wall-layer slip or bulk slide) against *no slip*, the
threshold in the middle of the widest gap among the best; the held-out points (lifters, clumps,
another drum, rpm or μ) are predicted with it. The three-class candidates ``composite`` and
``composite_upper`` are bulk slide when μ_w < μ_w* (Mellmann), no slip with lifters (a lifter
line every few grains holds the wall layer, so it cannot roll as a bearing: a declared rule, not
fitted), else Π_L's (``composite``) or φ_u's (``composite_upper``) prediction. Hit rates are per
subset and per held-out group, beside Mellmann's on the same points.

Outputs (:func:`command`): ``criterion.csv`` (every point, its groups, every candidate's
prediction and the truth), ``criterion.md`` and ``criterion.png`` + ``.svg``
(:func:`figure`).
"""

from __future__ import annotations

import csv
import io
import logging
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from .. import data
from .. import figstyle as fs
from ..analysis.wall import classify_regime, wall_slip
from ..campaign.store import RECORD, read_point
from ..errors import InputError
from ..io import atomic_write_text, read_json
from ..physics import mellmann_critical_wall_friction, segment_half_angle
from ..regime import MODEL_FILE, Inputs, default_model
from ..runfolder import RunFolder
from ..scene import Scene, derive
from ..scene import load as load_scene
from .table import REGIME_CLASS, _cell, _num

log = logging.getLogger(__name__)

__all__ = [
    "CANDIDATES",
    "Candidate",
    "command",
    "evaluate",
    "fit_threshold",
    "load",
    "point_row",
    "split",
]

#: The training points' drum diameter (m), rotation rate (rpm) and friction (μ_p = μ_w): the
#: paper's drum at 10 rpm, the fill series' μ.
TRAINING_DIAMETER_M = 0.1
TRAINING_RPM = 10.0
TRAINING_MU = 0.7
SLIP = "slip"
NO_SLIP = "no slip"
#: ``wall_mechanics`` quantities copied into a row where present.
MECHANICS = (
    "mobilised_friction",
    "sliding_fraction",
    "layer_slip",
    "f_n_over_weight",
    "layer_wall_torque_nm_per_m",
    "layer_weight_torque_nm_per_m",
    "layer_torque_from_bed_nm_per_m",
)


def _fin(v) -> bool:
    return isinstance(v, float) and math.isfinite(v)


# ---- loading ------------------------------------------------------------------------------------


def pi_layer_torque(d_over_r: float, eps_rad: float) -> float:
    """Π_L = 3 (d/R) / sin²ε: the wall layer's weight torque over the bed's (module docstring).

    Examples
    --------
    >>> round(pi_layer_torque(0.06, math.radians(65.5)), 4)
    0.2174
    """
    s = math.sin(eps_rad)
    return 3.0 * d_over_r / (s * s) if s > 0 else math.nan


def layer_area_share(d_over_r: float, eps_rad: float, fill: float) -> float:
    """φ_L = 2 ε d / (π f R): the wall layer's share of the segment's area (module docstring)."""
    return 2.0 * eps_rad * d_over_r / (math.pi * fill) if fill > 0 else math.nan


def point_row(name: str, source: str, scene: Scene, summary: dict) -> dict:
    """One point's row: what the criteria need, read from its scene and ``summary.json``.

    The regime is classified again by :func:`~liggghts_drum.analysis.wall.classify_regime` from
    the summary's wall ratios (the one rule); μ_w* is eq. (5) from the measured θ, ε, f and the
    scene's Fr (:func:`~liggghts_drum.physics.mellmann_critical_wall_friction`).
    """
    d = derive(scene)
    wall = summary.get("wall") or {}
    mech = summary.get("wall_mechanics") or {}
    v, vr, spin = (_num(wall.get(k)) for k in ("velocity_ratio", "velocity_ratio_rigid", "spin_over_omega"))
    regime = classify_regime(froude=d.froude, velocity_ratio=v, velocity_ratio_rigid=vr, spin_over_omega=spin)
    fill, theta, eps = (_num(summary.get(k)) for k in ("fill_level", "angle_of_repose_deg", "segment_half_angle_deg"))
    radius = 0.5 * scene.drum.diameter_m
    d_m = (6.0 * d.mean_particle_volume_m3 / math.pi) ** (1.0 / 3.0)  # a clump's equal-volume sphere
    ok = _fin(fill) and fill > 0 and _fin(theta) and _fin(eps)
    crit = mellmann_critical_wall_friction(math.radians(eps), math.radians(theta), fill, d.froude) if ok else math.nan
    row = {
        "name": name,
        "source": source,
        "shape": scene.particles.shape,
        "db_ratio": scene.particles.db_ratio if scene.particles.shape == "clump" else math.nan,
        "lifters": bool(scene.lifters.enabled),
        "diameter_m": scene.drum.diameter_m,
        "d_m": d_m,
        "rpm": scene.drum.rpm,
        "froude": d.froude,
        "fill": fill,
        "mu_p": scene.contact.mu_p,
        "mu_w": d.mu_wall,
        "theta_deg": theta,
        "eps_deg": eps,
        "wall_slip": wall_slip(v, vr),
        "spin_over_omega": spin,
        "regime": regime,
        "regime_class": REGIME_CLASS.get(regime, regime),
        "regime_as_written": summary.get("regime", ""),
        "mellmann_mu_w_crit": crit,
        "mu_w_over_crit": d.mu_wall / crit if crit > 0 else math.nan,
        "pi_layer_torque": pi_layer_torque(d_m / radius, math.radians(eps)) if ok else math.nan,
        "upper_arc_deg": eps + theta if ok else math.nan,
        "arc_end_deg": _num((summary.get("wall_arc") or {}).get("arc_upper_deg")),
        "layer_area_share": layer_area_share(d_m / radius, math.radians(eps), fill) if ok else math.nan,
    }
    share = row["layer_area_share"]
    row["pi_wall_grip"] = (d.mu_wall / scene.contact.mu_p) / (1.0 - share) if _fin(share) and share < 1 else math.nan
    for k in MECHANICS:
        row[k] = _num(mech.get(k))
    wt, lt = row["layer_wall_torque_nm_per_m"], row["layer_weight_torque_nm_per_m"]
    # the measured counterpart of Π_L: the layer's weight torque over the wall torque that holds the bed
    row["pi_layer_torque_measured"] = lt / -wt if _fin(wt) and _fin(lt) and wt != 0 else math.nan
    row["has_forces"] = _fin(row["mobilised_friction"])
    row["subset"], row["group"] = split(row)
    row["inputs"] = Inputs.of_scene(scene, d)  # what the scene file says, for the prediction from inputs
    return row


def _store_rows(folder: Path, label: str) -> list[dict]:
    out = []
    for p in sorted(q for q in folder.iterdir() if (q / RECORD).is_file()):
        pub = read_point(p)
        if pub is None or not pub.summary:
            log.warning("%s: no readable published point, skipped", p)
            continue
        out.append(point_row(pub.name, label, pub.scene, pub.summary))
    return out


def _workspace_rows(folder: Path, label: str) -> list[dict]:
    out = []
    for p in sorted(q for q in folder.iterdir() if (q / "scene.toml").is_file()):
        run = RunFolder(p)
        if run.state()[0] != "done":
            continue
        summary = read_json(run.summary_file) or {}
        name = (read_json(p / "point.json") or {}).get("name") or p.name
        out.append(point_row(name, label, load_scene(run.scene_file), summary))
    return out


def load(sources: Iterable[str | Path]) -> list[dict]:
    """Every finished point of ``sources`` (stores or sweep workspaces, detected by layout), one row each.

    A point that two sources hold under the same name keeps the first source's row.
    """
    rows: dict[str, dict] = {}
    for src in sources:
        folder = Path(src)
        if not folder.is_dir():
            raise InputError("--from", str(src), "a results store or sweep workspace folder")
        label = _label(folder)
        kids = [q for q in folder.iterdir() if q.is_dir()]
        store = any((q / RECORD).is_file() for q in kids)
        found = _store_rows(folder, label) if store else _workspace_rows(folder, label)
        log.info("%s: %d finished points (%s)", folder, len(found), "store" if store else "workspace")
        for r in found:
            rows.setdefault(r["name"], r)
    return list(rows.values())


def _checkout() -> Path | None:
    """The clone's root (``reference/third2010`` is two levels below it), None in an installed package."""
    return data.paper_dir().resolve().parents[1] if data.in_checkout() else None


def _label(folder: Path) -> str:
    """The source's path relative to the clone when inside it, else as given."""
    root = _checkout()
    try:
        return str(folder.resolve().relative_to(root)) if root else str(folder)
    except ValueError:
        return str(folder)


def default_sources() -> list[Path]:
    """The committed stores that exist (campaign, slip map, quick map) and the clone's ``runs/slipmap``."""
    root = _checkout()
    maps = Path(data.slipmap_sweep(False)).parent
    cands = [data.paper_dir() / "results", maps / "results", maps / "quick_results"]
    cands += [root / "runs" / "slipmap"] if root else []
    return [p for p in cands if p.is_dir() and any(p.iterdir())]


# ---- the split ----------------------------------------------------------------------------------


def split(row: dict) -> tuple[str, str]:
    """``(subset, group)``: ``training`` for spheres without lifters in the training drum at the
    training rpm and μ; else ``held-out`` with why (lifters, clumps, another drum, rpm or μ)."""
    if row["lifters"]:
        return "held-out", "lifters"
    if row["shape"] != "sphere":
        return "held-out", "clumps"
    if not math.isclose(row["diameter_m"], TRAINING_DIAMETER_M):
        return "held-out", f"drum D = {row['diameter_m'] * 1e3:g} mm"
    if not math.isclose(row["rpm"], TRAINING_RPM):
        return "held-out", f"{row['rpm']:g} rpm"
    if not (math.isclose(row["mu_p"], TRAINING_MU) and math.isclose(row["mu_w"], TRAINING_MU)):
        return "held-out", "μ ≠ 0.7"
    return "training", "spheres, paper drum, 10 rpm, μ 0.7"


# ---- candidates ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Candidate:
    """A criterion: a group (a row key), the side on which it predicts slip and its formula.

    ``threshold``: None to fit on the training points; a number for a criterion without a fitted
    constant (Mellmann's: slip when μ_w/μ_w* < 1).
    """

    name: str
    key: str
    slip_when: str  # "above" or "below" the threshold
    formula: str
    needs_forces: bool = False
    threshold: float | None = None

    def predicts_slip(self, value: float, threshold: float) -> bool | None:
        if not (_fin(value) and _fin(threshold)):
            return None
        return value > threshold if self.slip_when == "above" else value < threshold


CANDIDATES = (
    Candidate(
        "mellmann", "mu_w_over_crit", "below", "μ_w/μ_w* < 1, μ_w* = 2 sin³ε sin θ/(3π f (1+Fr)) (eq. 5)", threshold=1.0
    ),  # fmt: skip
    Candidate("layer_torque", "pi_layer_torque", "above", "Π_L = 3 d/(R sin²ε) > Π_c"),
    Candidate("wall_grip", "pi_wall_grip", "above", "Π_G = (μ_w/μ_p)/(1 − 2εd/(π f R)) > Π_c"),
    Candidate(
        "upper_arc", "upper_arc_deg", "below", "φ_u = ε + θ < φ_c (the bed's upper wall contact, ° from the bottom)"
    ),
    Candidate("arc_end", "arc_end_deg", "below", "measured end of the wetted arc < a_c (° from the bottom, wall_arc)"),
    Candidate("fill", "fill", "below", "f < f_c (control, no mechanism)"),
    Candidate(
        "mobilised", "mobilised_friction", "above", "⟨|F_t|/(μ_w F_n)⟩ > m_c (measured forces)", needs_forces=True
    ),  # fmt: skip
)


def truth(row: dict) -> str | None:
    """The binary truth: ``slip`` (wall-layer slip or bulk slide), ``no slip``, None if unknown."""
    cls = row["regime_class"]
    if cls in ("wall-layer slip", "bulk slide"):
        return SLIP
    return NO_SLIP if cls == "no slip" else None


def fit_threshold(values: list[float], slips: list[bool], slip_when: str) -> dict | None:
    """The threshold with the most training hits (slip when above / below it), in the widest gap among the best.

    Parameters
    ----------
    values, slips : lists
        The group's value and the binary truth (True: slip) of each training point (NaN skipped).
    slip_when : {"above", "below"}

    Returns
    -------
    dict or None
        ``threshold``, ``hits``, ``n``, ``gap`` (the interval of thresholds with as many hits);
        None when the training points are all of one class or all at one value (nothing to fit).

    Examples
    --------
    >>> fit_threshold([0.1, 0.2, 0.4, 0.5], [False, False, True, True], "above")["threshold"]
    0.3
    """
    pts = sorted((v, s) for v, s in zip(values, slips, strict=True) if _fin(v))
    if len({s for _, s in pts}) < 2:
        return None
    xs = sorted({v for v, _ in pts})
    cuts = [(a, b) for a, b in zip(xs, xs[1:], strict=False)]
    if not cuts:  # both classes at one value: no threshold separates anything
        return None
    best = None
    for a, b in cuts:
        c = 0.5 * (a + b)
        hits = sum((v > c if slip_when == "above" else v < c) == s for v, s in pts)
        key = (hits, b - a)
        if best is None or key > best[0]:
            best = (key, c, (a, b))
    (hits, _), c, gap = best
    return {"threshold": round(c, 12), "hits": hits, "n": len(pts), "gap": list(gap)}


def evaluate(rows: list[dict], candidates: Iterable[Candidate] = CANDIDATES) -> dict:
    """Fit every candidate on the training rows, predict every row; add ``pred_<name>`` to each row.

    Returns
    -------
    dict
        Per candidate: ``fit`` (:func:`fit_threshold`'s or the fixed threshold) and ``scores``
        (:func:`scores`); with ``layer_torque`` and ``mellmann`` among them also the three-class
        ``composite``, ``composite_upper`` (:data:`COMPOSITES`) and ``mellmann3``.
    """
    out = {}
    for cand in candidates:
        train = [r for r in rows if r["subset"] == "training" and truth(r) is not None]
        if cand.threshold is not None:
            fit = {"threshold": cand.threshold, "fixed": True}
        else:
            fit = fit_threshold(
                [r.get(cand.key, math.nan) for r in train], [truth(r) == SLIP for r in train], cand.slip_when
            )
        c = fit["threshold"] if fit else math.nan
        for r in rows:
            p = cand.predicts_slip(r.get(cand.key, math.nan), c)
            r[f"pred_{cand.name}"] = "" if p is None else SLIP if p else NO_SLIP
        out[cand.name] = {"candidate": cand, "fit": fit, "scores": scores(rows, f"pred_{cand.name}", truth)}
    if "mellmann" not in out:  # the three-class rows need Mellmann's bulk slide
        return out
    three = lambda r: r["regime_class"] if r["regime_class"] in ("no slip", "wall-layer slip", "bulk slide") else None  # noqa: E731
    for name, base in COMPOSITES.items():
        if base not in out:
            continue
        cand, fit = out[base]["candidate"], out[base]["fit"]
        for r in rows:
            r[f"pred_{name}"] = composite(r, cand, fit["threshold"] if fit else math.nan)
        out[name] = {"fit": fit, "base": base, "scores": scores(rows, f"pred_{name}", three)}
    for r in rows:
        r["pred_mellmann3"] = (
            "" if not _fin(r["mu_w_over_crit"]) else "bulk slide" if r["mu_w_over_crit"] < 1 else NO_SLIP
        )
    out["mellmann3"] = {"fit": {"threshold": 1.0, "fixed": True}, "scores": scores(rows, "pred_mellmann3", three)}
    return out


#: The three-class candidates and the binary candidate each uses for wall-layer slip.
COMPOSITES = {"composite": "layer_torque", "composite_upper": "upper_arc"}


def composite(row: dict, cand: Candidate, threshold: float) -> str:
    """Three-class prediction: bulk slide (μ_w < μ_w*), no slip (lifters), else ``cand`` against ``threshold``."""
    slip = cand.predicts_slip(row.get(cand.key, math.nan), threshold)
    if not _fin(row["mu_w_over_crit"]) or slip is None:
        return ""
    if row["mu_w_over_crit"] < 1.0:
        return "bulk slide"
    if row["lifters"]:
        return NO_SLIP
    return "wall-layer slip" if slip else NO_SLIP


def scores(rows: list[dict], pred_key: str, truth_of: Callable[[dict], str | None]) -> dict:
    """Hits and points by subset and by held-out group (rows with a prediction and a truth only)."""
    out: dict[str, list[int]] = {}
    for r in rows:
        t, p = truth_of(r), r.get(pred_key, "")
        if t is None or not p:
            continue
        for k in (r["subset"], f"held-out: {r['group']}" if r["subset"] == "held-out" else None):
            if k is None:
                continue
            h = out.setdefault(k, [0, 0])
            h[0] += int(p == t)
            h[1] += 1
    return {k: {"hits": h, "n": n} for k, (h, n) in out.items()}


# ---- outputs ------------------------------------------------------------------------------------

COLUMNS = (
    "name", "source", "subset", "group", "shape", "db_ratio", "lifters", "diameter_m", "d_m", "rpm", "froude",
    "fill", "mu_p", "mu_w", "theta_deg", "eps_deg", "wall_slip", "spin_over_omega", "regime", "regime_class",
    "mellmann_mu_w_crit", "mu_w_over_crit", "pi_layer_torque", "pi_layer_torque_measured", "layer_area_share",
    "pi_wall_grip", "upper_arc_deg", "arc_end_deg", *MECHANICS, "pred_mellmann", "pred_mellmann3",
    "pred_layer_torque", "pred_wall_grip", "pred_upper_arc", "pred_arc_end", "pred_fill", "pred_mobilised",
    "pred_composite", "pred_composite_upper",
)  # fmt: skip

PRELIMINARY = (
    "PRELIMINARY: fitted and tested on the points available now (the campaign's paper points, the "
    "quick map and the full map's finished points); the full slip map's points {missing} are not in."
)


def full_map_missing(rows: list[dict]) -> list[str]:
    """The full map's points (``reference/slipmap/full.toml``) that no loaded row holds: the verdict
    is preliminary until this is empty."""
    from ..sweep import load_sweep

    have = {r["name"] for r in rows}
    return [
        p.scene.name for p in load_sweep(data.slipmap_sweep(False), workspace=None).points if p.scene.name not in have
    ]


def write_csv(path: Path, rows: list[dict]) -> Path:
    """``criterion.csv``: :data:`COLUMNS`, one row per point (empty cell: not measured)."""
    buf = io.StringIO()
    csv.writer(buf).writerows([COLUMNS, *([_cell(r.get(k)) for k in COLUMNS] for r in rows)])
    return atomic_write_text(path, buf.getvalue())


def _rate(s: dict | None) -> str:
    return f"{s['hits']}/{s['n']} ({100 * s['hits'] / s['n']:.0f} %)" if s and s["n"] else "—"


COMPOSITE_TEXT = {"composite": "Π_L > Π_c", "composite_upper": "φ_u < φ_c"}


def write_md(path: Path, rows: list[dict], result: dict, sources: list[str], *, missing: list[str] = ()) -> Path:
    """``criterion.md``: the candidates, their fitted constants, hit rates beside Mellmann's, every point."""
    lines = ["# Slip criterion: fitted on the training points, tested on held-out points", ""]
    if missing:
        lines += [f"**{PRELIMINARY.format(missing=', '.join(missing))}**", ""]
    lines += ["Sources: " + ", ".join(f"`{s}`" for s in sources) + ".", ""]
    keys = ["training"] + sorted({k for v in result.values() for k in v["scores"] if k.startswith("held-out:")})
    head = "| criterion | formula | fitted constant | " + " | ".join(keys) + " | all held-out |"
    lines += [
        "Binary truth: *slip* (the rule's slipping or sliding) against *no slip*; three-class rows "
        "(`composite`, `composite_upper`, `mellmann3`) score rolling / wall-layer slip / bulk slide.",
        "",
        head,
        "|" + "---|" * (head.count("|") - 1),
    ]
    for name, res in result.items():
        cand = res.get("candidate")
        fit = res["fit"]
        if fit is None:
            const = "not fittable (training points of one class)"
        elif fit.get("fixed"):
            const = f"{fit['threshold']:g} (none fitted)"
        else:
            const = f"{fit['threshold']:.4g} (gap {fit['gap'][0]:.4g}–{fit['gap'][1]:.4g})"
        formula = cand.formula if cand else (
            f"bulk slide if μ_w < μ_w*; no slip with lifters; else wall-layer slip if {COMPOSITE_TEXT[name]}"
            if name in COMPOSITE_TEXT else "bulk slide if μ_w < μ_w*, else no slip (three-class)"
        )  # fmt: skip
        sc = res["scores"]
        cells = [_rate(sc.get(k)) for k in keys] + [_rate(sc.get("held-out"))]
        formula = formula.replace("|", "\\|")  # a formula's |F_t| would split the Markdown row
        lines.append(f"| {name} | {formula} | {const} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "| point | subset | group | f | μ_p | μ_w | θ (°) | s | spin/Ω | regime | μ_w/μ_w* | Π_L | Π_L measured "
        "| Π_G | φ_u (°) | mobilised | Mellmann | Π_L | Π_G | φ_u | fill | mobilised | composite | composite φ_u |",
        "|" + "---|" * 24,
    ]
    for r in rows:
        cells = [
            r["name"], r["subset"], r["group"], f"{r['fill']:.3f}", f"{r['mu_p']:g}", f"{r['mu_w']:g}",
            f"{r['theta_deg']:.1f}", f"{r['wall_slip']:.3f}", f"{r['spin_over_omega']:.2f}", r["regime"],
            _cell(round(r["mu_w_over_crit"], 2)), _cell(round(r["pi_layer_torque"], 4)),
            _cell(round(r["pi_layer_torque_measured"], 4)), _cell(round(r["pi_wall_grip"], 4)),
            _cell(round(r["upper_arc_deg"], 1)), _cell(round(r["mobilised_friction"], 3)), r["pred_mellmann3"],
            r["pred_layer_torque"], r["pred_wall_grip"], r["pred_upper_arc"], r["pred_fill"],
            r["pred_mobilised"] or "—", r["pred_composite"], r["pred_composite_upper"],
        ]  # fmt: skip
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    return atomic_write_text(path, "\n".join(lines) + "\n")


#: Tag of each held-out group in the figure.
TAGS = {"lifters": "L", "clumps": "C"}
STYLE = {
    "no slip": dict(marker="o", color="tab:blue"),
    "wall-layer slip": dict(marker="^", color="tab:orange"),
    "bulk slide": dict(marker="s", color="tab:red"),
}


def _panel(ax, rows: list[dict], key: str, pred_key: str, seen: set, *, tag: bool = True) -> None:
    """One plane: each point at (f, row[key]) by its regime class; × where ``pred_key`` misses the truth."""
    xs, ys, tags = [], [], []
    for r in rows:
        st = STYLE.get(r["regime_class"], dict(marker="D", color="0.6"))
        x, y = r["fill"], r[key]
        if not (_fin(x) and _fin(y)):
            continue
        train = r["subset"] == "training"
        label = f"{r['regime_class']} ({'training' if train else 'held-out'})"
        ax.plot([x], [y], ls="none", ms=7, marker=st["marker"], mec=st["color"],
                mfc=st["color"] if train else "none", label=label if label not in seen else None)  # fmt: skip
        seen.add(label)
        if r.get(pred_key) and truth(r) is not None and r[pred_key] != truth(r):
            ax.plot([x], [y], ls="none", marker="x", ms=4, color="black", zorder=5,
                    label="× this panel's criterion misses it" if "miss" not in seen else None)  # fmt: skip
            seen.add("miss")
        if not train and tag:
            xs.append(x)
            ys.append(y)
            g = r["group"]
            tags.append(TAGS.get(g, "S" if g.startswith("drum") else "M" if g.startswith("μ") else "R"))
    ax.set_xlabel("fill level $f$ (measured)")
    if tags:
        ax.figure.canvas.draw()
        fs.annotate_apart(ax, xs, ys, tags, fontsize=6)


def figure(path: Path, rows: list[dict], result: dict, *, preliminary: bool = True) -> list[Path]:
    """Three planes against fill: Π_L (fitted Π_c, the curve Π_L(f) of each drum), φ_u = ε + θ
    (fitted φ_c, curves of a flat surface at θ = 20°, 30°, 40°) and μ_w/μ_w* (Mellmann's 1).

    Marker by the measured regime class; filled: training, open: held-out (tagged L lifters,
    C clumps, S another drum, R another rpm, M another μ); × where the panel's criterion misses.
    """
    import numpy as np

    fig, axes = fs.subplots(1, 3, figsize=(14.0, 4.8))
    f = np.linspace(0.05, 0.55, 200)
    pis = [r["pi_layer_torque"] for r in rows if _fin(r["pi_layer_torque"])]
    seen: set = set()
    ax = axes[0]
    for d_over_r in sorted({round(r["d_m"] / (0.5 * r["diameter_m"]), 4) for r in rows}):
        curve = [pi_layer_torque(d_over_r, segment_half_angle(v)) for v in f]
        ax.plot(f, curve, color="0.5", lw=0.8, ls=":", zorder=0,
                label="flat surface: $\\Pi_L(f)$ at each drum's d/R, $\\varphi_u(f)$ at θ = 20, 30, 40°"
                if "curve" not in seen else None)  # fmt: skip
        seen.add("curve")
        ax.text(f[-1], curve[-1], f" d/R = {d_over_r:.2g}", fontsize=7, va="bottom", ha="right", color="0.4")
    fit = result.get("layer_torque", {}).get("fit")
    if fit:
        ax.axhline(
            fit["threshold"], color="black", lw=1.2, label=f"fitted $\\Pi_c$ = {fit['threshold']:.3g} (slip above)"
        )
    _panel(ax, rows, "pi_layer_torque", "pred_layer_torque", seen)
    ax.set_ylabel("wall-layer torque share $\\Pi_L = 3d/(R\\,\\sin^2\\varepsilon)$")
    ax.set_ylim(0, min(1.0, max([0.5] + [v * 1.05 for v in pis])))
    ax.set_title("$\\Pi_L$ against fill", fontsize=9)
    ax = axes[1]
    eps_deg = np.degrees([segment_half_angle(v) for v in f])
    for th in (20.0, 30.0, 40.0):
        ax.plot(f, eps_deg + th, color="0.5", lw=0.8, ls=":", zorder=0)
        ax.text(f[-1], eps_deg[-1] + th, f" θ = {th:g}°", fontsize=7, va="bottom", ha="right", color="0.4")
    fit = result.get("upper_arc", {}).get("fit")
    if fit:
        ax.axhline(fit["threshold"], color="tab:green", lw=1.2,
                   label=f"fitted $\\varphi_c$ = {fit['threshold']:.4g}° (slip below)")  # fmt: skip
    ax.axhline(90.0, color="0.7", lw=0.6, ls="--", zorder=0)
    _panel(ax, rows, "upper_arc_deg", "pred_upper_arc", seen)
    ax.set_ylabel("upper end of the wall contact $\\varphi_u = \\varepsilon + \\theta$ (° from the bottom)")
    ax.set_title("$\\varphi_u$ against fill", fontsize=9)
    _panel(axes[2], rows, "mu_w_over_crit", "pred_mellmann", seen)
    axes[2].axhline(1.0, color="black", lw=1.2, ls="--", label="Mellmann, eq. (5): slide below $\\mu_w/\\mu_w^* = 1$")
    axes[2].set_ylabel("$\\mu_w/\\mu_w^*$ (Mellmann, measured θ, ε)")
    axes[2].set_ylim(0, max([4.5] + [r["mu_w_over_crit"] * 1.05 for r in rows if _fin(r["mu_w_over_crit"])]))
    axes[2].set_title("Mellmann's criterion against fill", fontsize=9)
    title = "slip criteria fitted on the training points (the fill series), and Mellmann's eq. (5)"
    fig.suptitle(title + (" — PRELIMINARY, the full map pending" if preliminary else ""), fontsize=10)
    fig.tight_layout(rect=(0, 0.13, 1, 0.96))
    handles, labels = {}, []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in handles:
                handles[lab] = h
                labels.append(lab)
    fig.legend([handles[k] for k in labels], labels, loc="lower center", ncol=4, frameon=False, fontsize=8)
    return fs.save(fig, path)


def _prediction(out: Path, rows: list[dict], *, ship: bool) -> list[Path]:
    """The prediction from inputs (:mod:`.predict`): validated, its fit written into ``out``.

    With ``ship`` (``--ship``: the committed stores, in a checkout, which :func:`command` checks) the
    fit also replaces the one ``slipmap --predict`` reads, ``reference/slipmap/prediction.json``;
    without it nothing outside ``out`` is written.
    """
    from . import predict

    rows = predict.rows_with_inputs(rows)
    try:
        result = predict.validate(rows)
    except ValueError as exc:  # too few points of a regime to fit (a user's small store)
        log.warning("no prediction from inputs fitted: %s", exc)
        return []
    files = [
        predict.write_md(out / "prediction.md", rows, result),
        *predict.figure(out / "prediction.png", rows, result),
    ]
    files.append(predict.write_model(out / MODEL_FILE, result["shipped"], result))
    if ship:  # command() refuses --ship outside a checkout or off the committed stores
        files.append(predict.write_model(default_model(), result["shipped"], result))
    return files


def command(sources: list[str] | None = None, *, output: str | None = None, ship: bool = False) -> int:
    """What ``slipmap --criterion`` does: load, fit, test, write the outputs; returns the exit status.

    ``ship``: also replace the checkout's shipped predictor (only from the committed stores).
    """
    if output is None:
        raise InputError("-o", None, "an output folder for criterion.csv, criterion.md and the figure")
    srcs = [Path(s) for s in sources] if sources else default_sources()
    committed = {s.resolve() for s in srcs} == {s.resolve() for s in default_sources()}
    if ship and not (committed and data.in_checkout()):
        raise InputError("--ship", True, "the committed stores as sources (no --from), in a checkout")
    if not srcs:
        raise InputError("--from", None, "at least one results store or sweep workspace")
    rows = load(srcs)
    if not rows:
        raise InputError("--from", [str(s) for s in srcs], "folders holding finished points")
    result = evaluate(rows)
    missing = full_map_missing(rows)
    if missing:
        log.warning("preliminary: %d of the full map's points are not among the sources (%s)", len(missing),
                    ", ".join(missing))  # fmt: skip
    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    labels = [_label(s) for s in srcs]
    files = [write_csv(out / "criterion.csv", rows), write_md(out / "criterion.md", rows, result, labels,
             missing=missing)]  # fmt: skip
    files += figure(out / "criterion.png", rows, result, preliminary=bool(missing))
    files += _prediction(out, rows, ship=ship)
    for name, res in result.items():
        fit, sc = res["fit"], res["scores"]
        log.info("%s: threshold %s, training %s, held-out %s", name, fit and fit["threshold"],
                 _rate(sc.get("training")), _rate(sc.get("held-out")))  # fmt: skip
    for f in files:
        print(f"wrote {f}")  # stdout: the outputs, as the map's command
    return 0
