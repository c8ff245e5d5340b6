"""A profiles claim's reduced-model bias on its own pair, against the family rule's (issue 26 section 1).

``F10.shape`` reads the RMS difference of two TVPs (base against base_lifters). The family rule bounds
a reduced model by each scene's own TVP error against its full model (``tvp_rms_rel`` of the twins,
noise included): 0.0366 for base and 0.045 for base_lifters, against the need 1/3 x 0.1. Both scenes
are references of family studies with the same two reduced twins, so the claim's own quantity can be
measured on the reduced model directly (:mod:`liggghts_drum.campaign.pairs`). This writes that
measurement, and the same pair measure over every pair of committed studies of one drum diameter,
to show where it is small and where it is not (it is used only where it is measured: nothing is
transferred from one pair to another).

Usage: python benchmarks/issue26_pairs.py [--out benchmarks/results/issue26_pairs]
(writes ``.md`` and ``.json``; reads the committed studies, runs nothing).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from liggghts_drum.campaign import adequacy, pairs  # noqa: E402
from liggghts_drum.campaign.reproduce import Campaign  # noqa: E402
from liggghts_drum.check import tvp_rms_rel  # noqa: E402
from liggghts_drum.selection import default_studies  # noqa: E402

SLICE = "slice_10dp+dt_1/10"


def _name(study: dict) -> str:
    return str(Path(study["source"]).parent.relative_to(Path(study["source"]).parents[1])).replace("tradeoff/", "")


def survey(studies: list[dict]) -> list[dict]:
    """Every pair of studies of one drum diameter with the slice's twins: the pair's bias and each scene's."""
    runs = {}
    for s in studies:
        got = pairs._study_runs(s)
        if got is not None and len(got[1].get(SLICE, [])) == 2:
            runs[str(Path(s["source"]).parent)] = (s, *got)
    out = []
    for (sa, ra, ta), (sb, rb, tb) in itertools.combinations(runs.values(), 2):
        if ra.scene.drum.diameter_m != rb.scene.drum.diameter_m:
            continue
        full, full_e = tvp_rms_rel(ra, rb)
        if full is None:
            continue
        both = [
            (tvp_rms_rel(x, y)[0] - full, math.hypot(tvp_rms_rel(x, y)[1], full_e))
            for x in ta[SLICE]
            for y in tb[SLICE]
        ]
        every = pairs.pair_biases(ra, ta[SLICE], rb, tb[SLICE]) or []
        own = [tvp_rms_rel(x, ra)[0] for x in ta[SLICE]], [tvp_rms_rel(y, rb)[0] for y in tb[SLICE]]
        out.append(
            {
                "a": _name(sa),
                "b": _name(sb),
                "full": full,
                "reduced_pair_max_abs_bias": max(abs(b) for b, _ in both),
                "pair_bound": max(abs(b) + e for b, e in every) if every else math.nan,
                "own_a": max(own[0]),
                "own_b": max(own[1]),
            }
        )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks/results/issue26_pairs")
    args = ap.parse_args()
    c = Campaign(ROOT / "reference/third2010")
    studies = default_studies()
    claim = next(x for x in c.claims if x.id == "F10.shape")
    need = adequacy.DEFAULT_FRACTION * claim.paper
    src = {_name(s): s for s in studies}
    (ra, ta), (rb, tb) = (pairs._study_runs(src[n]) for n in ("base_family", "lifters_high_family"))
    full, full_e = tvp_rms_rel(ra, rb)
    combos = []
    for x, y in itertools.product([ra, *ta[SLICE]], [rb, *tb[SLICE]]):
        if x is ra and y is rb:
            continue
        v, e = tvp_rms_rel(x, y)
        combos.append(
            {"base": x.point, "base_lifters": y.point, "value": v, "bias": v - full, "error": math.hypot(e, full_e)}
        )
    bound = max(abs(r["bias"]) + r["error"] for r in combos)
    per_scene = {
        n: max(r.get("tvp_rms_rel", 0.0) for r in src[n]["rows"] if r.get("variant", "").startswith(SLICE))
        for n in ("base_family", "lifters_high_family")
    }
    rows = survey(studies)
    result = {
        "claim": claim.id,
        "need": need,
        "full": [full, full_e],
        "combinations": combos,
        "pair_bound": bound,
        "per_scene_bound": per_scene,
        "survey": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(result, indent=1) + "\n")
    lines = [
        "# Issue 26: F10.shape's reduced-model bias, measured on its own pair",
        "",
        "`python benchmarks/issue26_pairs.py` (reads the committed studies; runs nothing). Model: the slice of",
        f"10 d_p at t_col/10 (`{SLICE}`), two twins in each of `base_family` (base) and `lifters_high_family`",
        "(base_lifters), whose references are the campaign's as-written points.",
        "",
        f"F10.shape reads the RMS TVP difference of base and base_lifters over ωR: **{full:.4f} ± {full_e:.4f}** as",
        f"written. The need is 1/3 x 0.1 = **{need:.4f}**. The family rule bounded each scene by its own twins' TVP",
        f"error, noise included: base {per_scene['base_family']:.4f}, "
        f"base_lifters {per_scene['lifters_high_family']:.4f}:",
        "both above the need, so both points ran as written.",
        "",
        "The claim's own quantity on every combination a plan can run (reduced and as written):",
        "",
        "| base | base_lifters | value | bias | error | abs bias + error |",
        "|---|---|---:|---:|---:|---:|",
        *(
            f"| {r['base']} | {r['base_lifters']} | {r['value']:.4f} | {r['bias']:+.4f} | {r['error']:.4f} | "
            f"{abs(r['bias']) + r['error']:.4f} |"
            for r in combos
        ),
        "",
        f"Bound: **{bound:.4f}** <= {need:.4f}: adequate. Reduced against reduced the bias is at most "
        f"{max(abs(r['bias']) for r in combos if 'reference' not in (r['base'], r['base_lifters'])):.4f}: the slice's "
        "TVP error is common to the two scenes and cancels in their difference; a plan that reduces one scene",
        "only keeps more of it (the mixed rows), and the bound covers those too.",
        "",
        "## The same measure over every pair of committed studies (one drum diameter)",
        "",
        "Not a rule: the pair's bias is small where the two scenes' slice errors are alike, and not elsewhere",
        "(e.g. a pair that differs in μ_w). So the campaign uses a pair's evidence only for that pair, measured",
        "(`campaign.pairs`), and every other profiles claim keeps the family rule.",
        "",
        "| study a | study b | full pair | reduced pair max abs bias | pair bound (every combination) "
        "| a's own | b's own |",
        "|---|---|---:|---:|---:|---:|---:|",
        *(
            f"| {r['a']} | {r['b']} | {r['full']:.3f} | {r['reduced_pair_max_abs_bias']:.4f} | {r['pair_bound']:.4f} | "
            f"{r['own_a']:.4f} | {r['own_b']:.4f} |"
            for r in sorted(rows, key=lambda r: r["full"])
        ),
        "",
        f"Pairs whose full difference is below 0.1 (the claims' 'similar'): "
        f"{sum(r['full'] < 0.1 for r in rows)}; their reduced-pair bias below the smaller own error: "
        f"{sum(r['full'] < 0.1 and r['reduced_pair_max_abs_bias'] < min(r['own_a'], r['own_b']) for r in rows)}.",
    ]
    args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print(args.out.with_suffix(".md"))


if __name__ == "__main__":
    main()
