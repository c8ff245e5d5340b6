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
accuracy is a set of pseudo-claims (:func:`parse_accuracy`). So the rule itself (:class:`Need`,
:func:`candidates`, :func:`judge`, :func:`choose`) lives below the sweep layer, in
:mod:`liggghts_drum.selection`, and is re-exported here; this module adds what only claims have:
their tolerances (:func:`claim_tolerance`, :data:`RESOLUTION`), :func:`needs_of` and :func:`decided`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence

from ..check import Claim, is_input_claim
from ..selection import (  # the rule in physical units lives below the sweep layer; its names stay here
    ACCURACY_KEYS,
    DEFAULT_FRACTION,
    LABELS,
    RULES,
    Candidate,
    Need,
    candidates,
    choose,
    judge,
    parse_accuracy,
    predicted_cost,
)

log = logging.getLogger(__name__)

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
    "profile.second_layer_rigid_fraction": 0.05,  # as core_rotation: "almost stationary" against rigid
    "profile.layer_speed_difference": 0.03,  # a difference of two wall-layer ratios
    "profile.gradient_ratio_at_r_s": 0.2,  # a fifth of the "no change" ratio 1
    "profile.eq1_rms_inside_over_vm": 0.003,  # a third of the 1 % of V_m a figure resolves
    "profile.eq1_rms_beyond_over_vm": 0.003,
    "profile.negative_spin_min_over_omega": 0.5,  # as the wall-layer spin
    "profile.negative_spin_sample_fraction": 0.01,
    "tvp_rms_rel": 0.02,
}

#: The study quantity that measures a claim quantity's bias when the two differ: a ``profiles``
#: claim compares whole TVPs, whose reduced-model bias the studies measure as ``tvp_rms_rel``.
EVIDENCE_QUANTITY = {"profile.tvp_rms_rel": "tvp_rms_rel"}


def evidence_quantity(quantity: str) -> str:
    """The study quantity that carries the bias of claim quantity ``quantity`` (itself, mostly)."""
    return EVIDENCE_QUANTITY.get(quantity, quantity)


def claim_tolerance(c: Claim) -> float | None:
    """The accuracy that decides ``c`` in its quantity's units (None for a label claim)."""
    if c.quantity in LABELS:
        return None
    if c.kind in ("value", "compare") and c.tol > 0:
        return c.tol
    if c.kind in ("spread", "profiles"):
        return float(c.paper)
    return RESOLUTION.get(c.quantity)


def needs_of(claims: Sequence[Claim], point: str) -> list[Need]:
    """The physics claims that use ``point``, each with the accuracy it needs (information claims
    decide nothing, so they ask for no accuracy)."""
    out = []
    for c in claims:
        if point not in c.scenes or is_input_claim(c) or c.information:
            continue
        tol = claim_tolerance(c)
        src = (
            "label"
            if c.quantity in LABELS
            else "tol"
            if c.kind in ("value", "compare") and c.tol > 0
            else "spread"
            if c.kind in ("spread", "profiles")
            else "resolution"
        )
        out.append(Need(c.id, evidence_quantity(c.quantity), tol, src))
    return out


def decided(verdict_margin: float, bound: float) -> bool:
    """A verdict is decided when its margin from the claim's threshold exceeds the model's bias bound."""
    return math.isfinite(verdict_margin) and abs(verdict_margin) > bound


def clear_fail_margin(kind: str, paper: float, sigmas: float, values: Sequence[tuple[float, float]]) -> float:
    """How far a one-sided claim (``min``/``max`` by ``sigmas`` errors) is on its failing side *by its
    errors too*: ``paper - (v + k e)`` for ``min``, ``(v - k e) - paper`` for ``max``, the worst point's.

    A bias-only bound (``--adequacy-rule pooled``) leaves the run's own noise to the verdict, and a
    noisy reduced run fails "above 1 by 2 sigma" for want of precision as easily as for want of the
    property: such a fail is decided only when this margin exceeds the bound (the reduced run shows
    the property absent by its errors and the bias), else the point escalates to the scene as
    written, whose errors are the claim's.

    >>> round(clear_fail_margin("min", 1.0, 2.0, [(0.5, 0.1)]), 12)  # 0.5 + 0.2 below 1 by 0.3
    0.3
    >>> clear_fail_margin("max", 0.0, 2.0, [(-0.5, 0.4)]) < 0  # above 0 by 2 sigma only for want of precision
    True
    """
    if kind == "min":
        return max(paper - (v + sigmas * e) for v, e in values)
    if kind == "max":
        return max((v - sigmas * e) - paper for v, e in values)
    raise ValueError(kind)


__all__ = [
    "ACCURACY_KEYS",
    "Candidate",
    "DEFAULT_FRACTION",
    "Need",
    "RESOLUTION",
    "RULES",
    "candidates",
    "choose",
    "claim_tolerance",
    "clear_fail_margin",
    "decided",
    "evidence_quantity",
    "judge",
    "needs_of",
    "parse_accuracy",
    "predicted_cost",
]
