"""``render``, ``run`` and ``vtk``: one scene's deck, its run (with ``run --dry-run``'s plan), its ParaView series.

``run --dry-run``'s plan is :func:`liggghts_drum.dryrun.run_plan`'s text; the command hands it this
machine's measured rates (:func:`cpu_rates`), which come from the campaign's results store (the
floor above the sweeps).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import DrumError, InputError
from .options import add_accuracy, add_allow_inaccurate, add_vtk, positive_int

if TYPE_CHECKING:
    from ..scene import Scene

log = logging.getLogger(__name__)


def _load_scene(path: str, args) -> Scene:
    from ..data import resolve_scene, scene_names
    from ..scene import apply_overrides, load

    try:
        scene = load(resolve_scene(path))
    except InputError as exc:
        bare = Path(path).suffix == "" and len(Path(path).parts) == 1  # a name, not a path
        if exc.key == "scene file" and bare and not Path(path).exists():  # say what a name may be
            raise InputError(
                "scene", path, "a scene TOML file or a shipped scene: " + ", ".join(scene_names())
            ) from None
        raise
    overrides = {}
    if getattr(args, "engine", None):
        overrides["engine.name"] = args.engine
    if getattr(args, "np", None):
        overrides["engine.np"] = args.np
    return apply_overrides(scene, overrides) if overrides else scene


def _describe(scene) -> str:
    """One line of what a scene derives to: count and fill level (one given, one derived), dt, steps."""
    from ..scene import derive

    d = derive(scene)
    p = scene.particles
    kind = "clumps" if p.shape == "clump" else "spheres"
    given = "count given" if p.count is not None else "fill level given"
    return (
        f"{scene.name}: {d.n_particles} {kind}, fill level {d.fill_level:.3f} ({given}; packing "
        f"{d.packing_fraction}), dt {d.dt_s:.3e} s = t_col/{1 / scene.run.dt_fraction:.3g}, "
        f"e = {d.restitution:.3f}, {d.total_steps} steps ({d.settle_steps} settling)"
    )


def _notes(scene) -> None:
    """Output intervals the scene asks for that are longer than its run (clamped), on stderr."""
    from ..scene import interval_notes

    for note in interval_notes(scene):
        log.info("note: %s", note)


def _scene_help() -> str:
    from ..data import scene_names

    return f"scene TOML file, or the name of a shipped scene ({', '.join(scene_names())})"


def cmd_render(args) -> int:
    from ..liggghts.runner import LiggghtsEngine

    scene = _load_scene(args.scene, args)
    print(_describe(scene))
    _notes(scene)
    paths = LiggghtsEngine().write_input(scene, args.output)
    for role, p in paths.items():
        print(f"{role}: {p}")
    return 0


def cmd_run(args) -> int:
    from ..engines import requeue_stops

    with requeue_stops():  # SIGUSR1 before the solver starts: the attempt is recorded stopped (exit 3)
        return _run_scene(args)


def _run_scene(args) -> int:
    from ..runfolder import ANALYSIS_DIR, PARAVIEW_DIR, RunFolder
    from ..selection import select_model
    from ..workflow import check_accuracy, record_model_selection, run_scene

    scene = _load_scene(args.scene, args)
    if args.tolerance is not None and args.accuracy is not None:
        raise InputError("--accuracy", args.accuracy, "either --accuracy or --tolerance, not both")
    written = scene
    scene, evidence = select_model(scene, args.tolerance, args.accuracy, args.adequacy_fraction)
    warnings = check_accuracy(scene, args.allow_inaccurate)
    if args.dry_run:  # before anything is written: the plan only
        from ..dryrun import run_plan

        print(run_plan(written, scene, evidence, cpu_rates()))
        return 0
    for w in warnings:
        log.warning("%s (kept in run.json and the analysis summary)", w)
    if evidence is not None:
        RunFolder(args.output).check(scene)
        record_model_selection(Path(args.output), scene, evidence)
        how = f"accuracy {args.accuracy}" if args.accuracy else f"tolerance {args.tolerance}"
        log.info("model = auto (%s): %s", how, evidence.get("reason"))
    if not args.quiet:
        log.info("%s", _describe(scene))
        _notes(scene)
    record = run_scene(
        scene,
        args.output,
        timeout_s=args.timeout_s,
        progress=not args.quiet,
        analyze=not args.no_analysis,
        vtk=args.vtk,
    )
    inaccurate = "; inaccurate: see warnings in run.json" if record.get("warnings") else ""
    print(
        f"{record['status']}: {scene.name} in {args.output} "
        f"({record.get('particle_steps', 0):.3g} particle-steps, {record.get('wall_s', 0):.1f} s wall){inaccurate}"
    )
    s = record.get("analysis_summary")
    if s:
        theta = s.get("angle_of_repose_deg")
        detail = f"angle of repose {theta:.1f} deg, " if isinstance(theta, (int, float)) else ""
        print(
            f"analysis: {Path(args.output) / ANALYSIS_DIR} ({detail}regime: {s.get('regime')})"
            + (f"; {s['note']}" if s.get("note") else "")
        )
    pvd = Path(args.output) / PARAVIEW_DIR / "particles.pvd"
    if args.vtk and pvd.exists():
        print(f"paraview: {pvd.parent} (open particles.pvd and drum.pvd)")
    return 0


def cpu_rates() -> dict[str, float]:
    """Particle-steps per CPU second by shape: measured on the results store where there is one."""
    from .. import data
    from ..campaign.reproduce import RATE, calibrated_rates

    try:
        return calibrated_rates(data.paper_dir() / "results")
    except (DrumError, OSError):  # an installed wheel has no results store
        return dict(RATE)


def cmd_vtk(args) -> int:
    from ..paraview import write_run

    r = write_run(args.run_dir, output=args.output, every=args.every)
    t = r["times_s"]
    print(f"{r['frames']} frames, t = {t[0]:.4g} .. {t[-1]:.4g} s ({r['written']} written) in {r['output']}")
    for role in ("particles", "drum", "caps"):
        if role in r:
            print(f"{role}: {r[role]}")
    return 0


def add_parser(sub) -> None:
    """Add ``render``, ``run``, ``vtk`` to the subparsers ``sub``."""
    from ..engines import names

    r = sub.add_parser("render", help="write the LIGGGHTS deck and its files without running")
    r.add_argument("scene", help=_scene_help())
    r.add_argument("-o", "--output", required=True, help="run folder to write")
    r.set_defaults(func=cmd_render)

    r = sub.add_parser("run", help="run a scene (LIGGGHTS or the numpy engine) and analyse it")
    r.add_argument("scene", help=_scene_help())
    r.add_argument("-o", "--output", required=True, help="run folder (re-running resumes)")
    r.add_argument("--np", type=positive_int("--np"), default=None, help="MPI ranks for LIGGGHTS")
    r.add_argument("--engine", choices=names(), default=None, help="override engine.name")
    r.add_argument("--timeout-s", type=float, default=None, help="stop after this many seconds (resumable)")
    r.add_argument("--no-analysis", action="store_true", help="skip the analysis at the end")
    r.add_argument(
        "--tolerance",
        type=float,
        default=None,
        metavar="T",
        help="model = auto: run the cheapest variant whose error stayed within T x the error bars "
        "in the tradeoff study for this kind of scene (evidence in run.json)",
    )
    add_accuracy(r)
    add_allow_inaccurate(r)
    add_vtk(r, default=True)
    r.add_argument(
        "--dry-run",
        action="store_true",
        help="print the chosen model, its evidence, the predicted cost and the cost as written; run and write nothing",
    )
    r.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    r.set_defaults(func=cmd_run)

    r = sub.add_parser("vtk", help="ParaView series (.pvd of .vtp) of a run folder: particles and the turning drum")
    r.add_argument("run_dir", metavar="RUN_DIR", help="a run folder of either engine (text or binary dumps)")
    r.add_argument("-o", "--output", default=None, help="folder for the series (default: RUN_DIR/paraview)")
    r.add_argument("--every", type=positive_int("--every"), default=1, help="take every N-th frame (default 1)")
    r.set_defaults(func=cmd_vtk)
