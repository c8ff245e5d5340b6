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

``choose(scene, needs, studies) -> (scene, model)`` is the same choice with accuracies in physical
units (``--accuracy``; the campaign's claims, :mod:`liggghts_drum.campaign.adequacy`): a model is
adequate when its measured |bias| + error is within ``fraction`` of each need (:func:`judge`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import data
from .biasmodel import tvp_bias
from .errors import InputError
from .overrides import RESEED_SUFFIX, apply_overrides, knob_overrides
from .scene import Scene, derive

#: The quantities a study compares, and the p-value below which a difference is significant.
QUANTITIES = ("tvp", "spin", "theta", "wall")
ALPHA = 0.05
SELECTABLE = ("dt", "kn", "axial", "wall", "skin", "combined")
STUDY_FILE = data.STUDY_FILE
#: The model record's name for a scene run as it is written (no reduced model): the one spelling,
#: read and written by selection, the campaign and the slip map (:func:`model_name`).
AS_WRITTEN = "as written"


def model_name(model: dict | None) -> str:
    """A model record's name; a missing record, or one without a name, is the scene as written."""
    return (model or {}).get("name", AS_WRITTEN)


def as_written(why: str, **extra: Any) -> dict:
    """The model record of a scene run as written, saying why (``extra``: more keys of the record)."""
    return {"name": AS_WRITTEN, **extra, "why": why}


#: Folders of the user's own studies, ``os.pathsep``-separated (``--studies DIR`` adds to it): every
#: ``tradeoff.json`` below them counts, e.g. what ``tradeoff --design family SCENE --publish DIR`` wrote.
STUDIES_ENV = "LIGGGHTS_DRUM_STUDIES"


def user_study_files(folders: Iterable[str | Path] | None = None) -> list[Path]:
    """Every ``tradeoff.json`` below the user's study folders (default: those of :data:`STUDIES_ENV`).

    A folder that does not exist, or holds no study, is an InputError naming it: evidence the user
    pointed at must not be skipped without a word.
    """
    if folders is None:
        folders = [p for p in os.environ.get(STUDIES_ENV, "").split(os.pathsep) if p.strip()]
    found = []
    for folder in folders:
        d = Path(folder)
        if d.is_file() and d.name == STUDY_FILE:
            found.append(d)
            continue
        files = sorted(d.rglob(STUDY_FILE)) if d.is_dir() else []
        if not files:
            raise InputError(
                "--studies",
                str(d),
                f"a folder holding {STUDY_FILE} files (tradeoff --design family SCENE --publish DIR writes one)"
                + ("" if d.is_dir() else "; it does not exist"),
            )
        found.extend(files)
    return found


def default_studies() -> list[dict]:
    """The shipped studies (``docs/tradeoff/*/tradeoff.json`` in a checkout) and the user's own (:data:`STUDIES_ENV`).

    None installed is a SetupError (:func:`liggghts_drum.data.study_files`), not an empty list
    that would run every scene as written; a user's study that does not load is an InputError.
    """
    shipped = [load_study(f) for f in data.study_files()]
    # a user's study is named by where it is (its recorded source is where it was published from)
    return shipped + [{**load_study(f), "source": str(f)} for f in user_study_files()]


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
    if not (isinstance(data, dict) and isinstance(data.get("rows"), list) and isinstance(data.get("kind"), dict)):
        raise InputError("tradeoff study", str(f), f"a {STUDY_FILE} written by the tradeoff study (no rows or kind)")
    data.setdefault("source", str(f))  # where it was published from: the name models record
    data["loaded_from"] = str(f.resolve())  # where it is now: its published points are beside it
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


#: How far a family study reaches beyond D/d_p (1.5x, :func:`_beyond_reach`): a factor in each group
#: the transfer study found a reduced model's bias moves with (docs/tradeoff.md § What it found): L/d_p
#: (the end caps' share: TVP, wall ratio, spin) and Fr (θ). Test set 2's T2_D26 (L 28 d_p, Fr 0.018)
#: took the paper's 51 d_p, Fr 0.0056 family study on its D/d_p alone, and the slice read θ 1.86° high
#: against 0.35° allowed.
FAMILY_REACH = {"length_over_dp": ("L/d_p", 1.5), "froude": ("Fr", 1.5)}


def _beyond_reach(ratio: float, scene_groups: dict, cand: Candidate) -> str | None:
    """Why ``cand``'s study does not reach a scene of D/d_p ``ratio`` and ``scene_groups`` (None: it
    does; a group the study lacks counts as reached). The one family rule of size, for the choice and
    for ``family_evidence`` alike."""
    if not _same_size(ratio, cand.d_over_dp, 1.5):
        return "study drum size differs (D/d_p)"
    for name, (label, limit) in FAMILY_REACH.items():
        a, b = scene_groups.get(name), cand.groups.get(name)
        if a and not _same_size(float(a), b, limit):
            return f"study drum differs ({label} {float(b):.3g}, the scene's {float(a):.3g}: more than {limit:g}x)"
    return None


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
        if s.get("kind") != kind or s.get("transfer_role"):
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
    scene: Scene,
    tolerance: float | None,
    accuracy: str | None = None,
    fraction: float | None = None,
    studies: Sequence[dict] | None = None,
    transfer: bool = True,
) -> tuple[Scene, dict | None]:
    """``model = auto``: the cheapest studied variant within ``tolerance`` or ``accuracy`` (None: as written).

    ``tolerance`` is in error-bar units (:func:`choose_model`);
    ``accuracy`` in physical units, e.g. ``"tvp=0.02,theta_deg=0.5,wall=0.01"``
    (:func:`choose`: measured |bias| + error within ``fraction``
    of each). With no study for this kind and size of scene the scene is returned unchanged and
    the evidence says why. ``studies``: the evidence to choose from (default: the shipped studies,
    :func:`default_studies`). ``transfer``: judge a scene outside every family study with the bias
    model (:func:`choose`).
    """
    if tolerance is None and accuracy is None:
        return scene, None
    studies = default_studies() if studies is None else studies
    if accuracy is not None:
        needs = parse_accuracy(accuracy)
        chosen, model = choose(scene, needs, studies, fraction=fraction or DEFAULT_FRACTION, transfer=transfer)
        reason = (
            f"{model['name']} (predicted {model['predicted_speedup']:.3g}x cheaper) is adequate for "
            f"{accuracy} at {model['fraction']:.2g} of each"
            if model["name"] != AS_WRITTEN
            else f"as written: {model.get('why')}"
        )
        return chosen, {"accuracy": accuracy, "reason": reason, **model}
    return choose_model(scene, tolerance, studies)


# --- in physical units (``--accuracy``; the campaign's claims use the same rule) ----------------------
#
# A reduced model of a scene family has a measured bias on each quantity: its value minus the full
# model's in a study of the same kind of scene. It is adequate for a needed accuracy when
# max over the study's twins of (|bias_i| + error_i) <= fraction x accuracy (:func:`judge`); the
# cheapest adequate model wins (:func:`choose`). The campaign (:mod:`liggghts_drum.campaign.adequacy`)
# turns each claim of a paper into a :class:`Need`; ``--accuracy`` turns a user's text into needs
# (:func:`parse_accuracy`).

DEFAULT_FRACTION = 1.0 / 3.0
#: ``--accuracy`` keys and the quantity each stands for.
ACCURACY_KEYS = {
    "tvp": "tvp_bias_rel",  # RMS TVP difference over omega R, the runs' own noise out (biasmodel.tvp_bias)
    "theta_deg": "summary.angle_of_repose_deg",
    "wall": "summary.wall.velocity_ratio",
    "spin": "summary.wall.spin_over_omega",
    "fill": "summary.fill_level",
}
LABELS = ("summary.regime",)


@dataclass
class Candidate:
    """A reduced model of one study: its settings and, per quantity, the twins' (bias, error)."""

    study: str
    name: str
    params: dict
    kind: dict
    d_over_dp: float | None
    biases: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    #: The study's dimensionless groups (:mod:`liggghts_drum.groups`; empty: an old study without them).
    groups: dict[str, float] = field(default_factory=dict)
    labels: dict[str, list[tuple[Any, Any]]] = field(default_factory=dict)
    cpu_per_particle_step: float = math.nan  # relative to the reference
    twins: list[str] = field(default_factory=list)
    #: Per claim id, the bias of the claim's own quantity measured with this model (a ``profiles``
    #: claim's pair, :mod:`liggghts_drum.campaign.pairs`): it bounds that claim instead of ``biases``.
    claim_biases: dict[str, list[tuple[float, float]]] = field(default_factory=dict)

    def _measured(self, quantity: str, claim: str | None = None) -> list[tuple[float, float]]:
        got = self.claim_biases.get(claim) if claim is not None else None
        return [(b, e) for b, e in (got if got is not None else self.biases.get(quantity, [])) if math.isfinite(b)]

    def bound(self, quantity: str, claim: str | None = None) -> float | None:
        """``max_i |bias_i| + error_i`` over the twins (None: the study did not measure it); the
        claim's own measurement (:attr:`claim_biases`) where there is one."""
        got = self._measured(quantity, claim)
        if not got:
            return None
        return max(abs(b) + (e if math.isfinite(e) else 0.0) for b, e in got)

    def bias(self, quantity: str, claim: str | None = None) -> tuple[float, float] | None:
        """Mean bias over the twins and its error (for the report)."""
        got = self._measured(quantity, claim)
        if not got:
            return None
        n = len(got)
        mean = sum(b for b, _ in got) / n
        err = math.sqrt(sum((e if math.isfinite(e) else 0.0) ** 2 for _, e in got)) / n
        return mean, err


def _quantities(row: dict) -> dict[str, tuple]:
    q = row.get("quantities") or {}
    return {k: tuple(v) if isinstance(v, (list, tuple)) else (v, math.nan) for k, v in q.items()}


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def candidates(studies: Iterable[dict]) -> list[Candidate]:
    """Every selectable reduced model of the studies, its twins (same settings, other seeds) merged."""
    out: list[Candidate] = []
    for st in studies:
        if st.get("transfer_role"):  # a point of the transfer study: evidence through the bias model only
            continue
        rows = st.get("rows") or []
        ref = next((r for r in rows if r.get("knob") == "reference" and r.get("status") == "done"), None)
        if ref is None:
            continue
        ref_q = _quantities(ref)
        by_params: dict[str, Candidate] = {}
        for r in rows:
            if r.get("knob") not in SELECTABLE or r.get("status") != "done":
                continue
            key = repr(sorted((r.get("params") or {}).items()))
            cand = by_params.get(key)
            if cand is None:
                cand = by_params[key] = Candidate(
                    study=st.get("source", "?"),
                    name=r["variant"].removesuffix(RESEED_SUFFIX),
                    params=dict(r.get("params") or {}),
                    kind=st.get("kind") or {},
                    d_over_dp=st.get("d_over_dp"),
                    groups=dict(st.get("groups") or {}),
                    cpu_per_particle_step=_relative_cpu(r, ref),
                )
            cand.twins.append(r["variant"])
            var_q = _quantities(r)
            for qname, (v, e) in var_q.items():
                if qname in LABELS:
                    cand.labels.setdefault(qname, []).append((v, ref_q.get(qname, (None,))[0]))
                    continue
                rv, re_ = ref_q.get(qname, (math.nan, math.nan))
                if _num(v) and _num(rv):
                    err = math.hypot(e if _num(e) else 0.0, re_ if _num(re_) else 0.0)
                    cand.biases.setdefault(qname, []).append((float(v) - float(rv), err))
            if _num(r.get("tvp_rms_rel")):
                # already a difference (noise included), so it is its own bound
                cand.biases.setdefault("tvp_rms_rel", []).append((float(r["tvp_rms_rel"]), 0.0))
            tb = tvp_bias(r)
            if tb is not None:  # the same without the two runs' own noise: what --accuracy tvp judges
                cand.biases.setdefault("tvp_bias_rel", []).append((tb, 0.0))
        out.extend(by_params.values())
    return out


def _relative_cpu(row: dict, ref: dict) -> float:
    try:
        return (row["cpu_s"] / row["particle_steps"]) / (ref["cpu_s"] / ref["particle_steps"])
    except (KeyError, TypeError, ZeroDivisionError):
        return 1.0


@dataclass(frozen=True)
class Need:
    """What one claim needs of a model: the quantity, the accuracy (physical units) and why."""

    claim: str
    quantity: str
    tolerance: float | None
    source: str  # "tol" | "spread" | "resolution" | "label" | "accuracy"


def parse_accuracy(text: str) -> list[Need]:
    """``tvp=0.02,theta_deg=0.5,wall=0.01`` as needs (TVP as a fraction of omega R)."""
    needs = []
    for part in (p.strip() for p in str(text).split(",") if p.strip()):
        key, _, val = part.partition("=")
        key = key.strip()
        if key not in ACCURACY_KEYS:
            raise InputError("--accuracy", part, "key=value pairs with keys " + ", ".join(ACCURACY_KEYS))
        try:
            tol = float(val)
        except ValueError:
            raise InputError("--accuracy", part, f"a number after '{key}=' (physical units)") from None
        if not (tol > 0 and math.isfinite(tol)):
            raise InputError("--accuracy", part, "a positive accuracy")
        needs.append(Need(f"accuracy.{key}", ACCURACY_KEYS[key], tol, "accuracy"))
    if not needs:
        raise InputError("--accuracy", text, "at least one key=value pair, e.g. tvp=0.02,theta_deg=0.5,wall=0.01")
    return needs


#: ``--adequacy-rule``: how a reduced model's bias is bounded. ``twins`` (the default): the family
#: study's own ``max_i(|bias_i| + error_i)``; ``pooled``: for the quantities of
#: :data:`liggghts_drum.biasmodel.POOLED` (held-out coverage shown), the bias of the slice pooled over
#: every measured drum (:func:`liggghts_drum.biasmodel.pooled`), its 90 % interval's larger end; the
#: twins' bound is kept beside it in the record (``bound_twins``).
RULES = ("twins", "pooled")


def pooled_bounds(studies: Iterable[dict]) -> dict:
    """``quantity -> Prediction`` of :func:`liggghts_drum.biasmodel.pooled` for every pooled quantity."""
    from . import biasmodel

    studies = list(studies)
    got = {q: biasmodel.pooled(studies, q) for q in biasmodel.POOLED}
    return {q: p for q, p in got.items() if p is not None}


def judge(cand: Candidate, needs: Sequence[Need], fraction: float, pooled: dict | None = None) -> tuple[bool, dict]:
    """Is ``cand`` adequate for every need? Returns the verdict and the per-need evidence.

    ``pooled``: :func:`pooled_bounds` (``--adequacy-rule pooled``): for those quantities a candidate
    of the pooled reduced model is bounded by the pooled bias, not its own twins.
    """
    from .biasmodel import is_knob

    pooled = pooled if pooled and is_knob(cand.params) else {}
    ok, detail = True, {}
    for n in needs:
        if n.quantity in LABELS:
            pairs = cand.labels.get(n.quantity, [])
            good = bool(pairs) and all(v == r for v, r in pairs)
            detail[n.claim] = {
                "quantity": n.quantity,
                "labels": pairs,
                "adequate": good,
                "why": "same label in every twin" if good else "label differs or not measured",
            }
        else:
            own = n.claim in cand.claim_biases  # measured on the claim itself: no pooled bound replaces it
            bound = cand.bound(n.quantity, n.claim)
            b = cand.bias(n.quantity, n.claim)
            pool = None if own else pooled.get(n.quantity)
            twins_bound = bound
            if pool is not None:
                bound = pool.bound
            # A claim without a tolerance of its own (ordering, threshold) needs the accuracy of its
            # margin, known only after the run: accept a model whose bound is below the quantity's
            # resolution, and let the verdict decide (``provisional``; reproduce escalates a point
            # whose verdict is within the bound to the scene as written).
            provisional = n.source == "resolution"
            frac = 1.0 if provisional else fraction
            limit = None if n.tolerance is None else frac * n.tolerance
            good = bound is not None and limit is not None and bound <= limit
            what = (
                f"pooled |bias| up to {bound:.3g} ({pool.n} drums, 90 %; the twins' {twins_bound:.3g})"
                if pool is not None and twins_bound is not None
                else f"pooled |bias| up to {bound:.3g} ({pool.n} drums, 90 %)"
                if pool is not None
                else f"the claim's own |bias| + error {bound:.3g} ({len(cand.claim_biases[n.claim])} combinations)"
                if own and bound is not None
                else f"|bias| + error {bound:.3g}"
                if bound is not None
                else ""
            )
            if bound is None:
                why = "not measured by the study"
            elif provisional:
                why = f"{what} {'<=' if good else '>'} resolution {n.tolerance:.3g}" + (
                    "; decided after the run: the verdict's margin must exceed the bound" if good else ""
                )
            else:
                why = f"{what} {'<=' if good else '>'} {fraction:.2g} x {n.tolerance:.3g}"
            detail[n.claim] = {
                "quantity": n.quantity,
                "tolerance": n.tolerance,
                "tolerance_from": n.source,
                "fraction": frac,
                "limit": limit,
                "bias": None if b is None else b[0],
                "bias_err": None if b is None else b[1],
                "bound": bound,
                "adequate": good,
                "provisional": provisional and good,
                "why": why,
            }
            if pool is not None:
                detail[n.claim].update(rule="pooled", bound_twins=twins_bound, pooled=pool.to_dict())
            if own:
                detail[n.claim].update(evidence="claim", bound_quantity=cand.bound(n.quantity))
        ok = ok and detail[n.claim]["adequate"]
    return ok, detail


def predicted_cost(scene: Scene, rel_cpu: float = 1.0) -> float:
    """Particle-steps of the whole run, times the model's CPU per particle-step relative to the full model."""
    d = derive(scene)
    return float(d.total_steps) * d.n_particles * (rel_cpu if math.isfinite(rel_cpu) else 1.0)


def choose(
    scene: Scene,
    needs: Sequence[Need],
    studies: Iterable[dict],
    *,
    fraction: float = DEFAULT_FRACTION,
    transfer: bool = False,
    rule: str = "twins",
    claim_evidence: Mapping[tuple[str, str], Mapping[str, list[tuple[float, float]]]] | None = None,
) -> tuple[Scene, dict]:
    """The cheapest reduced model of ``scene`` adequate for ``needs``, or the scene as written.

    ``claim_evidence``: ``(study source, model name) -> {claim id: [(bias, error), ...]}``, a claim's
    own quantity measured with that study's model (:func:`liggghts_drum.campaign.pairs.pair_evidence`);
    it bounds that claim for that candidate instead of the quantity's twins.

    ``rule``: how a model's bias is bounded (:data:`RULES`; ``pooled`` is recorded as ``rule`` in
    the model record, ``twins`` is not, so records of the default rule stay what they were).

    Returns the scene to run and the model record (``name``, ``overrides``, ``study``, per-claim
    ``adequacy``, ``predicted_speedup``, and ``rejected`` with the reason of every other candidate).
    With ``transfer``, a scene that no family study of its kind and size covers is judged with the
    bias model of :mod:`liggghts_drum.biasmodel` (:func:`_transferred`); the campaign and the slip map
    keep it off, so their committed plans stay what they were.
    """
    studies = list(studies)
    if not (0 < fraction <= 1):
        raise InputError("--adequacy-fraction", fraction, "a fraction in (0, 1]")
    if rule not in RULES:
        raise InputError("--adequacy-rule", rule, " or ".join(RULES))
    pooled = pooled_bounds(studies) if rule == "pooled" else None
    kind = scene_kind(scene)
    full_cost = predicted_cost(scene)
    best: tuple[float, Scene, Candidate, dict] | None = None
    rejected = []
    ratio = scene.drum.diameter_m / derive(scene).d_p_m
    from . import groups as groups_mod  # at call time, as _transferred imports it

    scene_groups = groups_mod.of_scene(scene)
    cands = candidates(studies)  # every study parsed once: the loop, the family test and the reason use them
    for cand in cands:
        cand.claim_biases = {k: list(v) for k, v in (claim_evidence or {}).get((cand.study, cand.name), {}).items()}
    family = False  # a family study of this kind reaches the scene (plan_studies asks)
    for cand in cands:
        if cand.kind != kind:
            continue
        beyond = _beyond_reach(ratio, scene_groups, cand)
        if beyond:
            rejected.append({"model": cand.name, "study": cand.study, "why": beyond})
            continue
        family = True
        if "slice_dp" in cand.params and scene.drum.end_caps == "periodic":
            rejected.append({"model": cand.name, "study": cand.study, "why": "scene is a periodic slice already"})
            continue
        good, detail = judge(cand, needs, fraction, pooled)
        if not good:
            rejected.append(
                {
                    "model": cand.name,
                    "study": cand.study,
                    "why": "; ".join(f"{k}: {v['why']}" for k, v in detail.items() if not v["adequate"]),
                }
            )
            continue
        reduced = apply_overrides(scene, knob_overrides(scene, cand.params))
        cost = predicted_cost(reduced, cand.cpu_per_particle_step)
        if cost < full_cost and (best is None or cost < best[0]):
            best = (cost, reduced, cand, detail)
    base = {
        "fraction": fraction,
        **({"rule": rule} if rule != "twins" else {}),
        "needs": [n.__dict__ for n in needs],
        "kind": kind,
        "rejected": rejected,
        "family_evidence": family,  # a family study of this kind and size exists (plan_studies asks)
    }
    if best is None and transfer and not family:
        # No family study of this kind and size: the bias measured over other drums, where it is
        # measured (the family rule above still wins wherever such a study exists).
        return _transferred(scene, needs, studies, fraction, base)
    if best is None:
        why = (
            "no study of this kind of scene"
            if not rejected and not any(c.kind == kind for c in cands)
            else "no studied reduced model is adequate for every claim"
        )
        return scene, as_written(why, **base)
    cost, reduced, cand, detail = best
    overrides = knob_overrides(scene, cand.params)
    return reduced, {
        "name": cand.name,
        "params": cand.params,
        "overrides": overrides,
        "study": cand.study,
        "twins": cand.twins,
        "adequacy": detail,
        "predicted_speedup": full_cost / cost,
        **base,
    }


# --- the bias model's judgement (issue 21) ------------------------------------------------------------

#: What the transfer study held fixed: a scene must match it for the bias model to speak for it.
TRANSFER_CONDITIONS = "flat end caps, the primitive wall, the LIGGGHTS engine, dt <= t_col/30"


def _transfer_conditions(scene: Scene) -> list[str]:
    bad = []
    if scene.drum.end_caps != "flat":
        bad.append(f"drum.end_caps = {scene.drum.end_caps!r} (measured: 'flat'; a periodic slice is reduced already)")
    if scene.drum.wall != "primitive":
        bad.append(f"drum.wall = {scene.drum.wall!r} (measured: 'primitive')")
    if scene.engine.name != "liggghts":
        bad.append(f"engine.name = {scene.engine.name!r} (measured: 'liggghts')")
    if scene.run.dt_fraction > (1.0 / 30.0) * (1 + 1e-9):
        bad.append(f"run.dt_fraction = {scene.run.dt_fraction:.4g} (measured against references at <= 1/30)")
    return bad


def _transferred(scene: Scene, needs: Sequence[Need], studies: list[dict], fraction: float, base: dict):
    """The cheapest reduced model of :data:`biasmodel.KNOBS` whose predicted bias is adequate for ``needs``.

    Each knob's bias model is fitted on the transfer points that measured it. A knob is adequate
    when, for every need, the larger end of its predicted bias's interval is within ``fraction`` x
    the accuracy. The scene runs as written (with the reason) outside the measured range of any group,
    under other conditions than the study's, for a need the model does not predict, or when no knob
    is adequate; the record names, per knob, the predicted bias and interval of every need.
    """
    from . import biasmodel, groups

    g = groups.of_scene(scene)
    record: dict = {**base, "evidence": "transfer", "groups": g, "knobs": {}}
    conditions = _transfer_conditions(scene)
    best = None
    for name, knob in biasmodel.KNOBS.items():
        model = biasmodel.BiasModel.from_studies(studies, knob)
        entry: dict = {
            "fitting_set": [p.name for p in model.points],
            "nearest": model.nearest(g) if model.points else [],
        }
        record["knobs"][name] = entry
        if not model.fits:
            entry["why"] = "no transfer points measured it"
            continue
        outside = conditions + model.outside(g)
        if outside:
            entry.update(outside=outside, ranges={k: list(v) for k, v in model.ranges().items()})
            entry["why"] = "outside the transfer study's range: " + "; ".join(outside)
            continue
        preds = model.predict(g)
        detail, ok = {}, True
        for n in needs:
            p = preds.get(n.quantity)
            if n.quantity in LABELS or p is None or n.tolerance is None:
                detail[n.claim] = {"quantity": n.quantity, "adequate": False, "why": "not predicted by the bias model"}
                ok = False
                continue
            limit = fraction * n.tolerance
            good = p.bound <= limit
            detail[n.claim] = {
                "quantity": n.quantity,
                "tolerance": n.tolerance,
                "tolerance_from": n.source,
                "fraction": fraction,
                "limit": limit,
                **p.to_dict(),
                "adequate": good,
                "why": f"predicted bias {p.mean:.3g} in [{p.lo:.3g}, {p.hi:.3g}] "
                f"({int(100 * biasmodel.CONFIDENCE)} %): |bias| up to {p.bound:.3g} "
                f"{'<=' if good else '>'} {fraction:.2g} x {n.tolerance:.3g}",
            }
            ok = ok and good
        entry.update(adequacy=detail, interpolated=model.interpolated(g))
        if not ok:
            entry["why"] = "not adequate: " + "; ".join(
                f"{k}: {v['why']}" for k, v in detail.items() if not v["adequate"]
            )
            continue
        overrides = knob_overrides(scene, knob)
        reduced = apply_overrides(scene, overrides)
        rel = model.cpu_per_particle_step()
        cost, full = predicted_cost(reduced, rel), predicted_cost(scene)
        entry.update(predicted_speedup=full / cost)
        if cost >= full:
            entry["why"] = "not cheaper than the scene as written"
            continue
        if best is None or cost < best[0]:
            best = (cost, name, knob, reduced, overrides, model, entry, full)
    if best is None:
        why = "; ".join(f"{k}: {v.get('why')}" for k, v in record["knobs"].items())
        outside = sorted({o for v in record["knobs"].values() for o in v.get("outside", [])})
        return scene, {
            "name": AS_WRITTEN,
            **record,
            **({"outside": outside} if outside else {}),
            "why": f"no family study of this kind and size; by the transfer study's bias model: {why}",
        }
    cost, name, knob, reduced, overrides, model, entry, full = best
    return reduced, {
        "name": name,
        "params": dict(knob),
        "overrides": overrides,
        "study": "bias model over " + ", ".join(p.name for p in model.points),
        "twins": [],
        **record,
        "fitting_set": entry["fitting_set"],
        "nearest": entry["nearest"],
        "adequacy": entry["adequacy"],
        "interpolated": entry["interpolated"],
        "predicted_speedup": full / cost,
        "cpu_per_particle_step_vs_as_written": model.cpu_per_particle_step(),
    }


def family_study_cost(scene: Scene, rel_cpu: float = 1.1) -> dict:
    """What a family study of ``scene`` would cost, in particle-steps, and from how many runs it pays.

    The study (``tradeoff SCENE --design family``) is the scene as written plus the reduced model at two
    seeds; its as-written run is a result of its own. So ``n`` runs of this kind cost ``n x as written``
    without it and ``as written + (n + 1) x reduced`` with it (if the study finds the reduced model
    adequate): it pays from the smallest ``n`` where the second is less. ``rel_cpu``: the reduced
    model's CPU per particle-step relative to as written (1.0-1.24 in the shipped studies).

    >>> from liggghts_drum.scene import load
    >>> from liggghts_drum import data
    >>> c = family_study_cost(load(data.scene_file("base")))
    >>> c["pays_from_runs"], round(c["as_written_particle_steps"] / c["reduced_particle_steps"])
    (2, 14)
    """
    from .biasmodel import KNOB

    aw = predicted_cost(scene)
    red = predicted_cost(apply_overrides(scene, knob_overrides(scene, KNOB)), rel_cpu)
    pays = next((n for n in range(1, 1000) if aw + (n + 1) * red < n * aw), None) if red < aw else None
    return {
        "as_written_particle_steps": aw,
        "reduced_particle_steps": red,
        "study_particle_steps": aw + 2 * red,
        "pays_from_runs": pays,
        "rule": "n runs: n x as written without the study, as written + (n + 1) x reduced with it",
    }


@dataclass(frozen=True)
class StudyPlan:
    """A family study a sweep could run first: its scene, the points it would cover, and the break-even.

    ``as_written``: particle-steps of the covered points as written; ``with_study``: the study (the
    representative as written plus the reduced model at two seeds) and every covered point reduced.
    The saving assumes the study finds the reduced model adequate; if it does not, the points run as
    written and the study's cost is the price of knowing.
    """

    scene: Scene
    points: tuple[str, ...]
    as_written: float
    with_study: float

    @property
    def pays(self) -> bool:
        return self.with_study < self.as_written

    def to_dict(self) -> dict:
        return {
            "scene": self.scene.name,
            "points": list(self.points),
            "as_written_particle_steps": self.as_written,
            "with_study_particle_steps": self.with_study,
            "pays": self.pays,
        }


def plan_studies(written: Sequence[Scene], models: Sequence[dict | None]) -> list[StudyPlan]:
    """The family studies that would give evidence to the points that run as written for want of one.

    A point qualifies when its model record says ``as written`` and no family study of its kind and
    size exists (``family_evidence`` false: the bias model refused it or judged it inadequate, or there
    was no evidence at all) and a slice can reduce it (flat end caps). Points are grouped greedily,
    cheapest first: each group's cheapest point is studied and covers every qualifying point of its
    kind within 1.5x its D/d_p (the family rule's reach).
    """
    from .biasmodel import KNOB

    todo = []
    for sc, m in zip(written, models, strict=True):
        if not m or m.get("name") != AS_WRITTEN or m.get("family_evidence", True) or sc.drum.end_caps != "flat":
            continue
        todo.append((predicted_cost(sc), sc))
    todo.sort(key=lambda t: t[0])
    plans, covered = [], set()
    for cost, rep in todo:
        if rep.digest() in covered:
            continue
        kind, ratio = scene_kind(rep), rep.drum.diameter_m / derive(rep).d_p_m
        group = [
            sc
            for _, sc in todo
            if sc.digest() not in covered
            and scene_kind(sc) == kind
            and _same_size(sc.drum.diameter_m / derive(sc).d_p_m, ratio, 1.5)
        ]
        covered.update(sc.digest() for sc in group)

        def reduced(sc: Scene) -> float:
            return predicted_cost(apply_overrides(sc, knob_overrides(sc, KNOB)), 1.1)

        with_study = cost + 2 * reduced(rep) + sum(reduced(sc) for sc in group)
        plans.append(
            StudyPlan(rep, tuple(sc.name for sc in group), sum(predicted_cost(sc) for sc in group), with_study)
        )
    return plans
