"""Adequate model selection: the cheapest studied variant whose error stayed within a tolerance.

``choose_model(scene, tolerance, study_results) -> (scene, evidence)``

* ``study_results``: studies as returned by :func:`load_study` (or a list of study folders /
  ``tradeoff.json`` files). Only a study of the same *kind* of scene counts (:func:`scene_kind`),
  and of a drum whose D/d_p is within ``max_size_ratio`` of the scene's (None: any size, with a
  warning in the evidence).
* A variant qualifies when its point finished and, for every quantity in ``quantities``, the
  difference from the reference is consistent with zero once the combined error bars are widened
  by ``tolerance`` (χ² p-value ≥ ``alpha``; ``tolerance = 1`` means "within the error bars") times
  the study's ``calibration`` of that quantity (the widening its replicates needed, ≥ 1; the block
  errors of a short run understate the run-to-run scatter).
* Only knobs that leave the question unchanged are candidates (``SELECTABLE``): not the run length
  or dump interval the user asked for, not the engine. Single-knob variants are never combined by
  this function: only combinations the study ran (``combined``) are offered, since two errors that
  each pass need not pass together.
* The variant's settings *as tested* (the reference's dt/t_col unless the variant changed it) are
  re-applied to *this* scene (:func:`~.study.knob_overrides`); a periodic slice only to a scene
  with the reference's end caps. Its
  cost predicted from this scene's particle-steps per simulated second times the study's measured
  CPU per particle-step relative to the reference. The cheapest prediction wins if it is cheaper
  than the scene as written; otherwise the scene is returned unchanged.

The evidence (study, tolerance, every candidate with its p-values, the choice and its predicted
speed-up) is a JSON-ready dict meant for ``run.json["model_selection"]``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from . import data
from .errors import InputError
from .overrides import apply_overrides, knob_overrides
from .scene import Scene, derive

#: The quantities a study compares, and the p-value below which a difference is significant.
QUANTITIES = ("tvp", "spin", "theta", "wall")
ALPHA = 0.05
SELECTABLE = ("dt", "kn", "axial", "wall", "skin", "combined")
STUDY_FILE = data.STUDY_FILE


def default_studies() -> list[dict]:
    """The measured studies shipped with the package (``docs/tradeoff/*/tradeoff.json`` in a checkout).

    None installed is a SetupError (:func:`liggghts_drum.data.study_files`), not an empty list
    that would run every scene as written.
    """
    return [load_study(f) for f in data.study_files()]


def p_value(chi2: float, n: float, tolerance: float = 1.0) -> float:
    """P(χ²_n ≥ chi2 / tolerance²): the p-value with every error bar widened by ``tolerance``."""
    if not (n and math.isfinite(chi2)) or tolerance <= 0:
        return math.nan
    from scipy import stats  # here: scipy.stats costs seconds, and every sweep imports this module

    return float(stats.chi2.sf(chi2 / tolerance**2, n))


def scene_kind(scene: Scene) -> dict[str, Any]:
    """What makes two scenes the same kind for the study: shape, lifters, fill class, wall friction class.

    Deliberately coarse (a study is costly); the evidence flags a study whose drum-to-particle
    size ratio differs from the scene's by more than 1.5x.
    """
    d = derive(scene)
    kind = {
        "shape": scene.particles.shape,
        "lifters": bool(scene.lifters.enabled),
        "fill": "low" if d.fill_level < 0.33 else "high",
        "low_wall_friction": bool(d.mu_wall < 0.5),
    }
    if scene.particles.shape == "clump":
        # the paper's Fig. 12: below d_b/d_p ~ 0.3 the wall layer spins, above ~ 0.4 it rolls
        kind["clump_class"] = "elongated" if scene.particles.db_ratio < 0.35 else "compact"
    return kind


def _cost_per_sim_s(scene: Scene) -> float:
    d = derive(scene)
    return d.n_particles / d.dt_s  # particle-steps per simulated second


def load_study(path: str | Path) -> dict:
    """A study folder (or its ``tradeoff.json``) as the dict :func:`choose_model` reads."""
    p = Path(path)
    f = p / STUDY_FILE if p.is_dir() else p
    try:
        data = json.loads(f.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(
            "tradeoff study", str(f), f"a readable {STUDY_FILE} written by the tradeoff study ({exc})"
        ) from None
    data.setdefault("source", str(f))
    return data


def _as_studies(study_results) -> list[dict]:
    if isinstance(study_results, dict):
        return [study_results]
    out = []
    for s in study_results or ():
        out.append(s if isinstance(s, dict) else load_study(s))
    return out


def _qualifies(
    row: dict, tolerance: float, alpha: float, quantities: Iterable[str], calibration: dict | None = None
) -> tuple[bool, dict]:
    ps = {}
    for q in quantities:
        c = (calibration or {}).get(q)
        t = tolerance * (max(1.0, float(c)) if c is not None and math.isfinite(float(c)) else 1.0)
        chi2 = row.get(f"{q}_chi2_eff", row.get(f"{q}_chi2"))
        n = row.get(f"{q}_n_eff", row.get(f"{q}_n"))
        ps[q] = p_value(float(chi2) if chi2 is not None else math.nan, float(n or 0), t)
    ok = all(math.isfinite(p) and p >= alpha for p in ps.values())
    return ok, ps


def _same_size(ratio: float, study_ratio, limit: float) -> bool:
    """True when the study's D/d_p is unknown or within a factor ``limit`` of the scene's ``ratio``."""
    return not study_ratio or 1 / limit <= ratio / float(study_ratio) <= limit


def choose_model(
    scene: Scene,
    tolerance: float,
    study_results,
    *,
    alpha: float = ALPHA,
    quantities: Iterable[str] = QUANTITIES,
    max_size_ratio: float | None = 1.5,
) -> tuple[Scene, dict]:
    """The cheapest studied variant of ``scene`` within ``tolerance``, and the evidence for it."""
    if not (isinstance(tolerance, (int, float)) and tolerance > 0 and math.isfinite(tolerance)):
        raise InputError("tolerance", tolerance, "a positive factor on the error bars (1 = within them)")
    quantities = tuple(quantities)
    kind = scene_kind(scene)
    base_cost = _cost_per_sim_s(scene)
    evidence: dict[str, Any] = {
        "tolerance": float(tolerance),
        "alpha": alpha,
        "quantities": list(quantities),
        "scene_kind": kind,
        "scene_digest_as_written": scene.digest(),
        "rule": "cheapest studied variant whose every quantity has chi2 p >= alpha "
        "with the error bars widened by the tolerance",
        "chosen": None,
        "candidates": [],
    }
    ratio = scene.drum.diameter_m / derive(scene).d_p_m
    studies, skipped = [], []
    for s in _as_studies(study_results):
        if s.get("kind") != kind:
            continue
        r = s.get("d_over_dp")
        if max_size_ratio and not _same_size(ratio, r, max_size_ratio):
            skipped.append(f"{s.get('source')}: study drum D/d_p = {float(r):.3g}, this scene's {ratio:.3g}")
            continue
        studies.append(s)
    if skipped:
        evidence["studies_skipped"] = skipped
    if not studies:
        evidence["reason"] = (
            "no tradeoff study for this kind and size of scene: scene runs as written"
            if skipped
            else "no tradeoff study for this kind of scene: scene runs as written"
        )
        return scene, evidence
    best = None
    for study in studies:
        ref = next((r for r in study["rows"] if r.get("knob") == "reference"), None)
        ref_rate = ref.get("particle_steps_per_cpu_s") if ref else None
        for row in study["rows"]:
            if row.get("knob") not in SELECTABLE:
                continue
            cand = {
                "study": study.get("source"),
                "variant": row["variant"],
                "knob": row["knob"],
                "params": row.get("params", {}),
            }
            if row.get("status") != "done" or f"{quantities[0]}_chi2" not in row:
                cand["rejected"] = f"not finished ({row.get('status')})"
                evidence["candidates"].append(cand)
                continue
            ok, ps = _qualifies(row, tolerance, alpha, quantities, study.get("calibration"))
            cand["p"] = ps
            if not ok:
                cand["rejected"] = "outside the tolerance: " + ", ".join(
                    q for q, p in ps.items() if not (math.isfinite(p) and p >= alpha)
                )
                evidence["candidates"].append(cand)
                continue
            settings = study.get("reference_settings", {})
            if (
                row["knob"] in ("axial", "combined")
                and "slice_dp" in row.get("params", {})
                and settings.get("end_caps", "periodic") != scene.drum.end_caps
            ):
                cand["rejected"] = (
                    f"slice studied against a {settings.get('end_caps', 'periodic')}-ended reference; "
                    f"this scene has {scene.drum.end_caps} ends"
                )
                evidence["candidates"].append(cand)
                continue
            # The variant as tested: the reference's dt/t_col unless the variant changed it.
            params = {
                **({"dt_fraction": settings["dt_fraction"]} if "dt_fraction" in settings else {}),
                **row.get("params", {}),
            }
            cand["applied_params"] = params
            try:
                new = apply_overrides(scene, knob_overrides(scene, params))
            except InputError as exc:
                cand["rejected"] = f"does not apply to this scene ({exc.one_line()})"
                evidence["candidates"].append(cand)
                continue
            rate = row.get("particle_steps_per_cpu_s")
            per_step = (
                (ref_rate / rate) if (ref_rate and rate and math.isfinite(ref_rate) and math.isfinite(rate)) else 1.0
            )
            speedup = base_cost / (_cost_per_sim_s(new) * per_step)
            cand.update(predicted_speedup=speedup, cpu_per_particle_step_vs_reference=per_step)
            evidence["candidates"].append(cand)
            if speedup > 1.0 and (best is None or speedup > best[2]["predicted_speedup"]):
                best = (new, row, cand, study)
    if best is None:
        evidence["reason"] = "no studied variant within the tolerance is cheaper than the scene as written"
        return scene, evidence
    new, row, cand, _ = best
    if hasattr(new.engine, "model"):  # once scene.py has engine.model: the chosen scene runs as written
        new = new.replace(**{"engine.model": "as_written"})
    study_ratio = best[3].get("d_over_dp")
    if not _same_size(ratio, study_ratio, 1.5):
        evidence["warning"] = (
            f"the study's drum is D/d_p = {float(study_ratio):.3g}, this scene's {ratio:.3g}: "
            "the evidence is from another size of drum"
        )
    evidence.update(
        chosen=row["variant"],
        knob=row["knob"],
        params=cand["applied_params"],
        overrides=knob_overrides(scene, cand["applied_params"]),
        predicted_speedup=cand["predicted_speedup"],
        p=cand["p"],
        study=cand["study"],
        scene_digest_chosen=new.digest(),
        reason=f"{row['variant']} agreed with the reference within the tolerance and is predicted "
        f"{cand['predicted_speedup']:.2f}x cheaper than the scene as written",
    )
    return new, evidence


def select_model(
    scene: Scene, tolerance: float | None, accuracy: str | None = None, fraction: float | None = None
) -> tuple[Scene, dict | None]:
    """``model = auto``: the cheapest studied variant within ``tolerance`` or ``accuracy`` (None: as written).

    ``tolerance`` is in error-bar units (:func:`choose_model`);
    ``accuracy`` in physical units, e.g. ``"tvp=0.02,theta_deg=0.5,wall=0.01"``
    (:func:`liggghts_drum.campaign.adequacy.choose`: measured |bias| + error within ``fraction``
    of each). With no study for this kind and size of scene the scene is returned unchanged and
    the evidence says why.
    """
    if accuracy is not None:
        # The one upward edge left: the physical-units rule is the campaign's (adequacy.choose,
        # claims and their tolerances); moving it below the sweep layer is a change to campaign/.
        from .campaign.adequacy import DEFAULT_FRACTION, choose, parse_accuracy

        needs = parse_accuracy(accuracy)
        chosen, model = choose(scene, needs, default_studies(), fraction=fraction or DEFAULT_FRACTION)
        reason = (
            f"{model['name']} (predicted {model['predicted_speedup']:.3g}x cheaper) is adequate for "
            f"{accuracy} at {model['fraction']:.2g} of each"
            if model["name"] != "as written"
            else f"as written: {model.get('why')}"
        )
        return chosen, {"accuracy": accuracy, "reason": reason, **model}
    if tolerance is None:
        return scene, None
    return choose_model(scene, tolerance, default_studies())
