"""LIGGGHTS throughput (particle-steps per second per rank) on the base case's dense bed and on
``small.toml``, primitive wall against mesh wall, serial against two ranks.

Numbers are measured side by side in one run, interleaved over repeats, and reported as ratios as
well as absolute rates: this machine is shared and noisy. Each scene is first settled once (its
settle phase, drum at rest) so the bed is dense; every timed case then resumes from that restart
file and runs the rotating drum for a fixed number of steps. The rate is LIGGGHTS' own "Loop time"
of that run (start-up and file I/O excluded).

Usage: python benchmarks/bench_liggghts.py [--steps N] [--repeats R] [--out results.json]
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from liggghts_drum.liggghts.launcher import Launcher  # noqa: E402
from liggghts_drum.liggghts.runner import run_liggghts, sphere_count  # noqa: E402
from liggghts_drum.scene import derive, load  # noqa: E402

LOOP = re.compile(r"^Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", re.M)


def settled(scene, cache: Path) -> Path:
    """A run folder holding ``scene`` settled (restart at the end of its settle phase)."""
    folder = cache / scene.digest()
    if not (folder / "run.json").exists():
        run_liggghts(scene, folder, progress=True, stop_at_step=derive(scene).settle_steps)
    return folder


def rate(scene, settled_dir: Path, steps: int, np: int) -> float:
    """Particle-steps per second per rank of ``steps`` rotating steps from the settled bed."""
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        shutil.copytree(settled_dir, run)
        start = derive(scene).settle_steps
        run_liggghts(scene, run, progress=False, stop_at_step=start + steps, launcher=Launcher(np=np))
        log = (run / f"log.resume.{start}.liggghts").read_text()
    t, procs, n_steps, _ = LOOP.search(log).groups()
    return sphere_count(scene) * int(n_steps) / float(t) / int(procs)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument(
        "--cache",
        type=Path,
        default=Path(tempfile.gettempdir()) / "liggghts_drum_bench",
        help="where the settled beds are kept between benchmark runs",
    )
    args = ap.parse_args(argv)
    scenes = ROOT / "reference" / "third2010" / "scenes"
    settle = {"run.settle_s": 0.3}
    base, small = load(scenes / "base.toml").replace(**settle), load(scenes / "small.toml")
    base_mesh, small_mesh = (s.replace(**{"drum.wall": "mesh"}) for s in (base, small))
    cases = {
        "base_primitive_np1": (base, 1),
        "base_mesh_np1": (base_mesh, 1),
        "base_primitive_np2": (base, 2),
        "small_primitive_np1": (small, 1),
        "small_mesh_np1": (small_mesh, 1),
    }
    beds = {name: settled(scene, args.cache) for name, (scene, _) in cases.items()}
    rates = {k: [] for k in cases}
    for r in range(args.repeats):
        for name, (scene, np) in cases.items():
            steps = args.steps * (10 if name.startswith("small") else 1)
            rates[name].append(rate(scene, beds[name], steps, np))
            print(f"repeat {r + 1}/{args.repeats} {name:22s} {rates[name][-1]:.3e} particle-steps/s/rank", flush=True)
    med = {k: statistics.median(v) for k, v in rates.items()}
    result = {
        "median_particle_steps_per_s_per_rank": med,
        "ratios": {
            "base mesh / primitive": med["base_mesh_np1"] / med["base_primitive_np1"],
            "base 2 ranks / 1 rank (per rank)": med["base_primitive_np2"] / med["base_primitive_np1"],
            "small mesh / primitive": med["small_mesh_np1"] / med["small_primitive_np1"],
            "small / base (primitive)": med["small_primitive_np1"] / med["base_primitive_np1"],
        },
        "steps": args.steps,
        "repeats": args.repeats,
    }
    report(result, args.out)
    return 0


def report(result: dict, out: Path | None) -> None:
    """Print the result and, with ``out``, write it there (JSON)."""
    print(json.dumps(result, indent=2))
    if out:
        out.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    sys.exit(main())
