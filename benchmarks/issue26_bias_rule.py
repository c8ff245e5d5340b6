"""Is the reduced model's bound bias or noise? The adequacy rule against held-out studies (issue 26).

The campaign's rule (``selection.Candidate.bound``) bounds a reduced model's bias on a quantity by
``max_i(|bias_i| + error_i)`` over a family study's two twins, ``error_i`` the twin's and the
reference's block errors combined. For a model whose bias is small and whose runs are noisy, that
bound is mostly noise: the twins' own and, more, the one as-written reference's, which no number
of twins averages away. Two other bounds are measured here, each judged on studies it was not
fitted on:

* **own study, mean +- k SE**: ``|mean_i bias_i| + z c SE`` with ``SE = sqrt(sum e_i^2 / n^2 +
  e_ref^2)`` and ``c`` the widening of the block errors the *fitting* studies' twin differences
  need (``c = max(1, RMS of (x_1 - x_2) / hypot(e_1, e_2))``). Held out: the fraction of test
  studies whose twins differ by at most ``1.96 c hypot(e_1, e_2)`` (claimed 95 %).
* **pooled** (the bias model's mean-only form, :mod:`liggghts_drum.biasmodel`: one bias for the
  slice over all drums plus a between-drum scatter tau fitted by REML, its 90 % interval widened by
  the split-conformal leave-one-out factor): fitted on the fitting set, and held out as
  :func:`liggghts_drum.biasmodel.held_out` does it: the test study's measured mean bias lies in the
  interval widened by the study's own error (claimed 90 %).

Two splits: **A** fits on the transfer study's fitting drums (``reference/transfer``, role ``fit``)
and tests on the paper's nine family studies and the transfer test set (role ``test``); **B** fits
on the nine family studies and tests on every transfer drum. A study enters a quantity only where
the reference's value is well measured (relative block error <= 25 % for the gradient ratio, whose
slope below r_s can vanish: ratios of 10-100 +- 1000 in slipping beds decide nothing).

Usage: python benchmarks/issue26_bias_rule.py [--out benchmarks/results/issue26_bias_rule]
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from liggghts_drum import biasmodel  # noqa: E402
from liggghts_drum.biasmodel import KNOB, Point, held_out  # noqa: E402
from liggghts_drum.campaign.adequacy import RESOLUTION  # noqa: E402

#: The claim quantities that keep points as written (benchmarks/results/issue26_binding.md), and
#: two that do not, for comparison.
QUANTITIES = (
    "profile.gradient_ratio_at_r_s",
    "profile.wall_layer_spin_over_omega",
    "profile.negative_spin_min_over_omega",
    "profile.negative_spin_sample_fraction",
    "profile.wall_layer_velocity_ratio",
    "summary.angle_of_repose_deg",
)
#: the reference's largest relative block error for a study to count (the deployed rule's, biasmodel.POOLED)
REL_ERR_MAX = {q: v for q, v in biasmodel.POOLED.items() if v is not None}
Z95 = 1.959964


def studies() -> list[dict]:
    out = []
    for f in sorted(glob.glob(str(ROOT / "docs/tradeoff/*/tradeoff.json"))) + sorted(
        glob.glob(str(ROOT / "docs/tradeoff/transfer/*/tradeoff.json"))
    ):
        s = json.loads(Path(f).read_text())
        if s.get("design") in biasmodel.DESIGNS and s.get("groups"):
            s["source"] = str(Path(f).relative_to(ROOT))
            out.append(s)
    return out


def measured(study: dict, q: str) -> dict | None:
    """Reference and slice twins of ``q`` in one study (None: not measured, or not well measured)."""
    rows = [r for r in study["rows"] if r.get("status") == "done"]
    ref = next((r for r in rows if r.get("knob") == "reference"), None)
    twins = [r for r in rows if biasmodel._close(r.get("params") or {}, KNOB)]
    if ref is None or len(twins) < 2:
        return None
    rv = (ref.get("quantities") or {}).get(q)
    tv = [(r.get("quantities") or {}).get(q) for r in twins]
    if rv is None or any(t is None for t in tv):
        return None
    vals = [rv, *tv]
    if not all(math.isfinite(v[0]) and math.isfinite(v[1]) for v in vals):
        return None
    lim = REL_ERR_MAX.get(q)
    if lim is not None and not (rv[1] <= lim * abs(rv[0])):
        return None
    return {"ref": tuple(rv), "twins": [tuple(t) for t in tv]}


def role(study: dict) -> str:
    return study.get("transfer_role") or "family"


def as_point(study: dict, m: dict, q: str) -> Point:
    """The study as the bias model's point for ``q`` (:func:`liggghts_drum.biasmodel.point_of`, the
    deployed rule's), whatever its role: the splits below choose the roles."""
    p = biasmodel.point_of(study, KNOB, (q,), REL_ERR_MAX)
    assert p is not None and q in p.bias, study["source"]
    return Point(Path(study["source"]).parent.name, p.source, "fit", p.groups, p.bias)


def twin_z(m: dict) -> float:
    (x1, e1), (x2, e2) = m["twins"][:2]
    h = math.hypot(e1, e2)
    return (x1 - x2) / h if h > 0 else math.nan


def old_bound(m: dict) -> float:
    (x0, e0), tw = m["ref"], m["twins"]
    return max(abs(x - x0) + math.hypot(e, e0) for x, e in tw)


def evaluate(q: str, data: list[tuple[dict, dict]], fit_roles: set[str], test_roles: set[str]) -> dict:
    fit_set = [(s, m) for s, m in data if role(s) in fit_roles]
    test_set = [(s, m) for s, m in data if role(s) in test_roles]
    zs = [twin_z(m) for _, m in fit_set if math.isfinite(twin_z(m))]
    c = max(1.0, math.sqrt(sum(z * z for z in zs) / len(zs))) if zs else math.nan
    pts = [as_point(s, m, q) for s, m in fit_set]
    f = biasmodel.fit(pts, q, ())
    if f is not None:
        f.scale = biasmodel.calibrate(pts, q, ())
    rows = []
    for s, m in test_set:
        p = as_point(s, m, q)
        b, se = p.bias[q]
        z = twin_z(m)
        row = {
            "study": p.name,
            "role": role(s),
            "ref": m["ref"],
            "mean_bias": b,
            "se": se,
            "old_bound": old_bound(m),
            "own_bound": abs(b) + Z95 * c * se,
            "twin_z": z,
            "twin_covered": bool(abs(z) <= Z95 * c) if math.isfinite(z) else None,
        }
        if f is not None:
            h = held_out(f, p, q)
            row.update(pooled_covered=bool(h["covered"]), pooled_pred=h["predicted"], pooled_half=h["half_width"])
        rows.append(row)
    out = {
        "quantity": q,
        "resolution": RESOLUTION.get(q),
        "fit_set": [as_point(s, m, q).name for s, m in fit_set],
        "c_twin_errors": c,
        "twin_coverage": _frac([r["twin_covered"] for r in rows]),
        "test": rows,
    }
    if f is not None:
        mean, sd = f.predict({})
        half = f.half_width(sd)
        out.update(
            pooled_bias=mean,
            pooled_tau=f.tau,
            pooled_scale=f.scale,
            pooled_interval=[mean - half, mean + half],
            pooled_bound=max(abs(mean - half), abs(mean + half)),
            pooled_coverage=_frac([r["pooled_covered"] for r in rows]),
        )
    return out


def _frac(flags) -> list[int]:
    got = [x for x in flags if x is not None]
    return [sum(got), len(got)]


SPLITS = {
    "A": ({"fit"}, {"family", "test"}, "fit: transfer fitting drums; test: the 9 family studies + transfer test set"),
    "B": ({"family"}, {"fit", "test"}, "fit: the 9 family studies; test: every transfer drum"),
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks/results/issue26_bias_rule")
    args = ap.parse_args(argv)
    st = studies()
    result = {"splits": {}}
    for key, (fit_roles, test_roles, what) in SPLITS.items():
        per_q = {}
        for q in QUANTITIES:
            data = [(s, m) for s in st if (m := measured(s, q)) is not None]
            per_q[q] = evaluate(q, data, fit_roles, test_roles)
        # the pooled fit on everything (what a rule would deploy), beside the held-out checks
        result["splits"][key] = {"what": what, "quantities": per_q}
    deployed = {}
    for q in QUANTITIES:
        # every study with the slice but the transfer test set: what `--adequacy-rule pooled` deploys
        # (biasmodel.pooled, for its quantities; the same fit for the others, to compare)
        data = [(s, m) for s in st if (m := measured(s, q)) is not None]
        pts = [as_point(s, m, q) for s, m in data if role(s) != "test"]
        f = biasmodel.fit(pts, q, ())
        if f is not None:
            f.scale = biasmodel.calibrate(pts, q, ())
            mean, sd = f.predict({})
            half = f.half_width(sd)
            deployed[q] = {
                "n": f.n,
                "bias": mean,
                "tau": f.tau,
                "scale": f.scale,
                "interval": [mean - half, mean + half],
                "bound": max(abs(mean - half), abs(mean + half)),
                "resolution": RESOLUTION.get(q),
                "deployed": q in biasmodel.POOLED,
            }
            if q in biasmodel.POOLED:
                dep = biasmodel.pooled(st, q)
                deployed[q]["rule_bound"] = dep.bound
                deployed[q]["rule_n"] = dep.n
    result["pooled_on_all_but_test"] = deployed
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(result, indent=1, default=float) + "\n")
    md = markdown(result)
    args.out.with_suffix(".md").write_text(md + "\n")
    print(md)
    return 0


def _g(x, nd=3) -> str:
    return "" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{nd}g}"


def markdown(r: dict) -> str:
    lines = [
        "# Issue 26: the adequacy bound, bias or noise? Held-out coverage of three bounds",
        "",
        "`python benchmarks/issue26_bias_rule.py` (reads the committed studies; runs nothing). Reduced model:",
        "the slice of 10 d_p at t_col/10, two twins a study. Bounds: **old** max_i(|bias_i| + error_i);",
        "**own** |mean bias| + 1.96 c SE (c: block-error widening fitted on the fitting set's twin differences);",
        "**pooled**: the bias model's mean-only fit on the fitting set, its 90 % interval widened by the",
        "split-conformal factor. Coverage is counted on the test set only.",
        "",
    ]
    for key, sp in r["splits"].items():
        lines += [
            f"## Split {key}: {sp['what']}",
            "",
            "| quantity | RESOLUTION | n fit / test | c (twins) | twin diff. within 1.96 c (claimed 95 %) | "
            "pooled bias [90 % interval] | tau | conformal x | pooled held out (claimed 90 %) |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for q, e in sp["quantities"].items():
            tc, pc = e["twin_coverage"], e.get("pooled_coverage", [0, 0])
            iv = e.get("pooled_interval")
            lines.append(
                f"| `{q}` | {_g(e['resolution'])} | {len(e['fit_set'])} / {len(e['test'])} | "
                f"{_g(e['c_twin_errors'])} | "
                f"{tc[0]}/{tc[1]} | {_g(e.get('pooled_bias'))} "
                f"[{_g(iv[0]) if iv else ''}, {_g(iv[1]) if iv else ''}] | {_g(e.get('pooled_tau'))} | "
                f"{_g(e.get('pooled_scale'))} | {pc[0]}/{pc[1]} |"
            )
        lines += ["", "Per test study (old / own / pooled bound; the campaign's need is the RESOLUTION):", ""]
        for q, e in sp["quantities"].items():
            if q != "profile.gradient_ratio_at_r_s":
                continue
            lines += [
                f"`{q}`:",
                "",
                "| study | role | reference | mean bias +- SE | old bound | own bound | twin z | pooled covers |",
                "|---|---|---|---|---|---|---|---|",
            ]
            for t in e["test"]:
                lines.append(
                    f"| {t['study']} | {t['role']} | {t['ref'][0]:.3g} +- {t['ref'][1]:.2g} | "
                    f"{t['mean_bias']:+.3g} +- {t['se']:.2g} | {t['old_bound']:.3g} | {t['own_bound']:.3g} | "
                    f"{t['twin_z']:+.2f} | {'yes' if t.get('pooled_covered') else 'no'} |"
                )
            lines.append("")
    lines += [
        "## The pooled bound as deployed (fitted on every study but the transfer test set)",
        "",
        "| quantity | n | bias | tau | conformal x | 90 % interval | bound | RESOLUTION | in the rule "
        "(biasmodel.pooled: bound, n) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for q, d in r["pooled_on_all_but_test"].items():
        lines.append(
            f"| `{q}` | {d['n']} | {d['bias']:+.3g} | {d['tau']:.3g} | {d['scale']:.3g} | "
            f"[{d['interval'][0]:.3g}, {d['interval'][1]:.3g}] | {d['bound']:.3g} | {_g(d['resolution'])} | "
            + (f"yes: {d['rule_bound']:.3g}, {d['rule_n']} |" if d["deployed"] else "no |")
        )
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
