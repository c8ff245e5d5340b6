"""Proof of the transfer (issue 21 § 4): drums no study and no test used, chosen, run, and measured.

For each ``test`` point of ``reference/transfer/points.toml`` (held out of every fit; outside every
family study's kind or size, inside the fitted range of every group):

1. **The choice, made before its result is read**: ``run SCENE --accuracy ACC`` 's model selection
   (:func:`liggghts_drum.selection.select_model`) with the shipped studies. The test points' own
   studies are in them but count for nothing: the bias model fits ``fit`` points only, and a
   transfer point is never family evidence (``tests/unit/test_transfer.py`` pins both).
2. **The measurement**: the point's published study (``docs/tradeoff/transfer/<point>``, run by
   ``python -m liggghts_drum transfer --run``): the scene as written and each knob's variants, run one
   after another on this machine. The chosen model's error on every need is its variants' value
   minus the scene as written (the worst twin), and the TVP's the RMS difference of the profiles
   over ωR, noise included and with the runs' noise out. The CPU ratio is the as-written run's CPU
   seconds over the variant's, both from ``run.json`` (side by side in one session).
3. **The verdict**: every need within its accuracy (the whole accuracy, not the selection's third),
   and the CPU ratio against the 5x target. A miss is reported as it is.

Writes ``benchmarks/results/bench_transfer<tag>.json`` and ``.md``; runs no simulation itself.
The committed results, each request fixed before test set 2's results were read (session 9):

- ``bench_transfer``: the issue's request, ``tvp=0.05,theta_deg=1.5,wall=0.05``, at the selection's
  default third of each;
- ``bench_transfer_f1``: the same at the whole of each (``--fraction 1 --tag _f1``);
- ``bench_transfer_wall``: ``wall=0.05`` alone at the default third (``--accuracy wall=0.05 --tag
  _wall``): what a study of wall slip needs, the paper's question.

Usage: python benchmarks/bench_transfer.py [--accuracy tvp=0.05,theta_deg=1.5,wall=0.05] [--out DIR]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from liggghts_drum import biasmodel, data  # noqa: E402
from liggghts_drum.io import write_json  # noqa: E402
from liggghts_drum.scene import load  # noqa: E402
from liggghts_drum.selection import (  # noqa: E402
    ACCURACY_KEYS,
    DEFAULT_FRACTION,
    load_study,
    parse_accuracy,
    select_model,
)
from liggghts_drum.tradeoff import transfer  # noqa: E402

ACCURACY = "tvp=0.05,theta_deg=1.5,wall=0.05"  # the new user's request
TARGET_SPEEDUP = 5.0


def _value(row: dict, quantity: str) -> float:
    v = (row.get("quantities") or {}).get(quantity)
    v = v[0] if isinstance(v, (list, tuple)) else v
    return float(v) if isinstance(v, (int, float)) else math.nan


def measure(study: dict, variant_prefix: str, needs) -> dict:
    """The chosen model's measured error per need and its CPU ratio, from the point's study."""
    rows = study["rows"]
    ref = next(r for r in rows if r["knob"] == "reference")
    twins = [r for r in rows if r["variant"].removesuffix("_seed2") == variant_prefix and r.get("status") == "done"]
    out = {"variant_rows": [r["variant"] for r in twins], "errors": {}, "cpu_ratio": math.nan}
    if not twins:
        return out
    for n in needs:
        key = n.claim.removeprefix("accuracy.")
        if n.quantity == "tvp_bias_rel":
            raw = max(float(r.get("tvp_rms_rel", math.nan)) for r in twins)
            out["errors"][key] = {
                "measured": raw,
                "noise_out": max(biasmodel.tvp_bias(r) or math.nan for r in twins),
                "accuracy": n.tolerance,
                "within": raw <= n.tolerance,
            }
            continue
        errs = [_value(r, n.quantity) - _value(ref, n.quantity) for r in twins]
        worst = max(errs, key=abs)
        out["errors"][key] = {"measured": worst, "accuracy": n.tolerance, "within": abs(worst) <= n.tolerance}
    out["cpu_ratio"] = float(ref["cpu_s"]) / max(float(r["cpu_s"]) for r in twins)
    out["as_written_cpu_s"] = float(ref["cpu_s"])
    out["model_cpu_s"] = [float(r["cpu_s"]) for r in twins]
    return out


def hindsight(knobs_measured: dict) -> str:
    """The cheapest knob whose measured errors were all within the accuracy ("as written": none was):
    what a selection that knew the results would have run, to score the real choice against."""
    ok = [
        (m["cpu_ratio"], k)
        for k, m in knobs_measured.items()
        if m.get("variant_rows") and m["errors"] and all(e["within"] for e in m["errors"].values())
    ]
    return max(ok)[1] if ok else "as written"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--accuracy", default=ACCURACY)
    ap.add_argument("--fraction", type=float, default=None, help="--adequacy-fraction (default: the selection's 1/3)")
    ap.add_argument("--tag", default="", help="suffix of the output files, e.g. _fraction1")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    args = ap.parse_args(argv)
    needs = parse_accuracy(args.accuracy)
    # A test point published by a plain `tradeoff --publish` has no role yet, and would be family
    # evidence for its own scene: give every published point its role first (no leakage).
    for pt in transfer.spec():
        f = transfer.published(pt.name) / data.STUDY_FILE
        if f.exists():
            transfer.ensure_groups(f, pt.role)
    results = []
    for pt in (p for p in transfer.spec() if p.role == "test"):
        scene = load(transfer.scene_file(pt.name))
        chosen, ev = select_model(scene, None, args.accuracy, args.fraction)
        f = transfer.published(pt.name) / data.STUDY_FILE
        rec = {"point": pt.name, "groups": pt.given, "model": ev.get("name"), "why": ev.get("why") or ev.get("reason")}
        rec["predicted_speedup"] = ev.get("predicted_speedup")
        rec["predicted"] = {
            k: {kk: v.get(kk) for kk in ("bias", "interval", "bound", "why")}
            for k, v in (ev.get("adequacy") or {}).items()
        }
        if not f.exists():
            rec["status"] = "not run yet (python -m liggghts_drum transfer --run --names " + pt.name + ")"
            results.append(rec)
            continue
        study = load_study(f)
        name = ev.get("name")
        if name and name != "as written":
            rec.update(measure(study, name, needs))
            rec["status"] = "measured"
            rec["all_within"] = all(e["within"] for e in rec["errors"].values())
            rec["meets_target"] = rec["all_within"] and rec["cpu_ratio"] >= TARGET_SPEEDUP
        else:
            rec["status"] = "as written (no saving)"
            rec["cpu_ratio"] = 1.0
            rec["meets_target"] = False
        # what every knob would have given, measured: the whole picture beside the choice
        rec["knobs_measured"] = {k: measure(study, k, needs) for k in biasmodel.KNOBS}
        rec["hindsight"] = hindsight(rec["knobs_measured"])
        results.append(rec)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    doc = {
        "accuracy": args.accuracy,
        "fraction": args.fraction or DEFAULT_FRACTION,
        "keys": ACCURACY_KEYS,
        "target_speedup": TARGET_SPEEDUP,
        "points": results,
    }
    write_json(out / f"bench_transfer{args.tag}.json", doc)
    (out / f"bench_transfer{args.tag}.md").write_text(markdown(doc))
    print(markdown(doc))
    return 0


def markdown(doc: dict) -> str:
    lines = [
        f"# Transfer proof: accuracy {doc['accuracy']} at {doc['fraction']:.2g} of each, "
        f"target >= {doc['target_speedup']:g}x less CPU",
        "",
        "Written by `benchmarks/bench_transfer.py` from the held-out test points' studies.",
        "",
        "Hindsight: the cheapest knob whose measured errors were all within the accuracy (what a "
        "selection that knew the results would have run); the choice is safe when its errors are "
        "within, and as cheap as it could be when it is the hindsight's.",
        "",
        "| drum | chosen model | hindsight | predicted speed-up | measured CPU ratio | "
        + " | ".join(k for k in doc["accuracy"].split(",") if k)
        + " | verdict |",
        "|---|---|---|---|---|" + "---|" * len([k for k in doc["accuracy"].split(",") if k]) + "---|",
    ]
    for r in doc["points"]:
        errs = r.get("errors") or {}
        cells = []
        for k in (k.split("=")[0] for k in doc["accuracy"].split(",") if k):
            e = errs.get(k)
            if not e:
                cells.append("—")
                continue
            extra = f" ({e['noise_out']:.3g} noise out)" if "noise_out" in e else ""
            cells.append(f"{e['measured']:+.3g}{extra} {'✓' if e['within'] else '✗'}")
        verdict = (
            "meets the target"
            if r.get("meets_target")
            else r.get("status", "")
            if r.get("status") != "measured"
            else ("within the accuracy, short of 5x" if r.get("all_within") else "outside the accuracy")
        )
        ps = r.get("predicted_speedup")
        predicted = f"{ps:.3g}x" if ps else "—"
        measured = f"{r['cpu_ratio']:.3g}x" if isinstance(r.get("cpu_ratio"), float) else "—"
        lines.append(
            f"| {r['point']} | {r.get('model')} | {r.get('hindsight', '—')} | {predicted} | {measured} | "
            + " | ".join(cells)
            + f" | {verdict} |"
        )
    lines += ["", "Why each model was chosen (the selection's own words):", ""]
    lines += [f"- {r['point']}: {r.get('why')}" for r in doc["points"]]
    lines += ["", "Every knob, measured on each drum (worst twin against the scene as written):", ""]
    for r in doc["points"]:
        for k, m in (r.get("knobs_measured") or {}).items():
            if not m.get("variant_rows"):
                continue
            errs = ", ".join(f"{q} {e['measured']:+.3g}" for q, e in m["errors"].items())
            lines.append(f"- {r['point']}, {k}: CPU ratio {m['cpu_ratio']:.3g}x; {errs}")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
