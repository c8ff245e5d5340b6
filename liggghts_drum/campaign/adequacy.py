"""Adequacy from the question: is a reduced model accurate enough for the claims a point serves?

A claim decides with a tolerance in physical units (values.toml ``tol``: degrees, a fraction of the
wall speed, m/s; or the spread/threshold it asserts). A reduced model of a scene family (a periodic
slice, a coarser dt) has a **measured bias** on that claim's quantity: its value minus the full
model's, from a tradeoff study of the same family (``docs/tradeoff/<study>/tradeoff.json``, whose
rows carry every claim quantity with its block error). The model is **adequate for the claim** when

    max over the study's twins of ( |bias_i| + error_i )  <=  fraction x tolerance

(``fraction`` default 1/3, :data:`DEFAULT_FRACTION`), where ``error_i`` is the combined statistical
error of the two runs compared. Claims without a numeric tolerance of their own (orderings,
thresholds, trends) need the accuracy of their margin, which only the run tells: a model is
accepted for them *provisionally* when its bound is below the quantity's :data:`RESOLUTION` (the
smallest difference such a claim is meant to resolve), and the verdict decides after the run
(:func:`decided`): a verdict whose margin from the threshold is smaller than the model's bias bound
is *undecided*, and ``reproduce`` escalates its points to the scene as written. Label claims (the
regime) need the same label in every twin.

The same rule serves ``run``/``sweep --accuracy tvp=0.02,theta_deg=0.5,wall=0.01``: a user's
accuracy is a set of pseudo-claims (:func:`parse_accuracy`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..check import Claim, is_input_claim
from ..errors import InputError
from ..scene import Scene, derive
from ..tradeoff.select import scene_kind
from ..tradeoff.study import RESEED_SUFFIX, apply_overrides, knob_overrides

log = logging.getLogger(__name__)

DEFAULT_FRACTION = 1.0 / 3.0
#: The difference a claim without its own tolerance must resolve, per quantity (physical units).
#: Wall ratios: the paper reads Figs. 9/12 to ~0.03 (its rolling line is 0.97 against 1); spin:
#: its threshold claims are 2 Omega apart from rolling (~1.6 Omega); angle: 1 degree.
RESOLUTION = {
    "summary.wall.velocity_ratio": 0.03,
    "summary.wall.slip": 0.03,
    "summary.wall.spin_over_omega": 0.5,
    "summary.angle_of_repose_deg": 1.0,
    "summary.fill_level": 0.01,
    "summary.r_s_m": 0.001,
    "summary.segment_half_angle_deg": 2.0,
    "summary.mellmann_mu_w_crit": 0.02,
    "profile.core_rotation": 0.05,
    "profile.wall_layer_spin_over_omega": 0.5,
    "profile.wall_layer_velocity_ratio": 0.03,
    "profile.wall_layer_slip": 0.03,
    "tvp_rms_rel": 0.02,
}
#: ``--accuracy`` keys and the quantity each stands for.
ACCURACY_KEYS = {
    "tvp": "tvp_rms_rel",  # RMS TVP difference over omega R
    "theta_deg": "summary.angle_of_repose_deg",
    "wall": "summary.wall.velocity_ratio",
    "spin": "summary.wall.spin_over_omega",
    "fill": "summary.fill_level",
}
LABELS = ("summary.regime",)
#: Only these knobs keep the question the same (not the run length, the dump interval or the engine).
SELECTABLE = ("dt", "kn", "axial", "wall", "skin", "combined")


def claim_tolerance(c: Claim) -> float | None:
    """The accuracy that decides ``c`` in its quantity's units (None for a label claim)."""
    if c.quantity in LABELS:
        return None
    if c.kind in ("value", "compare") and c.tol > 0:
        return c.tol
    if c.kind == "spread":
        return float(c.paper)
    return RESOLUTION.get(c.quantity)


@dataclass
class Candidate:
    """A reduced model of one study: its settings and, per quantity, the twins' (bias, error)."""

    study: str
    name: str
    params: dict
    kind: dict
    d_over_dp: float | None
    biases: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    labels: dict[str, list[tuple[Any, Any]]] = field(default_factory=dict)
    cpu_per_particle_step: float = math.nan  # relative to the reference
    twins: list[str] = field(default_factory=list)

    def bound(self, quantity: str) -> float | None:
        """``max_i |bias_i| + error_i`` over the twins (None: the study did not measure it)."""
        got = [(b, e) for b, e in self.biases.get(quantity, []) if math.isfinite(b)]
        if not got:
            return None
        return max(abs(b) + (e if math.isfinite(e) else 0.0) for b, e in got)

    def bias(self, quantity: str) -> tuple[float, float] | None:
        """Mean bias over the twins and its error (for the report)."""
        got = [(b, e) for b, e in self.biases.get(quantity, []) if math.isfinite(b)]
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


def needs_of(claims: Sequence[Claim], point: str) -> list[Need]:
    """The physics claims that use ``point``, each with the accuracy it needs."""
    out = []
    for c in claims:
        if point not in c.scenes or is_input_claim(c):
            continue
        tol = claim_tolerance(c)
        src = (
            "label"
            if c.quantity in LABELS
            else "tol"
            if c.kind in ("value", "compare") and c.tol > 0
            else "spread"
            if c.kind == "spread"
            else "resolution"
        )
        out.append(Need(c.id, c.quantity, tol, src))
    return out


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


def judge(cand: Candidate, needs: Sequence[Need], fraction: float) -> tuple[bool, dict]:
    """Is ``cand`` adequate for every need? Returns the verdict and the per-need evidence."""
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
            bound = cand.bound(n.quantity)
            b = cand.bias(n.quantity)
            # A claim without a tolerance of its own (ordering, threshold) needs the accuracy of its
            # margin, known only after the run: accept a model whose bound is below the quantity's
            # resolution, and let the verdict decide (``provisional``; reproduce escalates a point
            # whose verdict is within the bound to the scene as written).
            provisional = n.source == "resolution"
            frac = 1.0 if provisional else fraction
            limit = None if n.tolerance is None else frac * n.tolerance
            good = bound is not None and limit is not None and bound <= limit
            if bound is None:
                why = "not measured by the study"
            elif provisional:
                why = f"|bias| + error {bound:.3g} {'<=' if good else '>'} resolution {n.tolerance:.3g}" + (
                    "; decided after the run: the verdict's margin must exceed the bound" if good else ""
                )
            else:
                why = f"|bias| + error {bound:.3g} {'<=' if good else '>'} {fraction:.2g} x {n.tolerance:.3g}"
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
        ok = ok and detail[n.claim]["adequate"]
    return ok, detail


def _same_size(scene: Scene, cand: Candidate, limit: float = 1.5) -> bool:
    if not cand.d_over_dp:
        return True
    ratio = scene.drum.diameter_m / derive(scene).d_p_m
    return 1 / limit <= ratio / float(cand.d_over_dp) <= limit


def predicted_cost(scene: Scene, rel_cpu: float = 1.0) -> float:
    """Particle-steps of the whole run, times the model's CPU per particle-step relative to the full model."""
    d = derive(scene)
    return float(d.total_steps) * d.n_particles * (rel_cpu if math.isfinite(rel_cpu) else 1.0)


def choose(
    scene: Scene, needs: Sequence[Need], studies: Iterable[dict], *, fraction: float = DEFAULT_FRACTION
) -> tuple[Scene, dict]:
    """The cheapest reduced model of ``scene`` adequate for ``needs``, or the scene as written.

    Returns the scene to run and the model record (``name``, ``overrides``, ``study``, per-claim
    ``adequacy``, ``predicted_speedup``, and ``rejected`` with the reason of every other candidate).
    """
    if not (0 < fraction <= 1):
        raise InputError("--adequacy-fraction", fraction, "a fraction in (0, 1]")
    kind = scene_kind(scene)
    full_cost = predicted_cost(scene)
    best: tuple[float, Scene, Candidate, dict] | None = None
    rejected = []
    for cand in candidates(studies):
        if cand.kind != kind:
            continue
        if not _same_size(scene, cand):
            rejected.append({"model": cand.name, "study": cand.study, "why": "study drum size differs (D/d_p)"})
            continue
        if "slice_dp" in cand.params and scene.drum.end_caps == "periodic":
            rejected.append({"model": cand.name, "study": cand.study, "why": "scene is a periodic slice already"})
            continue
        good, detail = judge(cand, needs, fraction)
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
    base = {"fraction": fraction, "needs": [n.__dict__ for n in needs], "kind": kind, "rejected": rejected}
    if best is None:
        why = (
            "no study of this kind of scene"
            if not rejected and not any(c.kind == kind for c in candidates(studies))
            else "no studied reduced model is adequate for every claim"
        )
        return scene, {"name": "as written", **base, "why": why}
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


def decided(verdict_margin: float, bound: float) -> bool:
    """A verdict is decided when its margin from the claim's threshold exceeds the model's bias bound."""
    return math.isfinite(verdict_margin) and abs(verdict_margin) > bound


__all__ = [
    "ACCURACY_KEYS",
    "Candidate",
    "DEFAULT_FRACTION",
    "Need",
    "RESOLUTION",
    "candidates",
    "choose",
    "claim_tolerance",
    "decided",
    "judge",
    "needs_of",
    "parse_accuracy",
    "predicted_cost",
]
