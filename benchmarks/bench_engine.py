"""Throughput of the numpy engine against LIGGGHTS on one rank, same state, same model.

Two cases: ``small.toml`` (300 spheres) and a dense periodic slice of a 100 mm drum with 2,000
spheres of 3 mm (Table 2 contact model). Each bed is first settled (by LIGGGHTS, which is faster)
with the drum at rest; both codes then start from that settled bed, at rest, with the drum
turning and run the same number of steps. LIGGGHTS time is its own "Loop time" (setup excluded),
numpy time is the stepping loop. Each code keeps its own neighbour skin: LIGGGHTS the scene's
(d/2, as the decks run it), the numpy engine its ``Model.skin`` (d/10); the skin changes the work,
not the forces. The machine is shared, so the two codes run interleaved, ``--repeats`` times each,
and the ratio reported is the median of the per-repeat ratios.
Also: peak traced memory of the numpy engine against N, and a profile of its time step.

Run: ``.venv/bin/python benchmarks/bench_engine.py [--steps N] [--repeats R] [--sizes 2000 8000] [--profile]``. Keep it
small: the machine is shared.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import re
import shutil
import subprocess
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

from liggghts_drum import frames
from liggghts_drum.engine import Simulation, State, build
from liggghts_drum.scene import derive, from_dict, load

ROOT = Path(__file__).resolve().parent.parent

DECK = """\
atom_style      granular
atom_modify     map array
boundary        f f p
newton          off
communicate     single vel yes
units           si
read_data       bench.data
neighbor        {skin!r} bin
neigh_modify    delay 0
fix             m1 all property/global youngsModulus peratomtype 5.0e6 5.0e6
fix             m2 all property/global poissonsRatio peratomtype 0.45 0.45
fix             m3 all property/global kn peratomtypepair 2 {kn!r} {kn!r} {kn!r} {kn!r}
fix             m4 all property/global kt peratomtypepair 2 {kt!r} {kt!r} {kt!r} {kt!r}
fix             m5 all property/global gamman peratomtypepair 2 {gnpp!r} {gnpw!r} {gnpw!r} {gnpw!r}
fix             m6 all property/global gammat peratomtypepair 2 {gtpp!r} {gtpw!r} {gtpw!r} {gtpw!r}
fix             m7 all property/global coefficientFriction peratomtypepair 2 {mu!r} {muw!r} {muw!r} {muw!r}
pair_style      gran model hooke/stiffness tangential history limitForce on
pair_coeff      * *
timestep        {dt!r}
fix             gravi all gravity {g!r} vector 0.0 -1.0 0.0
fix             drum all wall/gran model hooke/stiffness tangential history primitive type 2 &
                zcylinder {radius!r} 0.0 0.0 shear x {shear!r} limitForce on
fix             integr all nve/sphere
thermo          100000
dump            d all custom {steps} final.*.txt id x y z
dump_modify     d sort id
run             {steps}
"""


def slice_scene(n: int = 2000):
    """A dense periodic slice: D = 100 mm, d = 3 mm, length chosen for ~40 % fill with ``n`` spheres."""
    length = n * 1.41e-8 / 0.545 / (0.4 * np.pi * 0.05**2)
    return from_dict(
        {
            "name": f"slice{n}",
            "drum": {
                "diameter_m": 0.1,
                "length_m": float(round(length, 4)),
                "rpm": 10.0,
                "wall": "primitive",
                "end_caps": "periodic",
            },
            "particles": {"count": n},
            "engine": {"name": "numpy"},
        }
    )


def settled(scene, steps: int):
    """A numpy simulation of ``scene`` from its bed settled by LIGGGHTS for ``steps`` (drum at rest).

    The returned simulation starts at rest with the drum turning from its first step.
    """
    sim = build(scene)
    work = Path(tempfile.mkdtemp(prefix="bench_settle_"))
    try:
        liggghts(sim, scene, steps, work, shear=0.0)
        x = frames.read_frames(work / f"final.{steps}.txt")[0]
        pos = np.column_stack([x["x"], x["y"], x["z"]])
    finally:
        shutil.rmtree(work, ignore_errors=True)
    b = sim.bodies
    state = State(0, pos, np.zeros_like(pos), np.zeros_like(pos), None)
    return Simulation(sim.model.replace(settle_steps=0), b, state)


def write_data(path: Path, sim) -> None:
    x = sim.state.x
    dia = 2 * sim.bodies.sphere_radius
    rho = float(sim.bodies.mass[0] / (np.pi / 6 * dia[0] ** 3))
    r_box = sim.model.drum_radius + 0.01
    half = 0.5 * sim.model.length
    lines = [
        "bench",
        "",
        f"{len(x)} atoms",
        "2 atom types",
        "",
        f"{-r_box} {r_box} xlo xhi",
        f"{-r_box} {r_box} ylo yhi",
        f"{-half} {half} zlo zhi",
        "",
        "Atoms",
        "",
    ]
    lines += [f"{i + 1} 1 {dia[i]:.12e} {rho!r} {x[i, 0]:.12e} {x[i, 1]:.12e} {x[i, 2]:.12e}" for i in range(len(x))]
    path.write_text("\n".join(lines) + "\n")


def liggghts(sim, scene, steps: int, work: Path, shear: float | None = None) -> float:
    """Seconds LIGGGHTS reports for ``steps`` steps ("Loop time"), from the same state."""
    d = derive(scene)
    m = sim.model
    write_data(work / "bench.data", sim)
    (work / "in.bench").write_text(
        DECK.format(
            skin=d.skin_m,
            kn=m.kn,
            kt=m.kt,
            gnpp=m.gamman_pp,
            gnpw=m.gamman_pw,
            gtpp=m.gammat_pp,
            gtpw=m.gammat_pw,
            mu=m.mu_p,
            muw=m.mu_wall,
            dt=m.dt,
            g=-m.gravity[1],
            radius=m.drum_radius,
            shear=m.omega * m.primitive_factor if shear is None else shear,
            steps=steps,
        )
    )
    proc = subprocess.run(
        ["stdbuf", "-o0", "liggghts", "-in", "in.bench", "-log", "log.bench"],
        cwd=work,
        capture_output=True,
        text=True,
        errors="replace",
    )
    out = proc.stdout
    if proc.returncode:
        raise RuntimeError(f"liggghts failed ({proc.returncode}):\n{out[-3000:]}\n{proc.stderr[-2000:]}")
    loop = re.search(r"Loop time of ([0-9.eE+-]+) on 1 procs for (\d+) steps with (\d+) atoms", out)
    assert loop and int(loop.group(3)) == d.n_particles, out[-2000:]
    return float(loop.group(1))


def numpy_time(sim, steps: int) -> float:
    t = time.perf_counter()
    sim.advance(steps)
    return time.perf_counter() - t


def memory_vs_n(ns=(2000, 4000, 8000, 16000), steps: int = 50) -> list[tuple[int, float]]:
    """Peak traced bytes per particle while stepping (after the build)."""
    out = []
    for n in ns:
        sim = build(slice_scene(n))
        sim.advance(5)
        tracemalloc.start()
        sim.advance(steps)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        out.append((n, peak / n))
    return out


def fresh(sim):
    """A copy of ``sim`` at its current state (each repeat starts from the same settled bed)."""
    return Simulation(sim.model, sim.bodies, sim.state.copy())


def profile(sim, steps: int) -> str:
    prof = cProfile.Profile()
    prof.enable()
    sim.advance(steps)
    prof.disable()
    s = io.StringIO()
    pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(14)
    return s.getvalue()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000, help="timed steps per code, case and repeat")
    ap.add_argument("--repeats", type=int, default=5, help="interleaved LIGGGHTS/numpy repeats per case")
    ap.add_argument("--settle", type=int, default=20000, help="LIGGGHTS settling steps before timing")
    ap.add_argument("--profile", action="store_true", help="print a cProfile of the 2,000-sphere case")
    ap.add_argument("--no-memory", action="store_true", help="skip the memory-against-N measurement")
    ap.add_argument("--sizes", type=int, nargs="+", default=[2000], help="particle counts of the dense slices")
    args = ap.parse_args()
    cases = [("small.toml", load(ROOT / "reference/third2010/scenes/small.toml"))]
    cases += [(f"slice {n}", slice_scene(n)) for n in args.sizes]
    print(
        f"{'case':<12} {'N':>6} {'steps':>6} {'numpy s':>9} {'LIGGGHTS s':>10} "
        f"{'numpy Mps/s':>12} {'LIGGGHTS Mps/s':>14} {'ratio':>6}"
    )
    for name, scene in cases:
        sim = settled(scene, args.settle)
        n = sim.bodies.n
        ps = n * args.steps
        ratios = []
        for _rep in range(args.repeats):
            work = Path(tempfile.mkdtemp(prefix="bench_engine_"))
            try:
                t_l = liggghts(sim, scene, args.steps, work)
            finally:
                shutil.rmtree(work, ignore_errors=True)
            t_n = numpy_time(fresh(sim), args.steps)
            ratios.append(t_l / t_n)
            print(
                f"{name:<12} {n:>6} {args.steps:>6} {t_n:>9.2f} {t_l:>10.2f} {ps / t_n / 1e6:>12.3f} "
                f"{ps / t_l / 1e6:>14.3f} {t_l / t_n:>6.3f}",
                flush=True,
            )
        print(
            f"{name:<12} median ratio {np.median(ratios):.3f} (min {min(ratios):.3f}, max {max(ratios):.3f}, "
            f"{args.repeats} repeats); numpy skin {sim.model.skin:.3g} m, LIGGGHTS skin "
            f"{derive(scene).skin_m:.3g} m",
            flush=True,
        )
        if args.profile and n >= 2000:
            print(profile(fresh(sim), args.steps))
    if not args.no_memory:
        print("\npeak traced memory while stepping (numpy engine):")
        for n, b in memory_vs_n():
            print(f"  N = {n:>5}: {b / 1024:.2f} KiB per particle")


if __name__ == "__main__":
    main()
