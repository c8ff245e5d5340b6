"""Two MPI ranks against one on the campaign's own sphere points (issue 26: ``reproduce --np``).

``bench_liggghts.py`` measured the base case (19,380 spheres): 0.96 of one rank's rate per rank on
two. The campaign's other sphere points run as written are the f26 beds (11,220 spheres, the same
drum length, so LIGGGHTS' default 1 x 1 x 2 grid halves the bed along the axis) and the reduced
models are 10 d_p slices (~2,200 spheres). This measures both the same way (each settled once,
then a fixed number of rotating steps resumed from that restart, LIGGGHTS' own "Loop time"),
one rank and two interleaved over repeats; the machine is shared, so the ratio of one repeat's
two runs is what counts, and the load average is recorded beside it.

Usage: python benchmarks/bench_np.py [--steps N] [--repeats R] [--out results.json]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_liggghts import rate, report, settled  # noqa: E402

from liggghts_drum.overrides import apply_overrides, knob_overrides  # noqa: E402
from liggghts_drum.scene import load  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "liggghts_drum_bench")
    args = ap.parse_args(argv)
    scenes = ROOT / "reference" / "third2010" / "scenes"
    settle = {"run.settle_s": 0.3}
    f26 = load(scenes / "f26_mu0.7.toml").replace(**settle)
    sl = apply_overrides(f26, knob_overrides(f26, {"slice_dp": 10.0, "dt_fraction": 0.1}))
    cases = {"f26_np1": (f26, 1), "f26_np2": (f26, 2), "slice_np1": (sl, 1), "slice_np2": (sl, 2)}
    beds = {name: settled(scene, args.cache) for name, (scene, _) in cases.items()}
    rates: dict[str, list[float]] = {k: [] for k in cases}
    loads = []
    for r in range(args.repeats):
        loads.append(os.getloadavg()[0])
        for name, (scene, np) in cases.items():
            steps = args.steps * (3 if name.startswith("slice") else 1)
            rates[name].append(rate(scene, beds[name], steps, np))
            print(f"repeat {r + 1}/{args.repeats} {name:10s} {rates[name][-1]:.3e} particle-steps/s/rank", flush=True)
    per_rank = {k: [b / a for a, b in zip(rates[f"{k}_np1"], rates[f"{k}_np2"], strict=True)] for k in ("f26", "slice")}
    result = {
        "median_particle_steps_per_s_per_rank": {k: statistics.median(v) for k, v in rates.items()},
        "per_rank_2_over_1": {k: {"per_repeat": v, "median": statistics.median(v)} for k, v in per_rank.items()},
        "speedup_2_ranks": {k: 2 * statistics.median(v) for k, v in per_rank.items()},
        "load_1min_at_repeats": loads,
        "steps": args.steps,
        "repeats": args.repeats,
    }
    report(result, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
