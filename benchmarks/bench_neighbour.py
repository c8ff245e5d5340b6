"""Neighbour skin per scene family: LIGGGHTS throughput against the skin, the same physics.

The skin changes only when the neighbour lists are rebuilt (and so the order of floating-point
sums), never the equations of motion. Too thin a skin rebuilds the lists every few steps, too thick
a one makes every pair search and list longer; the best value depends on how far particles move
between rebuilds, so on dt and on the flow. This script measures it side by side, interleaved over
repeats, on the scene families the campaign runs: for each case the bed is settled once (default
skin), then every skin resumes from that restart file and runs the rotating drum for a fixed
number of steps. The rate is particle-steps per CPU second of the LIGGGHTS process (getrusage of the child: far
less sensitive to other load on a shared machine than wall time); LIGGGHTS' own "Loop time" rate
is kept beside it.

Reported per case: median particle-steps per CPU second per skin, the fastest skin, and the ratio of
the deck's default (``scene.derive``'s skin rule) to the fastest -- the deck is within 5 % of the
hand-tuned optimum when that ratio is >= 0.95.

Usage: python benchmarks/bench_neighbour.py [--repeats R] [--scale S] [--out results.json] [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import re
import resource
import shutil
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from liggghts_drum.deck.render import Resume  # noqa: E402
from liggghts_drum.liggghts.launcher import Launcher  # noqa: E402
from liggghts_drum.liggghts.runner import LiggghtsEngine, latest_restart, run_liggghts, sphere_count  # noqa: E402
from liggghts_drum.scene import derive, load  # noqa: E402
from liggghts_drum.tradeoff.study import apply_overrides, knob_overrides  # noqa: E402

LOOP = re.compile(r"^Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", re.M)
SCENES = ROOT / "reference" / "third2010" / "scenes"
SKINS_DP = (0.1, 0.15, 0.2, 0.3, 0.5)


def cases(quick: bool) -> dict:
    """name -> (scene, rotating steps). Scenes as the campaign runs them (paper dt, or the reduced model)."""
    settle = {"run.settle_s": 0.3}
    base = load(SCENES / "base.toml").replace(**settle)
    reduced = {"slice_dp": 10.0, "dt_fraction": 0.1}
    out = {"small (300 spheres, dt t_col/30)": (load(SCENES / "small.toml").replace(**settle), 20000)}
    if quick:
        return out
    out["base (19,380 spheres, dt t_col/30)"] = (base, 3000)
    out["base (19,380 spheres, dt t_col/10)"] = (base.replace(**{"run.dt_fraction": 0.1}), 3000)
    for name in ("f26_mu0.7", "f26_mu0.7_lifters", "clumps_mu0.7"):
        sc = load(SCENES / f"{name}.toml").replace(**settle)
        out[f"{name} slice 10 d_p, dt t_col/10"] = (apply_overrides(sc, knob_overrides(sc, reduced)), 10000)
    return out


def settled(scene, cache: Path) -> Path:
    """A run folder holding ``scene`` settled (restart at the end of its settle phase)."""
    folder = cache / scene.digest()
    if latest_restart(folder) is None:
        run_liggghts(scene, folder, progress=False, stop_at_step=derive(scene).settle_steps)
    return folder


def rate(scene, skin_dp: float | None, bed: Path, steps: int) -> float:
    """Particle-steps per second of ``steps`` rotating steps from the settled bed at this skin."""
    variant = scene if skin_dp is None else scene.replace(**{"run.skin_m": skin_dp * derive(scene).d_p_m})
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        restart, step = latest_restart(bed)
        # render first (an empty folder is this variant's), then bring the settled bed's restart in
        paths = LiggghtsEngine().write_input(
            variant, run, Resume(f"restart/{restart.name}", step), end_step=step + steps
        )
        (run / "restart").mkdir(exist_ok=True)
        shutil.copy2(restart, run / "restart" / restart.name)
        launcher = Launcher(np=1)
        cmd = launcher.command(paths["deck"].name, "log.bench")
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        launcher.run(cmd, run, run / "stdout.txt")
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        log = (run / "log.bench").read_text()
    m = LOOP.search(log)
    if m is None:
        raise RuntimeError(f"no Loop time in the log of {variant.name} skin {skin_dp}: {log[-500:]}")
    t, procs, n_steps, _ = m.groups()
    cpu_s = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    ps = sphere_count(variant) * int(n_steps)
    # CPU seconds (the whole process: start-up is the same for every skin) are far less sensitive to
    # other load on a shared machine than the wall-clock "Loop time"; both are kept
    return ps / cpu_s, ps / float(t) / int(procs)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--scale", type=float, default=1.0, help="multiply every case's step count")
    ap.add_argument("--quick", action="store_true", help="the small drum only (a smoke test)")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "liggghts_drum_bench_nb")
    args = ap.parse_args(argv)
    todo = cases(args.quick)
    beds = {name: settled(scene, args.cache) for name, (scene, _) in todo.items()}
    skins = (None,) + SKINS_DP  # None: the deck's default
    rates: dict[str, dict[str, list[float]]] = {n: {str(s): [] for s in skins} for n in todo}
    loop_rates: dict[str, dict[str, list[float]]] = {n: {str(s): [] for s in skins} for n in todo}
    for r in range(args.repeats):
        for name, (scene, steps) in todo.items():
            for s in skins if r % 2 == 0 else tuple(reversed(skins)):  # interleaved, order alternating
                v, v_loop = rate(scene, s, beds[name], int(steps * args.scale))
                rates[name][str(s)].append(v)
                loop_rates[name][str(s)].append(v_loop)
                print(
                    f"repeat {r + 1}/{args.repeats} {name:42s} skin {s if s else 'default':>7} d_p "
                    f"{v:.3e} particle-steps per CPU s ({v_loop:.3e} per Loop-time s)",
                    flush=True,
                )
    result = {"cases": {}, "repeats": args.repeats, "skins_dp": list(SKINS_DP)}
    for name, (scene, steps) in todo.items():
        default_dp = derive(scene).skin_m / derive(scene).d_p_m
        runs = {k: list(v) for k, v in rates[name].items()}
        same = next((k for k in runs if k != "None" and math.isclose(float(k), default_dp)), None)
        if same is not None:  # the default is one of the tuned skins: the same deck, so pool its repeats
            runs[same] = runs["None"] = runs["None"] + runs[same]
        med = {k: statistics.median(v) for k, v in runs.items()}
        tuned = {k: v for k, v in med.items() if k != "None"}
        best = max(tuned, key=tuned.get)
        result["cases"][name] = {
            "steps": int(steps * args.scale),
            "median_particle_steps_per_cpu_s": med,
            "median_particle_steps_per_loop_s": {k: statistics.median(v) for k, v in loop_rates[name].items()},
            "fastest_skin_dp": float(best),
            "default_skin_dp": default_dp,
            "default_over_fastest": med["None"] / tuned[best],
            "spread_over_fastest": min(tuned.values()) / tuned[best],
            "all_per_cpu_s": rates[name],
            "all_per_loop_s": loop_rates[name],
        }
    print(
        json.dumps({k: {kk: vv for kk, vv in v.items() if kk != "all"} for k, v in result["cases"].items()}, indent=2)
    )
    if args.out:
        args.out.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
