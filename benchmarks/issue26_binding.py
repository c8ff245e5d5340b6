"""Which claim keeps a campaign point as written, measured (issue 26 section 1).

For every point the empty-store plan (``reproduce --dry-run --store EMPTY``) runs as written, this
lists each claim the point serves: its quantity, what it needs (``fraction x tol``, or the
quantity's ``RESOLUTION`` for a claim without a tolerance), the best in-reach reduced model's bound
``max_i(|bias_i| + error_i)`` and that bound split into the worst twin's ``|bias_i|`` and its
``error_i``, itself split into the twin's and the reference's block errors. Then what the plan
would cost with each binding claim satisfied alone, and the greedy order (satisfy the claim that
saves most, plan again: the next binding claim), CPU h and the predicted wall on two cores.

Two predictions from the measured numbers, to be confirmed by runs later:

* ``k`` x longer averaging of the reduced model: its own block error falls as ``1/sqrt(k)``, its
  bias and the reference's error (the as-written run, measured once) do not (:func:`bound_k`). The
  cost counts the whole rotating part ``k`` times (conservative: the start-up transient is not
  repeated in a real run).
* the plan with two MPI ranks for sphere points, scheduled longest first.

Usage: python benchmarks/issue26_binding.py [--out benchmarks/results/issue26_binding]
(writes ``.md`` and ``.json``; plans only, runs nothing).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from liggghts_drum import groups  # noqa: E402
from liggghts_drum.biasmodel import tvp_bias  # noqa: E402
from liggghts_drum.campaign import adequacy  # noqa: E402
from liggghts_drum.campaign.planned import PlannedPoint  # noqa: E402
from liggghts_drum.campaign.reproduce import Campaign, assign_ranks, schedule_wall_s  # noqa: E402
from liggghts_drum.overrides import apply_overrides, knob_overrides  # noqa: E402
from liggghts_drum.scene import derive  # noqa: E402
from liggghts_drum.selection import (  # noqa: E402
    _beyond_reach,
    candidates,
    default_studies,
    pooled_bounds,
    scene_kind,
)

KS = (1, 2, 4, 8, 16, 32)
#: two ranks against one, per rank, on the base bed, idle (benchmarks/results/bench_liggghts.json)
NP2_PER_RANK = json.loads((ROOT / "benchmarks/results/bench_liggghts.json").read_text())["ratios"][
    "base 2 ranks / 1 rank (per rank)"
]


def twin_split(study: dict, quantity: str) -> list[dict]:
    """Per twin of the study's reduced model: value, bias, the twin's and the reference's block errors."""
    rows = [r for r in study["rows"] if r.get("status") == "done"]
    ref = next(r for r in rows if r.get("knob") == "reference")
    rv = (ref.get("quantities") or {}).get(quantity)
    out = []
    for r in rows:
        if r.get("knob") == "reference":
            continue
        v = (r.get("quantities") or {}).get(quantity)
        if quantity == "tvp_rms_rel" and isinstance(r.get("tvp_rms_rel"), (int, float)):
            # an RMS difference of two profiles, noise in: its bias is the noise-free part (biasmodel.tvp_bias),
            # its error the two runs' noise (tvp_sigma_rel); bias + error >= the RMS the rule bounds with
            b, sig = tvp_bias(r), r.get("tvp_sigma_rel")
            if b is not None and isinstance(sig, (int, float)):
                out.append({"twin": r["variant"], "bias": b, "e_twin": float(sig), "e_ref": 0.0})
            continue
        if not (v and rv) or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in (v[0], rv[0])):
            continue
        e1 = float(v[1]) if math.isfinite(v[1]) else 0.0
        e0 = float(rv[1]) if math.isfinite(rv[1]) else 0.0
        out.append({"twin": r["variant"], "value": v[0], "ref": rv[0], "bias": v[0] - rv[0], "e_twin": e1, "e_ref": e0})
    return out


def bound_k(twins: list[dict], k: float) -> float | None:
    """The rule's bound predicted for twins averaged ``k`` x longer.

    Each twin's own noise falls as ``1/sqrt(k)``: its bias moves towards the twins' mean,
    ``bias_i(k) = mean + (bias_i - mean) / sqrt(k)`` (the mean keeps the reference's noise, which is
    the as-written run's and does not shrink), and its error to ``hypot(e_twin_i / sqrt(k), e_ref)``.
    At k = 1 this is the rule's bound as measured.
    """
    if not twins:
        return None
    mean = sum(t["bias"] for t in twins) / len(twins)
    r = 1 / math.sqrt(k)
    return max(abs(mean + (t["bias"] - mean) * r) + math.hypot(t["e_twin"] * r, t["e_ref"]) for t in twins)


class Planner:
    """The empty-store plan, with claims waived (treated as satisfied) on request."""

    def __init__(self, fraction: float = adequacy.DEFAULT_FRACTION, rule: str = "twins"):
        self.empty = Path(tempfile.mkdtemp(prefix="issue26_empty_"))
        self.campaign = Campaign(store=self.empty)
        self.studies = default_studies()
        self.by_source = {s["source"]: s for s in self.studies}
        # a profiles claim's own pair, measured where both scenes are studies' references (campaign.pairs)
        self.evidence = self.campaign.pair_evidence()
        self.cands = candidates(self.studies)
        for c in self.cands:
            c.claim_biases = dict(self.evidence.get((c.study, c.name), {}))
        self.fraction = fraction
        self.rule = rule
        self.pooled = pooled_bounds(self.studies) if rule == "pooled" else None
        self.rates = self.campaign.rates()
        self.points = []
        seen = set()
        for p in self.campaign.points:
            if p.scene.name not in seen:
                seen.add(p.scene.name)
                self.points.append(p.scene)

    def needs(self, name: str, waived=frozenset()):
        return [n for n in adequacy.needs_of(self.campaign.claims, name) if n.claim not in waived]

    def plan(self, waived=frozenset()) -> list[PlannedPoint]:
        out = []
        for sc in self.points:
            scene, model = adequacy.choose(
                sc,
                self.needs(sc.name, waived),
                self.studies,
                fraction=self.fraction,
                rule=self.rule,
                claim_evidence=self.evidence,
            )
            out.append(PlannedPoint(sc.name, sc, scene, model, rates=self.rates))
        return out

    def in_reach(self, scene):
        kind, ratio, g = scene_kind(scene), scene.drum.diameter_m / derive(scene).d_p_m, groups.of_scene(scene)
        return [c for c in self.cands if c.kind == kind and not _beyond_reach(ratio, g, c)]

    def explain(self, scene) -> dict:
        """Every claim of an as-written point against its best in-reach reduced model."""
        needs = self.needs(scene.name)
        best = None
        for cand in self.in_reach(scene):
            if "slice_dp" in cand.params and scene.drum.end_caps == "periodic":
                continue
            ok, detail = adequacy.judge(cand, needs, self.fraction, self.pooled)
            failing = [k for k, v in detail.items() if not v["adequate"]]
            reduced = apply_overrides(scene, knob_overrides(scene, cand.params))
            pp = PlannedPoint(scene.name, scene, reduced, {"name": cand.name}, rates=self.rates)
            key = (len(failing), pp.predicted_cpu_s)
            if best is None or key < best[0]:
                best = (key, cand, detail, failing, pp)
        if best is None:
            return {"model": None, "claims": [], "failing": []}
        _, cand, detail, failing, pp = best
        study = self.by_source[cand.study]
        claims = []
        for n in needs:
            d = detail[n.claim]
            row = {
                "claim": n.claim,
                "quantity": n.quantity,
                "need_from": n.source,
                "need": d.get("limit"),
                "bound": d.get("bound"),
                "adequate": d["adequate"],
            }
            tw = twin_split(study, n.quantity) if n.quantity not in adequacy.LABELS else []
            if tw:
                worst = max(tw, key=lambda t: abs(t["bias"]) + math.hypot(t["e_twin"], t["e_ref"]))
                row.update(
                    worst_twin=worst["twin"],
                    abs_bias=abs(worst["bias"]),
                    error=math.hypot(worst["e_twin"], worst["e_ref"]),
                    e_twin=worst["e_twin"],
                    e_ref=worst["e_ref"],
                    max_abs_bias=max(abs(t["bias"]) for t in tw),
                    mean_bias=sum(t["bias"] for t in tw) / len(tw),
                    twins=tw,
                )
                if d.get("limit") is not None:
                    ks = [k for k in KS if bound_k(tw, k) <= d["limit"]]
                    row["k_needed"] = ks[0] if ks else None
                    row["bound_k_inf"] = abs(sum(t["bias"] for t in tw) / len(tw)) + max(t["e_ref"] for t in tw)
            claims.append(row)
        return {
            "model": cand.name,
            "study": Path(cand.study).parent.name,
            "reduced_cpu_h": pp.predicted_cpu_s / 3600,
            "claims": claims,
            "failing": failing,
        }


def summary(plan: list[PlannedPoint], np2: bool = False) -> dict:
    cpu = [pp.predicted_cpu_s for pp in plan]
    return {
        "cpu_h": sum(cpu) / 3600,
        "wall_h_2cores": schedule_wall_s(cpu, 2) / 3600,
        "as_written": [pp.name for pp in plan if pp.as_written],
    }


def averaging_plan(pl: Planner, base_plan: list[PlannedPoint], explained: dict) -> dict:
    """Each as-written point on its best reduced model at the smallest k that makes every claim adequate."""
    out, cpu = {}, []
    for pp in base_plan:
        if not pp.as_written:
            cpu.append(pp.predicted_cpu_s)
            continue
        ex = explained[pp.name]
        ks = [c.get("k_needed") for c in ex["claims"] if not c["adequate"]]
        if ex["model"] and ks and all(k is not None for k in ks):
            k = max(ks)
            d = derive(pp.written)
            rot = d.total_steps - d.settle_steps
            # cost: the reduced run with its rotating part k times (transient included: conservative)
            scale = (d.settle_steps + k * rot) / d.total_steps
            c = ex["reduced_cpu_h"] * 3600 * scale
            out[pp.name] = {"k": k, "cpu_h": c / 3600, "as_written_cpu_h": pp.predicted_cpu_s / 3600}
            cpu.append(min(c, pp.predicted_cpu_s))
        else:
            why = [c["claim"] for c in ex["claims"] if not c["adequate"] and c.get("k_needed") is None]
            out[pp.name] = {"k": None, "not_by_averaging": why, "as_written_cpu_h": pp.predicted_cpu_s / 3600}
            cpu.append(pp.predicted_cpu_s)
    return {"points": out, "cpu_h": sum(cpu) / 3600, "wall_h_2cores": schedule_wall_s(cpu, 2) / 3600}


def np2_wall(plan: list[PlannedPoint]) -> float:
    """Predicted wall on 2 cores with ``--np auto`` on an idle machine (reproduce.assign_ranks)."""
    cpu = [pp.predicted_cpu_s for pp in plan]
    ranks = assign_ranks(cpu, [pp.scene.particles.shape == "sphere" for pp in plan], 2)
    return schedule_wall_s(cpu, 2, ranks)


def escalation(pl: Planner, plan: list[PlannedPoint]) -> dict:
    """Under a bias-only (pooled) bound, how likely each pooled claim is decided by the reduced runs.

    Each reduced point's run is predicted from its study: value = the study reference's (the scene
    as written of that family) plus the pooled bias, error = the twins' mean block error over
    ``sqrt(k)`` at ``k`` x the averaging. A ``min`` claim (``v - k_s e > paper``) is decided as a pass
    when every reduced point clears the threshold by the bound, ``P = prod_i Phi((v_i - k_s e_i -
    paper - B) / e_i)``; otherwise the claim is undecided and all its reduced points run again as
    written (stage 2). The expected CPU adds ``(1 - P_point) x as written`` per point, with
    ``P_point`` the product over its pooled claims. Assumes the claim is true (as written it passes).
    """
    from scipy.stats import norm

    claims = {c.id: c for c in pl.campaign.claims}
    by_claim: dict[str, list] = {}
    for pp in plan:
        if pp.as_written:
            continue
        for cid, a in (pp.model.get("adequacy") or {}).items():
            if a.get("rule") == "pooled":
                by_claim.setdefault(cid, []).append((pp, a))
    out: dict = {"claims": {}, "by_k": {}}
    for k in KS[:4]:
        p_point: dict[str, float] = {}
        for cid, members in by_claim.items():
            c = claims[cid]
            p_claim, rows = 1.0, []
            for pp, a in members:
                st = pl.by_source[pp.model["study"]]
                tw = twin_split(st, c.quantity)
                if not tw:
                    continue
                v = tw[0]["ref"] + a["pooled"]["bias"]
                e = sum(t["e_twin"] for t in tw) / len(tw) / math.sqrt(k)
                m = (v - c.sigmas * e - c.paper) if c.kind == "min" else (c.paper - (v + c.sigmas * e))
                p = float(norm.cdf((m - a["bound"]) / e)) if e > 0 else float(m > a["bound"])
                p_claim *= p
                rows.append({"point": pp.name, "value": v, "error": e, "p_decided": p})
            for pp, _ in members:
                p_point[pp.name] = p_point.get(pp.name, 1.0) * p_claim
            if k == 1 or cid not in out["claims"]:
                out["claims"].setdefault(cid, {})[k] = {"p_decided": p_claim, "points": rows}
            else:
                out["claims"][cid][k] = {"p_decided": p_claim, "points": rows}
        stage1, extra = 0.0, 0.0
        for pp in plan:
            d = derive(pp.written)
            scale = (d.settle_steps + k * (d.total_steps - d.settle_steps)) / d.total_steps
            if pp.name in p_point:
                stage1 += pp.predicted_cpu_s * scale
                extra += (1 - p_point[pp.name]) * pp.full_cpu_s
            else:
                stage1 += pp.predicted_cpu_s
        out["by_k"][k] = {
            "stage1_cpu_h": stage1 / 3600,
            "expected_stage2_cpu_h": extra / 3600,
            "expected_cpu_h": (stage1 + extra) / 3600,
        }
    return out


def analyse(rule: str) -> dict:
    """The plan of ``rule``, every as-written point's claims, one claim satisfied at a time, the greedy order."""
    pl = Planner(rule=rule)
    base = pl.plan()
    explained = {pp.name: pl.explain(pp.written) for pp in base if pp.as_written}
    alone = {}
    for c in sorted({c for ex in explained.values() for c in ex["failing"]}):
        alone[c] = summary(pl.plan(frozenset({c})))
    greedy, waived, cur = [], frozenset(), summary(base)
    while True:
        now = [pp for pp in pl.plan(waived) if pp.as_written]
        exs = [pl.explain(pp.written) for pp in now]
        cands = sorted({c for ex in exs if ex["model"] for c in ex["failing"] if c not in waived})
        if not cands:
            break
        trials = {c: summary(pl.plan(waived | {c})) for c in cands}
        c, s = min(trials.items(), key=lambda t: (t[1]["cpu_h"], t[0]))
        if s["cpu_h"] >= cur["cpu_h"] - 1e-9:  # no one claim frees a point: waive the claims together
            c = "+".join(cands)
            waived = waived | set(cands)
            s = summary(pl.plan(waived))
        else:
            waived = waived | {c}
        greedy.append({"satisfied": c, **s})
        cur = s
    return {
        "rule": rule,
        "plan": {
            **summary(base),
            "np2_longest_first_wall_h": np2_wall(base) / 3600,
            "as_written_cpu_h": sum(pp.full_cpu_s for pp in base) / 3600,
            "rates": pl.rates,
            "fraction": pl.fraction,
        },
        "points": {
            pp.name: {
                "model": pp.model_name,
                "cpu_h": pp.predicted_cpu_s / 3600,
                "as_written_cpu_h": pp.full_cpu_s / 3600,
            }
            for pp in base
        },
        "as_written_points": explained,
        "one_claim_satisfied": alone,
        "greedy": greedy,
        "longer_averaging": averaging_plan(pl, base, explained),
        **({"escalation": escalation(pl, base)} if rule == "pooled" else {}),
        "np2_per_rank_efficiency": NP2_PER_RANK,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks/results/issue26_binding")
    args = ap.parse_args(argv)
    result = {rule: analyse(rule) for rule in ("twins", "pooled")}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(result, indent=1, default=float) + "\n")
    md = "\n\n".join(markdown(r) for r in result.values())
    args.out.with_suffix(".md").write_text(md + "\n")
    print(md)
    return 0


def _f(x, nd=3) -> str:
    return "" if x is None else f"{x:.{nd}g}"


def markdown(r: dict) -> str:
    p = r["plan"]
    lines = [
        f"# Issue 26: which claim keeps a point as written (empty-store plan; `--adequacy-rule {r['rule']}`)",
        "",
        "`python benchmarks/issue26_binding.py` (plans only; the rule of `liggghts_drum/campaign/adequacy.py`,",
        f"fraction {p['fraction']:.3g}; rates "
        f"{', '.join(f'{k} {v:.3g}' for k, v in p['rates'].items())} particle-steps/CPU s).",
        "",
        f"Plan: **{p['cpu_h']:.2f} CPU h**, predicted wall on 2 cores (one rank a point, longest first) "
        f"**{p['wall_h_2cores']:.2f} h** (`--np auto` on an idle machine: "
        f"{p['np2_longest_first_wall_h']:.2f} h); as written {p['as_written_cpu_h']:.1f} CPU h. "
        f"Points as written: {', '.join(p['as_written'])}.",
        "",
        "## Every claim of the points run as written",
        "",
        "need: fraction x tol (`tol`, `spread`) or the quantity's RESOLUTION (`resolution`, provisional);",
        "bound = max over twins (|bias_i| + error_i); split at the worst twin: |bias|, error = hypot(twin, reference);",
        "k: the smallest averaging factor of the reduced model (its own error / sqrt(k)) that meets the need",
        "(none: not even k = 32; k->inf leaves |mean bias| + e_ref).",
        "A `profiles` claim whose every scene is a study's reference (F10.shape) is bounded by its own pair's",
        "bias (campaign.pairs: reduced against reduced and against as written); the split shown is each scene's.",
        "",
    ]
    if r["rule"] == "pooled":
        lines[-1:-1] = [
            "Under `pooled` the bound of the gradient ratio and the negative spin is the slice's bias pooled",
            "over every measured drum (biasmodel.pooled); the twins' split is shown beside it, as measured.",
        ]
    for name, ex in r["as_written_points"].items():
        lines += [
            f"### {name} ({r['points'][name]['cpu_h']:.2f} CPU h as written; best reduced model "
            f"{ex['model']} of {ex.get('study')}, {_f(ex.get('reduced_cpu_h'))} CPU h)",
            "",
            "| claim | quantity | need (from) | bound | worst twin abs bias | error (twin, ref) | max abs bias "
            "| k | ok |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for c in ex["claims"]:
            lines.append(
                f"| {c['claim']} | `{c['quantity']}` | {_f(c['need'])} ({c['need_from']}) | {_f(c['bound'])} | "
                f"{_f(c.get('abs_bias'))} | {_f(c.get('error'))} ({_f(c.get('e_twin'))}, {_f(c.get('e_ref'))}) | "
                f"{_f(c.get('max_abs_bias'))} | {c.get('k_needed', '') if not c['adequate'] else ''} | "
                f"{'yes' if c['adequate'] else '**no**'} |"
            )
        lines.append("")
    lines += [
        "## The plan with one binding claim satisfied",
        "",
        "| claim satisfied alone | CPU h | wall h (2 cores) | still as written |",
        "|---|---|---|---|",
    ]
    for c, s in sorted(r["one_claim_satisfied"].items(), key=lambda t: t[1]["cpu_h"]):
        lines.append(f"| {c} | {s['cpu_h']:.2f} | {s['wall_h_2cores']:.2f} | {', '.join(s['as_written'])} |")
    lines += [
        "",
        "Greedy (satisfy the claim that saves most, plan again; the next row is the next binding claim):",
        "",
        "| step | satisfied | CPU h | wall h | still as written |",
        "|---|---|---|---|---|",
        f"| 0 | (none) | {p['cpu_h']:.2f} | {p['wall_h_2cores']:.2f} | {', '.join(p['as_written'])} |",
    ]
    for i, g in enumerate(r["greedy"], 1):
        lines.append(
            f"| {i} | {g['satisfied']} | {g['cpu_h']:.2f} | {g['wall_h_2cores']:.2f} | {', '.join(g['as_written'])} |"
        )
    if "escalation" in r:
        esc = r["escalation"]
        lines += [
            "",
            "## Prediction: will the reduced runs decide the pooled claims? (stage 2 is not in the plan)",
            "",
            "Each reduced point's run predicted from its study (reference value + pooled bias, the twins' error",
            "/ sqrt(k) at k x the averaging); a claim is decided when every reduced point clears its threshold by",
            "its sigmas and the bound, else all its reduced points run again as written:",
            "",
            "| claim | P(decided) k = 1 | k = 2 | k = 4 | k = 8 | points (value, error at k = 1, P) |",
            "|---|---|---|---|---|---|",
        ]
        for cid, byk in esc["claims"].items():
            pts = "; ".join(
                f"{x['point']} ({x['value']:.3g}, {x['error']:.2g}, {x['p_decided']:.2f})" for x in byk[1]["points"]
            )
            lines.append(f"| {cid} | " + " | ".join(f"{byk[k]['p_decided']:.2f}" for k in KS[:4]) + f" | {pts} |")
        lines += [
            "",
            "| k | stage 1 CPU h | expected stage 2 CPU h | expected total CPU h |",
            "|---|---|---|---|",
        ]
        for k, v in esc["by_k"].items():
            lines.append(
                f"| {k} | {v['stage1_cpu_h']:.2f} | {v['expected_stage2_cpu_h']:.2f} | {v['expected_cpu_h']:.2f} |"
            )
    la = r["longer_averaging"]
    lines += [
        "",
        "## Prediction: the reduced model with k x longer averaging (to be confirmed by runs)",
        "",
        f"Every point as written on its best reduced model at the smallest k meeting all its needs: "
        f"**{la['cpu_h']:.2f} CPU h, {la['wall_h_2cores']:.2f} h wall** on 2 cores.",
        "",
        "| point | k | CPU h at k | as written CPU h | not reachable by averaging |",
        "|---|---|---|---|---|",
    ]
    for name, v in la["points"].items():
        lines.append(
            f"| {name} | {v.get('k') or ''} | {_f(v.get('cpu_h'))} | {v['as_written_cpu_h']:.2f} | "
            f"{', '.join(v.get('not_by_averaging', []))} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
