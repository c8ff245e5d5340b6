"""Level 2: the same initial state in LIGGGHTS (the drum deck) and the numpy engine, trajectory by trajectory.

The drum deck is rendered as for any run, with one change: its dump writes 17 significant digits
and the first frame (``dump_modify ... first yes format ...``), so the numpy engine starts from
*exactly* the state LIGGGHTS holds after placing the clumps (step 1: the insertion step moves
nothing, gravity starts after it), and numpy step ``k`` is compared with LIGGGHTS step ``k + 1``.

What "agree" means: both codes run the same discrete map in a different order of floating-point
operations, so their trajectories differ by round-off that chaos amplifies. The tolerance is that
growth measured on the numpy engine itself: a *twin* run whose initial positions are perturbed by
one unit of round-off (``eps |x|``, eps = 2.2e-16). LIGGGHTS vs numpy must stay within
``TWIN_FACTOR`` times the twin's divergence (plus a floor of 1e-13 d) while the twin is below
``SATURATION`` d (after that both are chaotic and only statistics can be compared, level 3). The
paper variant (eqs. 2-3, Adams-Bashforth 3) is compared with LIGGGHTS the same way: it differs
at O(dt) from the first contact.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import data, layout
from ..deck.initial import axis_quaternion
from ..deck.render import dump_columns
from ..errors import RunFailure
from ..frames import dump_files, read_frames
from ..liggghts.runner import LiggghtsEngine
from ..runfolder import RunFolder
from ..scene import Scene, derive, load
from .common import Record, launch_deck

TWIN_FACTOR = 10.0
SATURATION = 1e-2
FLOOR = 1e-13
EPS = np.finfo(float).eps
SCENE = data.scene_file("small")


def trajectory_scene(quick: bool, shape: str) -> Scene:
    """small.toml (spheres or two-sphere clumps), no settling (the drum turns from the start), a short run."""
    n, t = (60, 0.08) if quick else (250, 0.3)
    if shape == "sphere":
        n *= 2
    return load(SCENE).replace(
        **{
            "name": f"trajectory_{shape}",
            "particles.shape": shape,
            "particles.count": n,
            "drum.rpm": 30.0,
            "run.settle_s": 0.0,
            "run.revolutions": t / 2.0,
            "run.dump_interval_s": t / 40,
            "run.restart_interval_s": 10.0,
        }
    )


def run_liggghts_full_precision(scene: Scene, run_dir: Path) -> list:
    """Render the drum deck, make its dump exact (17 digits, first frame), run it, read the dumps."""
    folder = RunFolder(run_dir)
    paths = LiggghtsEngine().write_input(scene, folder)
    deck = paths["deck"].read_text()
    anchor = f"dump_modify     dmp pad {layout.DUMP_PAD}\n"
    if deck.count(anchor) != 1:
        raise RunFailure(f"the drum deck has no unique line {anchor.strip()!r} to patch", run_dir)
    cols = dump_columns(scene)
    fmt = " ".join("%d" if c in ("id", "type", "mol") else "%.17g" for c in cols)
    paths["deck"].write_text(
        deck.replace(anchor, f'dump_modify     dmp pad {layout.DUMP_PAD} first yes sort id format "{fmt}"\n')
    )
    launch_deck(Path(run_dir), paths["deck"].name)
    return read_frames(dump_files(folder.dumps_dir))


def deck_timestep(run_dir: Path) -> float:
    """The timestep as the deck states it (it rounds dt to 10 digits: 1e-10 relative matters here)."""
    for ln in (Path(run_dir) / layout.DECK_FILE).read_text().splitlines():
        if ln.split()[:1] == ["timestep"]:
            return float(ln.split()[1])
    raise RunFailure("no timestep line in the deck", run_dir)


def _state_from_frame(frame, length: float):
    """Body centres and orientations (None for spheres) in a dump frame (mol, then id order)."""
    if "mol" not in frame:
        order = np.argsort(frame["id"])
        x = np.column_stack([frame["x"], frame["y"], frame["z"]]).astype(float)[order]
        return x, None, 2.0 * np.asarray(frame["radius"], float)[order]
    mol = np.asarray(frame["mol"])
    r = np.asarray(frame["radius"], float)
    x = np.column_stack([frame["x"], frame["y"], frame["z"]]).astype(float)
    order = np.lexsort((-r, mol))  # by body, big sphere first
    mol, r, x = mol[order], r[order], x[order]
    big, small = x[0::2], x[1::2].copy()
    dz = small[:, 2] - big[:, 2]
    small[:, 2] -= length * np.round(dz / length)  # unfold across the periodic face
    mb, ms = r[0::2] ** 3, r[1::2] ** 3
    com = (mb[:, None] * big + ms[:, None] * small) / (mb + ms)[:, None]
    axis = (small - big) / np.linalg.norm(small - big, axis=1, keepdims=True)
    return com, axis_quaternion(axis), None


def _spheres_of_frame(frame):
    if "mol" not in frame:
        return np.column_stack([frame["x"], frame["y"], frame["z"]]).astype(float)[np.argsort(frame["id"])]
    mol = np.asarray(frame["mol"])
    r = np.asarray(frame["radius"], float)
    order = np.lexsort((-r, mol))
    return np.column_stack([frame["x"], frame["y"], frame["z"]]).astype(float)[order]


def _numpy_run(
    scene: Scene,
    run_dir: Path,
    com,
    q,
    steps_list,
    *,
    integrator="verlet",
    law="liggghts",
    perturb: bool = False,
    diameters=None,
    substeps: int = 1,
):
    """Numpy engine from the given bodies' state; sphere positions at ``steps_list``.

    ``diameters`` (spheres): take LIGGGHTS' own radii (the data file rounds to 10 digits).
    ``substeps``: run at dt / substeps (the integrator's own error at this dt).
    """
    from ..engine import Bodies, Simulation, State, build

    sc = scene.replace(**{"engine.integrator": integrator, "engine.contact_law": law})
    base = build(sc, run_dir)
    bodies = base.bodies if diameters is None else Bodies.spheres(diameters, scene.particles.density_kgpm3)
    model = base.model.replace(dt=deck_timestep(run_dir) / substeps)
    x = com.copy()
    if perturb:
        x = x * (1.0 + EPS * np.random.default_rng(7).standard_normal(x.shape))
    n = len(x)
    sim = Simulation(model, bodies, State(0, x, np.zeros((n, 3)), np.zeros((n, 3)), None if q is None else q.copy()))
    out, done = [], 0
    for s in steps_list:
        sim.advance((s - done) * substeps)
        done = s
        out.append(np.array(sim.spheres()[0]))
    return out


def divergence(a: np.ndarray, b: np.ndarray, length: float, d: float) -> float:
    """RMS distance of matching spheres in diameters (minimum image along the periodic z)."""
    diff = a - b
    diff[:, 2] -= length * np.round(diff[:, 2] / length)
    return float(np.sqrt((diff**2).sum(axis=1).mean()) / d)


def records(out_dir: Path, quick: bool) -> list[Record]:
    """Spheres (same map: round-off criterion) and clumps (different rotation integrators)."""
    return _case(Path(out_dir) / "spheres", quick, "sphere") + _case(Path(out_dir) / "clumps", quick, "clump")


def _case(out_dir: Path, quick: bool, shape: str) -> list[Record]:
    scene = trajectory_scene(quick, shape)
    d = derive(scene)
    run_dir = out_dir / "liggghts"
    L = scene.drum.length_m
    case = f"trajectories, {'spheres' if shape == 'sphere' else 'clumps'} (Verlet, LIGGGHTS law)"
    try:
        frames = run_liggghts_full_precision(scene, run_dir)
    except RunFailure as exc:
        return [Record(2, case, "LIGGGHTS run", math.nan, None, None, None, detail=exc.reason)]
    first = frames[0]
    com, q, dia_l = _state_from_frame(first, L)
    steps = [f.step - first.step for f in frames]
    lig = [_spheres_of_frame(f) for f in frames]
    num = _numpy_run(scene, run_dir, com, q, steps, diameters=dia_l)
    if shape == "sphere":
        # Same discrete map: the reference is round-off growth (a twin perturbed by eps |x|).
        ref = _numpy_run(scene, run_dir, com, q, steps, diameters=dia_l, perturb=True)
        ref_name = "numpy twin (initial eps|x| perturbation)"
        basis = (
            f"LIGGGHTS-numpy within {TWIN_FACTOR:g} x the divergence of a numpy twin perturbed by eps|x| "
            "(round-off growth), floor 1e-13 d or 10 x the initial difference, while the twin is below 1e-2 d"
        )
    else:
        # LIGGGHTS multisphere and the numpy midpoint rotation are different second-order maps:
        # the reference is the numpy integrator's own error, dt against dt/2.
        ref = _numpy_run(scene, run_dir, com, q, steps, substeps=2)
        ref_name = "numpy dt vs dt/2 (integrator error)"
        basis = (
            f"LIGGGHTS-numpy within {TWIN_FACTOR:g} x numpy's own dt-vs-dt/2 difference (the integrators "
            "differ in the rotation update: O(dt^2) per step), floor 10 x the initial difference (the deck "
            "writes clump templates with 10 digits), while below 1e-2 d"
        )
    paper = _numpy_run(scene, run_dir, com, q, steps, integrator="ab3", law="paper", diameters=dia_l)
    t = np.array(steps) * d.dt_s
    dp = d.d_p_m
    d_ln = np.array([divergence(a, b, L, dp) for a, b in zip(lig, num)])
    d_rf = np.array([divergence(a, b, L, dp) for a, b in zip(ref, num)])
    d_pp = np.array([divergence(a, b, L, dp) for a, b in zip(lig, paper)])
    valid = d_rf < SATURATION
    # The initial states differ by the deck's rounding (clump templates: 10 digits): a floor of 10 x that.
    floor = max(FLOOR, TWIN_FACTOR * float(d_ln[0]))
    bound = TWIN_FACTOR * d_rf + floor
    worst = float(np.max((d_ln / bound)[valid])) if valid.any() else math.nan
    ok = math.isfinite(worst) and worst <= 1.0
    rate = _growth_rate(t, d_rf)
    _plot(out_dir, t, d_ln, d_rf, d_pp, ref_name, case)
    n = d.n_particles
    detail = (
        f"{n} {shape}s in a turning periodic slice (30 rpm), {steps[-1]} steps, dt = {d.dt_s:.3g} s; "
        "divergence = RMS sphere distance / d"
    )
    t_sat = float(t[~valid][0]) if (~valid).any() else None
    return [
        Record(
            2,
            case,
            "max divergence / bound (bound = 10 x reference)",
            worst,
            None,
            None,
            1.0,
            basis,
            verdict="pass" if ok else "FAIL",
            relative=False,
            detail=detail,
            extra={
                "t_s": t.tolist(),
                "liggghts_vs_numpy": d_ln.tolist(),
                "reference": d_rf.tolist(),
                "reference_is": ref_name,
                "paper_ab3_vs_liggghts": d_pp.tolist(),
                "reference_saturates_at_s": t_sat,
            },
        ),
        Record(
            2,
            case,
            "divergence at the end: LIGGGHTS-numpy | reference (d)",
            float(d_ln[-1]),
            float(d_rf[-1]),
            None,
            None,
            detail=f"numpy column: {ref_name}",
        ),
        # Information, not a check: a divergence that leaves 1e-13..1e-3 d within two dumps (the
        # clump reference starts at O(dt^2) of a dt-halving) leaves nothing to fit.
        Record(
            2,
            case,
            "e-folding rate of the reference (1/s)",
            None,
            rate if math.isfinite(rate) else None,
            None,
            None,
            verdict="info",
            detail="fit of log(divergence) between 1e-13 and 1e-3 d"
            + ("" if math.isfinite(rate) else ": fewer than 3 dumps in that range, no fit"),
        ),
        Record(
            2,
            case.replace("Verlet, LIGGGHTS law", "paper law + AB3"),
            "divergence from LIGGGHTS at the 2nd dump | at the end (d)",
            float(d_pp[1]) if len(d_pp) > 1 else math.nan,
            float(d_pp[-1]),
            None,
            None,
            detail="model difference, O(dt) from the first contact: not expected to agree",
        ),
    ]


def _growth_rate(t, dv) -> float:
    sel = (dv > 1e-13) & (dv < 1e-3)
    if sel.sum() < 3:
        return math.nan
    return float(np.polyfit(t[sel], np.log(dv[sel]), 1)[0])


def _plot(out_dir: Path, t, d_ln, d_tw, d_pp, ref_name: str, title: str) -> None:
    """RMS sphere distance between the engines' trajectories against time (PNG and SVG, legend below)."""
    from .. import figstyle as fs

    fig, ax = fs.subplots(figsize=(6, 4))
    floor = 1e-17
    ax.semilogy(t, np.maximum(d_ln, floor), "o-", ms=3, label="LIGGGHTS vs numpy (Verlet, LIGGGHTS law)")
    ax.semilogy(t, np.maximum(d_tw, floor), "s--", ms=3, label=ref_name)
    ax.semilogy(t, np.maximum(d_pp, floor), "^:", ms=3, label="LIGGGHTS vs numpy paper law + AB3")
    ax.set_xlabel("time $t$ (s)")
    ax.set_ylabel("RMS sphere distance / $d$")
    fs.legend_below([ax], ncol=1)
    ax.set_title(title, fontsize=9)
    fs.save(fig, out_dir / "trajectory_divergence.png")
