"""Where the text reader changes parser: numpy's ``loadtxt`` against pandas' ``read_csv`` per block size.

Usage::

    python benchmarks/bench_parse_small.py [--rounds 5] [--out benchmarks/results/bench_parse_small]

For frames of 10 to 30,000 rows of the paper's 14 dump columns (``%g`` numbers, single spaces, as
LIGGGHTS writes them), times ``frames.text._parse_block`` with each parser forced
(``SMALL_BLOCK_VALUES`` set to parse every block with numpy, or none), in the same process, the two
interleaved and their order swapped every round (the machine is shared: the ratio is taken within a
round, then the median). CPU seconds (``time.process_time``) per block; the ratio is pandas / numpy,
so > 1 means numpy is faster. ``SMALL_BLOCK_VALUES`` in ``liggghts_drum/frames/text.py`` is set from
where the ratio crosses 1. Writes ``OUT.json`` and ``OUT.md``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from liggghts_drum.frames import text  # noqa: E402

NCOL = 14
ROWS = (10, 30, 100, 300, 1000, 1430, 3000, 10000, 30000)


def block(nrows: int, seed: int = 0) -> bytes:
    a = np.random.default_rng(seed).normal(size=(nrows, NCOL))
    return ("\n".join(" ".join(f"{v:g}" for v in r) for r in a) + "\n").encode()


def cpu_per_call(b: bytes, nrows: int, small: int) -> float:
    text.SMALL_BLOCK_VALUES = small
    usecols = list(range(NCOL))
    n = max(3, 3000 // nrows)
    t0 = time.process_time()
    for _ in range(n):
        text._parse_block(b, nrows, NCOL, usecols)
    return (time.process_time() - t0) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "bench_parse_small"))
    args = ap.parse_args()
    keep = text.SMALL_BLOCK_VALUES
    rows = []
    for nrows in ROWS:
        b = block(nrows)
        first = text._parse_block(b, nrows, NCOL, list(range(NCOL)))
        ratios, t_np, t_pd = [], [], []
        for k in range(args.rounds):
            order = ("numpy", "pandas") if k % 2 == 0 else ("pandas", "numpy")
            t = {which: cpu_per_call(b, nrows, 10**12 if which == "numpy" else 0) for which in order}
            t_np.append(t["numpy"])
            t_pd.append(t["pandas"])
            ratios.append(t["pandas"] / t["numpy"])
        text.SMALL_BLOCK_VALUES = 0
        same = all(np.array_equal(x, y) for x, y in zip(first, text._parse_block(b, nrows, NCOL, list(range(NCOL)))))
        rows.append(
            {
                "rows": nrows,
                "values": nrows * NCOL,
                "numpy_cpu_ms": 1e3 * statistics.median(t_np),
                "pandas_cpu_ms": 1e3 * statistics.median(t_pd),
                "pandas_over_numpy": statistics.median(ratios),
                "identical": same,
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    text.SMALL_BLOCK_VALUES = keep
    out = Path(args.out)
    meta = {"rounds": args.rounds, "ncol": NCOL, "threshold_values": keep, "numpy": np.__version__}
    out.with_suffix(".json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1) + "\n")
    lines = [
        "# Text dump blocks: numpy loadtxt against pandas read_csv",
        "",
        f"`python benchmarks/bench_parse_small.py --rounds {args.rounds}`: CPU ms per block (median of the "
        f"rounds), {NCOL} columns, `%g` numbers; ratio pandas / numpy (> 1: numpy faster) taken within each "
        f"round. The reader uses numpy for blocks of at most {keep:,} values.",
        "",
        "| rows | values | numpy ms | pandas ms | pandas / numpy | identical |",
        "|---:|---:|---:|---:|---:|:---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['rows']:,} | {r['values']:,} | {r['numpy_cpu_ms']:.3f} | {r['pandas_cpu_ms']:.3f} | "
            f"{r['pandas_over_numpy']:.2f} | {'yes' if r['identical'] else 'NO'} |"
        )
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
