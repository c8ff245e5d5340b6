"""Multisphere clumps on two MPI ranks against one: same statistics, how many bodies cross ranks, speed.

LIGGGHTS-PUBLIC 3.8 does not refuse ``fix multisphere`` on several ranks, and a 2-rank run matched
the serial one for 3,000 steps (docs/liggghts-3.8-multisphere-notes.md). A short match is not
proof: bodies that straddle the rank boundary for a whole run are where a decomposition bug would
show. This study runs a campaign clump scene (default: the clumps_mu0.7 10 d_p periodic slice at
dt = t_col/10, 2,129 bodies, three revolutions) on two ranks from the same initial state as a
finished one-rank run, analyses it with the shared post-processor, and compares TVP, spin, θ and
the wall ratios within their combined block errors (``tradeoff.metrics.compare``). It also counts,
per dump frame, the bodies whose spheres lie on both sides of the rank boundary (LIGGGHTS splits
the box at its midplane along the processor grid's split axis, read from the log).

Usage: python benchmarks/study_clumps_np2.py ONE_RANK_RUN_DIR [-o OUT_DIR] [--out results.json]
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from liggghts_drum.deck.render import render  # noqa: E402
from liggghts_drum.frames import iter_frames  # noqa: E402
from liggghts_drum.liggghts.launcher import Launcher  # noqa: E402
from liggghts_drum.scene import load  # noqa: E402
from liggghts_drum.tradeoff.metrics import agrees, compare, load_point, tolerance_needed  # noqa: E402
from liggghts_drum.workflow import analyze_run  # noqa: E402

GRID = re.compile(r"(\d+) by (\d+) by (\d+) MPI processor grid")
LOOP = re.compile(r"^Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps", re.M)


def straddling(run_dir: Path, axis: int, every: int = 10) -> dict:
    """Bodies with spheres on both sides of the plane ``x_axis = 0`` (the box midplane), per frame."""
    counts = []
    dumps = sorted((run_dir / "dumps").glob("dump.*.txt*"))
    for f in dumps[::every]:
        for fr in iter_frames([str(f)]):
            mol = np.asarray(fr["mol"], int)
            side = np.asarray(fr["xyz"[axis]]) > 0.0
            order = np.argsort(mol, kind="stable")
            m, s = mol[order], side[order]
            starts = np.r_[0, np.flatnonzero(np.diff(m)) + 1]
            both = np.logical_or.reduceat(s, starts) & ~np.logical_and.reduceat(s, starts)
            counts.append(int(both.sum()))
    return {"frames": len(counts), "mean": float(np.mean(counts)) if counts else 0.0,
            "min": int(min(counts)) if counts else 0, "max": int(max(counts)) if counts else 0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("one_rank_run", type=Path, help="a finished one-rank run folder of a clump scene")
    ap.add_argument("-o", "--output", type=Path, default=None, help="folder of the 2-rank run")
    ap.add_argument("--out", type=Path, default=None, help="write the result as JSON here")
    args = ap.parse_args(argv)
    scene = load(args.one_rank_run / "scene.toml")
    out = args.output or args.one_rank_run.with_name(args.one_rank_run.name + "_np2")
    if not (out / "analysis" / "summary.json").exists():
        paths = render(scene, out)  # the same scene and initial state; only the launcher differs
        launcher = Launcher(np=2)
        cmd = launcher.command(paths["deck"].name, "log.liggghts")
        t0 = time.monotonic()
        outcome = launcher.run(cmd, out, out / "stdout.txt")
        if outcome.code != 0:
            print(f"error: the 2-rank run failed (exit {outcome.code}); see {out}/log.liggghts", file=sys.stderr)
            return 1
        (out / "run.json").write_text(json.dumps({"status": "ok", "wall_s": time.monotonic() - t0, "np": 2}))
        analyze_run(scene, out)
    log = (out / "log.liggghts").read_text()
    grid = [int(g) for g in GRID.search(log).groups()]
    axis = int(np.argmax(grid))
    one = load_point(args.one_rank_run)
    two = load_point(out) if one is not None else None
    if two is None:
        # load_point needs run.json's cost fields; build the comparison from the analyses directly
        from liggghts_drum.tradeoff import metrics
        two = metrics.PointResult(**{**one.__dict__, **_point_fields(out, one)})
    metrics_ = compare(two, one)
    result = {"scene": scene.name, "digest": scene.digest(), "processor_grid": grid, "split_axis": "xyz"[axis],
              "straddling_bodies": straddling(out, axis),
              "loop_time_s": {"np2": float(LOOP.search(log).group(1)),
                              "np1": float(LOOP.findall((args.one_rank_run / "log.liggghts").read_text())[-1][0])},
              "quantities": {q: {"tol_needed": tolerance_needed(m), "agrees": agrees(m), "rms_rel": m.get("rms_rel"),
                                 "max_abs_z": m.get("max_abs_z")} for q, m in metrics_.items()}}
    result["speedup_wall"] = result["loop_time_s"]["np1"] / result["loop_time_s"]["np2"]
    print(json.dumps(result, indent=2))
    if args.out:
        args.out.write_text(json.dumps(result, indent=2) + "\n")
    return 0 if all(v["agrees"] for v in result["quantities"].values()) else 1


def _point_fields(run_dir: Path, like) -> dict:
    from liggghts_drum.io import read_json
    from liggghts_drum.tradeoff.metrics import read_profile
    s = read_json(run_dir / "analysis" / "summary.json") or {}
    p = read_profile(run_dir / "analysis" / "profile.csv")
    w = s.get("wall") or {}
    f = lambda v: float("nan") if v is None else float(v)  # noqa: E731
    return {"r_m": p["r_m"], "v_t": p["v_t_mps"], "v_t_err": p["v_t_err_mps"], "spin": p["spin_radps"],
            "spin_err": p["spin_err_radps"], "count": p["count"], "theta_deg": f(s.get("angle_of_repose_deg")),
            "theta_err_deg": f(s.get("angle_of_repose_err_deg")),
            "wall": {k: (f(w.get(k)), f(w.get(k + "_err"))) for k in ("velocity_ratio", "spin_ratio")}}


if __name__ == "__main__":
    sys.exit(main())
