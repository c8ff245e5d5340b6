"""What ``run --dry-run`` prints: the model a scene would run, its evidence, the predicted cost
against the cost as written, the predicted regime, and a family study when one would pay."""

from __future__ import annotations

from .regime import plan_note
from .scene import Scene
from .selection import AS_WRITTEN, family_study_cost, predicted_cost


def run_plan(written: Scene, chosen: Scene, evidence: dict | None, rates: dict[str, float]) -> str:
    """``run --dry-run``: the model, its evidence and the predicted cost against the cost as written.

    ``written`` is the scene as written, ``chosen`` and ``evidence`` what
    :func:`liggghts_drum.selection.select_model` made of it, ``rates`` particle-steps per CPU second
    by particle shape (the command line's: measured on the results store where there is one).
    """
    rate = rates.get(written.particles.shape) or 5e6
    full = predicted_cost(written) / rate
    lines = [
        f"scene: {written.name} as written: ~{full / 3600:.3g} CPU h ({predicted_cost(written):.3g} particle-steps)"
    ]
    lines.append(f"predicted regime: {plan_note(written)}")
    ev = evidence or {}
    name = ev.get("name") or ev.get("chosen") or (AS_WRITTEN if chosen.digest() == written.digest() else "?")
    if chosen.digest() == written.digest():
        lines.append(f"model: as written ({ev.get('why') or ev.get('reason') or 'no --accuracy or --tolerance'})")
    else:
        speed = ev.get("predicted_speedup") or (predicted_cost(written) / max(predicted_cost(chosen), 1.0))
        lines.append(f"model: {name}, ~{full / speed / 3600:.3g} CPU h (predicted {speed:.3g}x cheaper)")
        lines.append(f"evidence: {ev.get('evidence', 'family study')}: {ev.get('study', '?')}")
    for claim, d in (ev.get("adequacy") or {}).items():
        lines.append(f"  {claim}: {d.get('why')}")
    rejected = ev.get("rejected") or []
    other_size = [r for r in rejected if r.get("why") == "study drum size differs (D/d_p)"]
    for r in (r for r in rejected if r not in other_size):
        lines.append(f"  rejected: {r.get('model')} of {r.get('study')}: {r.get('why')}")
    if other_size:
        studies = sorted({str(r.get("study")) for r in other_size})
        lines.append(f"  not used: {len(other_size)} model(s) of {', '.join(studies)} (another drum size, D/d_p)")
    if ev.get("interpolated"):
        lines.append("  groups the prediction moves with: " + ", ".join(ev["interpolated"]))
    for near in ev.get("nearest") or []:
        lines.append(f"  nearest measured point: {near['point']} (distance {near['distance']:.2f})")
    for o in ev.get("outside") or []:
        lines.append(f"  outside the transfer study's range: {o}")
    if chosen.digest() == written.digest() and written.drum.end_caps == "flat" and not ev.get("family_evidence", True):
        c = family_study_cost(written)
        pays = c["pays_from_runs"]
        lines.append(
            f"suggest: a family study of this scene, ~{c['study_particle_steps'] / rate / 3600:.3g} CPU h "
            f"(as written + the reduced model at two seeds): python -m liggghts_drum tradeoff SCENE --design "
            f"family --publish DIR, then --studies DIR; "
            + (
                f"it pays from {pays} runs of this kind (its as-written run is a result too)"
                if pays
                else "it never pays"
            )
        )
    return "\n".join(lines)
