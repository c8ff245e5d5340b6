"""Slip before you run: a drum's regime predicted from its scene's inputs alone.

``python -m liggghts_drum slipmap --predict SCENE.toml``

The map's criterion (:mod:`.criterion`, ``composite_upper``) reads the *measured* angle of repose θ,
and slip lowers θ, so fed with a measured θ it partly restates the result. This predictor uses only
what a scene file says (:class:`Inputs`: μ_p, μ_w, the nominal fill, Fr, D/d_p, shape, lifters):

1. **θ from inputs** (:class:`ThetaModel`): the dynamic angle of repose of the same grains in a
   *rolling* bed, a linear model fitted on the rolling points of the fitting set (lifter beds
   included: they are the cheap rolling reference of the same grains), features chosen by
   leave-one-out; its leave-one-out RMS error σ_θ is the error of this step.
2. **ε from the nominal fill**: the segment half-angle, f = (ε − sin ε cos ε)/π.
3. **Three classes**, in order:

   * *bulk slide* when μ_w < μ_w*(ε, θ̂, f, Fr), Mellmann's eq. (5) with the predicted θ;
   * *no slip* with lifters (the map's declared rule: a lifter line every few grains holds the
     wall layer);
   * *wall-layer slip* when ``φ̂_u + k ln(μ_w/0.7) < φ_c``, φ̂_u = ε + θ̂ the bed's upper wall
     contact (the map's criterion, with θ predicted) and a wall-friction term: the μ_w series of
     the map (f 0.25 and 0.40 at μ_p 0.7, μ_p 0.3–1.0 at μ_w 0.7) found that at f 0.4 the bed
     slips at μ_w 0.3 and rolls at μ_w 0.5 whatever μ_p, which θ alone cannot say. φ_c and
     k ≥ 0 are fitted (the most hits, then the widest gap); k = 0 is the map's one-constant form.

   Each class comes with a probability from the step's errors: the threshold's side as a normal
   tail with σ = σ_θ (and the fit's gap), Mellmann's with σ(μ_w*) = μ_w* cot θ̂ σ_θ.
4. **The mapped range** (:attr:`Predictor.ranges`): a scene with any input outside the range of
   the points the predictor was fitted on gets its prediction flagged ``outside the mapped range``
   (naming the input and the range), never a confident answer.

Fitting and test sets are named (:func:`subset`): **training** — spheres in the paper's drum at
10 rpm with μ_p = μ_w (the map before its friction series and the campaign's sphere points, lifters included);
**held out** — μ_w ≠ μ_p, clumps, another drum, another rotation rate. :func:`validate` fits on the
training set and predicts the held-out points, and refits leaving each training series out; the
shipped predictor (``reference/slipmap/prediction.json``, written by ``slipmap --criterion``) is
fitted on every sphere point of the stores, the held-out μ_w ≠ μ_p points included, with its own
leave-one-series-out score beside it.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np

from ..io import atomic_write_text
from ..regime import BULK, MODEL_FILE, MU_W_REF, NO_SLIP, RANGED, WALL_SLIP, Inputs, Predictor, ThetaModel, load_model
from .criterion import TRAINING_DIAMETER_M, TRAINING_RPM, fit_threshold

log = logging.getLogger(__name__)

__all__ = ["command", "fit", "subset", "validate"]


# ---- the fit ------------------------------------------------------------------------------------


def fit(rows: Sequence[dict], *, k_max: float = 30.0) -> Predictor:
    """Fit on ``rows`` (:func:`rows_with_inputs`' rows): θ on the rolling ones, then φ_c and k.

    The threshold is fitted on the rows without lifters whose truth is no slip or wall-layer
    slip (a bulk slide is Mellmann's, lifters the declared rule's); k on a grid of 0.25°, the
    most hits first, then the widest gap; among equals the k in the middle of the best run.
    """
    rolling = [(r["name"], r["inputs"], r["theta_deg"]) for r in rows if r["regime_class"] == NO_SLIP]
    rolling = [p for p in rolling if math.isfinite(p[2])]
    theta = ThetaModel.fit(rolling)
    train = [r for r in rows if not r["inputs"].lifters and r["regime_class"] in (NO_SLIP, WALL_SLIP)]
    thetas = [theta.predict(r["inputs"]) for r in train]
    phis = [r["inputs"].eps_deg + th for r, th in zip(train, thetas, strict=True)]
    walls = [math.log(r["inputs"].mu_w / MU_W_REF) for r in train]
    slips = [r["regime_class"] == WALL_SLIP for r in train]
    scored = []
    for k in np.arange(0.0, k_max + 1e-9, 0.25):
        cut = fit_threshold([p + k * w for p, w in zip(phis, walls, strict=True)], slips, "below")
        if cut:
            scored.append((cut["hits"], cut["gap"][1] - cut["gap"][0], float(k), cut))
    if not scored:
        raise ValueError("the fitting points are all of one regime: no threshold to fit")
    top = max(s[:2] for s in scored)
    best = [s for s in scored if s[:2] == top]
    hits, _, k, cut = best[len(best) // 2]
    inputs = [r["inputs"] for r in rows]
    ranges = {key: (min(getattr(i, key) for i in inputs), max(getattr(i, key) for i in inputs)) for key in RANGED}
    # how far a slipping bed's own theta falls below the rolling theta-hat
    deficit = [
        r["theta_deg"] - th
        for r, th, s in zip(train, thetas, slips, strict=True)
        if s and math.isfinite(r["theta_deg"])
    ]
    return Predictor(
        slip_theta_deg=float(np.sqrt(np.mean(np.square(deficit)))) if deficit else 0.0,
        theta=theta,
        phi_c_deg=float(cut["threshold"]),
        k_deg=k,
        gap_deg=(float(cut["gap"][0]), float(cut["gap"][1])),
        hits=(int(hits), int(cut["n"])),
        ranges=ranges,
        shapes=tuple(sorted({i.shape for i in inputs})),
        fitting_set=tuple(r["name"] for r in rows),
    )


# ---- rows, sets, validation ---------------------------------------------------------------------


def rows_with_inputs(rows: Iterable[dict]) -> list[dict]:
    """Criterion rows (:func:`.criterion.load`, which keeps each point's :class:`Inputs`) with their set."""
    return [{**r, "set": subset(r), "series": series_of(r, r["inputs"])} for r in rows]


TRAINING = "training"


def subset(row: dict) -> str:
    """``training`` (spheres, the criterion's training drum and rpm, μ_p = μ_w) or the held-out group's name.

    The drum and rpm are :mod:`.criterion`'s training ones; unlike its split, any μ_p = μ_w trains
    (the wall term is fitted from the μ series) and lifter beds train (the rolling θ's reference).
    """
    i = row["inputs"]
    if i.shape != "sphere":
        return "clumps"
    if not math.isclose(row["diameter_m"], TRAINING_DIAMETER_M):
        return f"drum D/d_p = {i.d_over_dp:.0f}"
    if not math.isclose(row["rpm"], TRAINING_RPM):
        return f"Fr = {i.froude:.3g}"
    if not math.isclose(i.mu_p, i.mu_w):
        return "μ_w ≠ μ_p"
    return TRAINING


def series_of(row: dict, i: Inputs) -> str:
    """The series a training point belongs to (the unit left out together)."""
    if row["source"].endswith("third2010/results"):
        return "campaign" + (" lifters" if i.lifters else "")
    if math.isclose(i.mu_p, MU_W_REF):
        return "map: fill"
    return "map: friction"  # the mu and transition series (mu_p = mu_w != 0.7)


def _three(r: dict) -> str | None:
    c = r["regime_class"]
    return c if c in (NO_SLIP, WALL_SLIP, BULK) else None


def _left_out(rows: Sequence[dict], unit: Callable[[dict], str], key: str) -> list[Predictor]:
    """Each unit of ``rows`` predicted (``row[key]``) by the fit on the other units; returns those fits."""
    folds = []
    for u in sorted({unit(r) for r in rows}):
        try:
            f = fit([r for r in rows if unit(r) != u])
        except ValueError as exc:  # the rest is all of one regime
            log.warning("leave out %s: %s", u, exc)
            continue
        folds.append(f)
        for r in rows:
            if unit(r) == u:
                r[key] = f.predict(r["inputs"]).regime
    return folds


def _with_spread(full: Predictor, folds: Sequence[Predictor], rows: Sequence[dict]) -> Predictor:
    """``full`` with the RMS shift of each point's wall-layer margin when a unit is left out of the fit.

    The margin ``score - φ_c`` of every point of ``rows`` under each fold's fit, against the full
    fit's: how far the threshold moves with the data it was fitted on, which the fit's own gap
    does not say (leaving a series out misses beds within 1° of φ_c).
    """
    d = [
        (f.score_deg(r["inputs"]) - f.phi_c_deg) - (full.score_deg(r["inputs"]) - full.phi_c_deg)
        for f in folds
        for r in rows
    ]
    return dataclasses.replace(full, threshold_spread_deg=float(np.sqrt(np.mean(np.square(d)))) if d else 0.0)


def validate(rows: Sequence[dict]) -> dict:
    """Fit on the training set and predict every held-out point; refit leaving each training series out.

    Returns ``training`` (the predictor fitted on the training set), ``shipped`` (on every sphere
    point), per-point predictions (``pred_inputs`` with the training fit, ``pred_inputs_loso`` for
    training points from the fit without their series, ``pred_shipped_loso`` for every sphere point
    from the shipped fit without its series) and the scores by group.
    """
    train = [r for r in rows if r["set"] == TRAINING]
    fitted = _with_spread(fit(train), _left_out(train, lambda r: r["series"], "pred_inputs_loso"), train)
    for r in rows:
        p = fitted.predict(r["inputs"])
        r["pred_inputs"], r["p_inputs"], r["outside"] = p.regime, p.probability, "; ".join(p.outside)
        r["theta_pred_deg"] = p.theta_deg
    spheres = [r for r in rows if r["inputs"].shape == "sphere"]
    shipped = fit(spheres)
    folds = _left_out(spheres, lambda r: r["series"] if r["set"] == TRAINING else r["set"], "pred_shipped_loso")
    shipped = _with_spread(shipped, folds, spheres)
    scores: dict[str, dict[str, list[int]]] = {}
    for r in rows:
        t = _three(r)
        if t is None:
            continue
        group = "training" if r["set"] == TRAINING else f"held-out: {r['set']}"
        for key in ("pred_inputs", "pred_inputs_loso", "pred_shipped_loso", "pred_composite_upper", "pred_mellmann3"):
            p = r.get(key)
            if not p:
                continue
            h = scores.setdefault(key, {}).setdefault(group, [0, 0])
            h[0] += int(p == t)
            h[1] += 1
    return {"training": fitted, "shipped": shipped, "scores": scores}


# ---- outputs ------------------------------------------------------------------------------------

PREDICTORS = {
    "pred_inputs": "inputs only, fitted on the training set",
    "pred_inputs_loso": "inputs only, leave-one-series-out (training points)",
    "pred_shipped_loso": "inputs only, all spheres, leave-one-series-out / group-out",
    "pred_composite_upper": "measured θ: φ_u = ε + θ < 104.8° (the map's criterion)",
    "pred_mellmann3": "Mellmann, measured θ (three classes)",
}


def write_md(path: Path, rows: Sequence[dict], result: dict) -> Path:
    """``prediction.md``: the two fits, the scores by group and every point, misses in bold."""
    tr, sh = result["training"], result["shipped"]
    groups = sorted({g for s in result["scores"].values() for g in s}, key=lambda g: (g != "training", g))
    lines = [
        "# Slip before you run: the regime from a scene's inputs (issue 23)",
        "",
        "Written by `python -m liggghts_drum slipmap --criterion` (liggghts_drum/slipmap/predict.py); "
        "three classes: no slip / wall-layer slip / bulk slide.",
        "",
        "## The fits",
        "",
        f"- **Training set** ({len(tr.fitting_set)} points: spheres, the paper's drum, 10 rpm, μ_p = μ_w): "
        + tr.formula(),
        f"- **Shipped** (`reference/slipmap/{MODEL_FILE}`, {len(sh.fitting_set)} sphere points, the held-out "
        "μ_w ≠ μ_p series included): " + sh.formula(),
        "",
        "## Hits by group",
        "",
        "| predictor | " + " | ".join(groups) + " |",
        "|---|" + "---|" * len(groups),
    ]
    for key, label in PREDICTORS.items():
        s = result["scores"].get(key, {})
        cells = [f"{s[g][0]}/{s[g][1]}" if g in s else "—" for g in groups]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Every point",
        "",
        "| point | set | f nominal | μ_p / μ_w | θ measured / predicted (°) | measured | inputs (training fit) "
        "| p | left out | φ_u criterion (measured θ) | Mellmann | outside the mapped range |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]

    def cell(r, key):
        p, t = r.get(key) or "", _three(r)
        return f"**{p}**" if p and t and p != t else p or "—"

    for r in sorted(rows, key=lambda r: (r["set"] != TRAINING, r["set"], r["inputs"].fill, r["name"])):
        i = r["inputs"]
        left = r.get("pred_inputs_loso") or r.get("pred_shipped_loso") or ""
        lines.append(
            f"| {r['name']} | {r['set']} | {i.fill:.3f} | {i.mu_p:g} / {i.mu_w:g} | {r['theta_deg']:.1f} / "
            f"{r['theta_pred_deg']:.1f} | {r['regime_class']} | {cell(r, 'pred_inputs')} | {r['p_inputs']:.2f} | "
            f"{cell({**r, 'x': left}, 'x')} | {cell(r, 'pred_composite_upper')} | {cell(r, 'pred_mellmann3')} | "
            f"{r['outside'] or ''} |"
        )
    atomic_write_text(path, "\n".join(lines) + "\n")
    return path


#: Marker colour and shape by the measured regime class.
STYLE = {NO_SLIP: ("tab:blue", "o"), WALL_SLIP: ("tab:orange", "^"), BULK: ("tab:red", "s")}


def figure(path: Path, rows: Sequence[dict], result: dict) -> list[Path]:
    """Two panels: the wall-layer criterion from inputs against the nominal fill (the training fit's
    φ_c, its gap), and the measured θ against θ̂ (rolling beds on the line, slipping beds below).

    Filled: training; open: held out; grey: outside the training fit's range; × a miss of the
    training fit's three-class prediction.
    """
    from .. import figstyle as fs

    tr = result["training"]
    fig, axes = fs.subplots(1, 2, figsize=(12.0, 4.8))
    ax = axes[0]
    ax.axhspan(*tr.gap_deg, color="tab:green", alpha=0.15, lw=0)
    ax.axhline(tr.phi_c_deg, color="tab:green", lw=1.2,
               label=f"fitted $\\varphi_c$ = {tr.phi_c_deg:.1f}° (slip below; band: the fit's gap)")  # fmt: skip
    for r in rows:
        i, cls = r["inputs"], r["regime_class"]
        if cls not in STYLE:
            continue
        colour, marker = STYLE[cls]
        marker = "P" if i.lifters else marker  # no slip by the declared rule, whatever the score
        face = "none" if r["set"] != TRAINING else colour
        edge = "0.6" if r.get("outside") else colour
        for a, (x, y) in zip(axes, ((i.fill, tr.score_deg(i)), (r["theta_pred_deg"], r["theta_deg"])), strict=True):
            a.scatter([x], [y], marker=marker, s=36, facecolors=face, edgecolors=edge, linewidths=1.2, zorder=3)
            if r.get("pred_inputs") and r["pred_inputs"] != cls:
                a.scatter([x], [y], marker="x", s=30, color="black", zorder=4)
    ax.set_xlabel("fill level f (nominal, from the scene)")
    ax.set_ylabel(f"$\\varepsilon + \\hat\\theta$ + {tr.k_deg:.2f}° ln($\\mu_w$/0.7) (°)")
    ax.set_title("the wall-layer criterion from inputs alone", fontsize=9)
    ax = axes[1]
    lo, hi = 8.0, 42.0
    ax.plot([lo, hi], [lo, hi], color="0.4", lw=0.8, ls=":", label="θ measured = θ̂ (a rolling bed)")
    ax.set_xlim(24.0, 31.0)
    ax.set_ylim(lo, hi)
    ax.set_xlabel("θ̂, the rolling bed's θ from inputs (°)")
    ax.set_ylabel("θ measured (°)")
    ax.set_title(f"θ̂ (σ {tr.theta.sigma_deg:.2f}° on the training rolling beds): slip lowers θ", fontsize=9)
    fig.suptitle("the regime predicted from a scene's inputs (slipmap --predict), fitted on the training set",
                 fontsize=10)  # fmt: skip
    fig.tight_layout(rect=(0, 0.12, 1, 0.95))
    from matplotlib.lines import Line2D

    def proxy(marker, colour, face, label, **kw):
        return Line2D([], [], ls="none", marker=marker, markersize=7, markerfacecolor=face,
                      markeredgecolor=colour, color=colour, label=label, **kw)  # fmt: skip

    handles = [proxy(m, c, c, f"{cls} (filled: training; open: held out)") for cls, (c, m) in STYLE.items()]
    handles += [
        proxy("P", "tab:blue", "tab:blue", "lifters: no slip by the declared rule"),
        proxy("o", "0.6", "none", "grey edge: outside the training fit's range"),
        proxy("x", "black", "black", "× a miss of the training fit's prediction"),
        *axes[0].get_legend_handles_labels()[0],
        *axes[1].get_legend_handles_labels()[0],
    ]
    fig.legend(handles=handles, loc="lower center", ncol=4, frameon=False, fontsize=8)
    return fs.save(fig, path)


def write_model(path: Path, predictor: Predictor, result: dict) -> Path:
    d = predictor.to_json()
    d["notes"] = {
        "fitted_by": "python -m liggghts_drum slipmap --criterion (liggghts_drum/slipmap/predict.py)",
        "scores": result["scores"],
    }
    atomic_write_text(path, json.dumps(d, indent=1, ensure_ascii=False) + "\n")
    return path


def command(scene_path: str) -> int:
    """``slipmap --predict SCENE.toml``: print the predicted regime; bad values are one-line errors."""
    from ..scene import load as load_scene

    scene = load_scene(scene_path)
    model = load_model()
    i = Inputs.of_scene(scene)
    p = model.predict(i)
    print(f"scene: {scene.name}  (μ_p {i.mu_p:g}, μ_w {i.mu_w:g}, fill {i.fill:.3f} nominal, Fr {i.froude:.3g}, "
          f"D/d_p {i.d_over_dp:.1f}, {i.shape}{', lifters' if i.lifters else ''})")  # fmt: skip
    print(f"predicted regime: {p.line()}")
    print(
        f"from inputs: θ̂ {p.theta_deg:.1f}° ± {model.theta.sigma_deg:.1f}°, ε {p.eps_deg:.1f}°, "
        f"φ̂_u {p.upper_arc_deg:.1f}°"
    )
    return 0
