"""Command line: argument parsing only; each subcommand calls one function.

Exit status: 0 success; 2 bad input or set-up (one line ``error: …`` on stderr, no traceback;
a scene whose timestep the evidence says is wrong too, unless ``--allow-inaccurate``);
1 a failed simulation (the run folder and the log tail on stderr); 3 a stopped one (``--timeout-s``
or SLURM's requeue signal SIGUSR1: ``stopped at step N of M; resume with: <command>``) or an
interrupted one (SIGTERM, SIGINT, SIGHUP: ``interrupted: …; run again to resume: <command>``).
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
from pathlib import Path

from .errors import DrumError, InputError, RequeueStop, RunFailure

log = logging.getLogger(__name__)


class _Parser(argparse.ArgumentParser):
    """argparse that reports bad arguments as one ``error:`` line with exit status 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"error: {message} (see {self.prog} --help)\n")


def version_text() -> str:
    """``--version``: this package's version and the LIGGGHTS binary a run would use (or why none)."""
    from . import __version__
    from .liggghts.launcher import version

    try:
        solver = version()
    except DrumError as exc:  # no binary: still a version answer, and the reason
        solver = f"LIGGGHTS: none ({exc})"
    return f"liggghts_drum {__version__}\n{solver}"


class _Version(argparse.Action):
    """Print :func:`version_text` and exit 0 (argparse's own action takes a fixed string)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(version_text())
        parser.exit()


def _positive_int(key: str):
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            v = None
        if v is None or v < 1:
            raise argparse.ArgumentTypeError(f"{key}: {text!r} — a positive integer")
        return v

    return parse


def _load_scene(path: str, args) -> Scene:  # noqa: F821
    from .data import resolve_scene, scene_names
    from .scene import apply_overrides, load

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
    from .scene import derive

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
    from .scene import interval_notes

    for note in interval_notes(scene):
        log.info("note: %s", note)


def cmd_render(args) -> int:
    from .deck.render import render

    scene = _load_scene(args.scene, args)
    print(_describe(scene))
    _notes(scene)
    paths = render(scene, args.output)
    for role, p in paths.items():
        print(f"{role}: {p}")
    return 0


def cmd_run(args) -> int:
    from .engines import requeue_stops

    with requeue_stops():  # SIGUSR1 before the solver starts: the attempt is recorded stopped (exit 3)
        return _run_scene(args)


def _run_scene(args) -> int:
    from .runfolder import RunFolder
    from .workflow import check_accuracy, record_model_selection, run_scene, select_model

    scene = _load_scene(args.scene, args)
    if args.tolerance is not None and args.accuracy is not None:
        raise InputError("--accuracy", args.accuracy, "either --accuracy or --tolerance, not both")
    written = scene
    scene, evidence = select_model(scene, args.tolerance, args.accuracy, args.adequacy_fraction)
    warnings = check_accuracy(scene, args.allow_inaccurate)
    if args.dry_run:  # before anything is written: the plan only
        print(_run_plan(written, scene, evidence))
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
            f"analysis: {Path(args.output) / 'analysis'} ({detail}regime: {s.get('regime')})"
            + (f"; {s['note']}" if s.get("note") else "")
        )
    pvd = Path(args.output) / "paraview" / "particles.pvd"
    if args.vtk and pvd.exists():
        print(f"paraview: {pvd.parent} (open particles.pvd and drum.pvd)")
    return 0


def _cpu_rates() -> dict[str, float]:
    """Particle-steps per CPU second by shape: measured on the results store where there is one."""
    from . import data
    from .campaign.reproduce import RATE, calibrated_rates

    try:
        return calibrated_rates(data.paper_dir() / "results")
    except (DrumError, OSError):  # an installed wheel has no results store
        return dict(RATE)


def _run_plan(written, chosen, evidence: dict | None) -> str:
    """``run --dry-run``: the model, its evidence and the predicted cost against the cost as written."""
    from .selection import AS_WRITTEN, family_study_cost, predicted_cost

    rate = _cpu_rates().get(written.particles.shape) or 5e6
    full = predicted_cost(written) / rate
    lines = [
        f"scene: {written.name} as written: ~{full / 3600:.3g} CPU h ({predicted_cost(written):.3g} particle-steps)"
    ]
    from .regime import plan_note

    lines.append(f"predicted regime: {plan_note(written)}")
    ev = evidence or {}
    name = ev.get("name") or ev.get("chosen") or (AS_WRITTEN if chosen.digest() == written.digest() else "?")
    if chosen.digest() == written.digest():
        lines.append(f"model: as written ({ev.get('why') or ev.get('reason') or 'no --accuracy or --tolerance'})")
    else:
        speed = ev.get("predicted_speedup") or (predicted_cost(written) / max(predicted_cost(chosen), 1.0))
        lines.append(f"model: {name}, ~{full / speed / 3600:.3g} CPU h (predicted {speed:.3g}x cheaper)")
        lines.append(f"evidence: {ev.get('evidence', 'family study')}: {ev.get('study', '?')}")
    for claim, d in (ev.get("adequacy") or {}).items():
        lines.append(f"  {claim}: {d.get('why')}")
    rejected = ev.get("rejected") or []
    other_size = [r for r in rejected if r.get("why") == "study drum size differs (D/d_p)"]
    for r in (r for r in rejected if r not in other_size):
        lines.append(f"  rejected: {r.get('model')} of {r.get('study')}: {r.get('why')}")
    if other_size:
        studies = sorted({str(r.get("study")) for r in other_size})
        lines.append(f"  not used: {len(other_size)} model(s) of {', '.join(studies)} (another drum size, D/d_p)")
    if ev.get("interpolated"):
        lines.append("  groups the prediction moves with: " + ", ".join(ev["interpolated"]))
    for near in ev.get("nearest") or []:
        lines.append(f"  nearest measured point: {near['point']} (distance {near['distance']:.2f})")
    for o in ev.get("outside") or []:
        lines.append(f"  outside the transfer study's range: {o}")
    if chosen.digest() == written.digest() and written.drum.end_caps == "flat" and not ev.get("family_evidence", True):
        c = family_study_cost(written)
        pays = c["pays_from_runs"]
        lines.append(
            f"suggest: a family study of this scene, ~{c['study_particle_steps'] / rate / 3600:.3g} CPU h "
            f"(as written + the reduced model at two seeds): python -m liggghts_drum tradeoff SCENE --design "
            f"family --publish DIR, then --studies DIR; "
            + (
                f"it pays from {pays} runs of this kind (its as-written run is a result too)"
                if pays
                else "it never pays"
            )
        )
    return "\n".join(lines)


def cmd_vtk(args) -> int:
    from .paraview import write_run

    r = write_run(args.run_dir, output=args.output, every=args.every)
    t = r["times_s"]
    print(f"{r['frames']} frames, t = {t[0]:.4g} .. {t[-1]:.4g} s ({r['written']} written) in {r['output']}")
    for role in ("particles", "drum", "caps"):
        if role in r:
            print(f"{role}: {r[role]}")
    return 0


def _paraview_tree(folder, vtk: bool) -> None:
    """``--vtk`` of sweep and reproduce: the ParaView series of every finished run in ``folder``."""
    if vtk:
        from .paraview import describe, write_tree

        for r in write_tree(folder):
            print(describe(r))


def cmd_analyze(args) -> int:
    from .analysis import cli_analyze

    summary = cli_analyze(args)
    # dumps without a run folder: the package version is all that is known of what made the summary
    from . import __version__
    from .io import write_json

    summary = {**summary, "liggghts_drum_version": __version__}
    write_json(Path(args.output) / "summary.json", summary)
    screen = summary.get("dump_screen") or {}
    # what was left out is said here too, not only in the log and summary.json
    skipped = [
        f"{n} {what}"
        for n, what in (
            (screen.get("n_files_without_frames"), "file(s) without a frame"),
            (screen.get("n_zero_atom_frames"), "zero-atom frame(s)"),
        )
        if n
    ]
    print(
        f"wrote {args.output}: angle of repose {summary.get('angle_of_repose_deg')}, regime {summary.get('regime')}"
        + (f"; skipped {', '.join(skipped)}" if skipped else "")
    )
    return 0


def cmd_convert(args) -> int:
    from .convert import cli_convert

    r = cli_convert(args)
    print(f"converted {r['files']} file(s), {r['frames']} frames: {r['bytes_in']:,} -> {r['bytes_out']:,} bytes")
    return 0


def _studies_on_demand(args) -> int:
    """``sweep --accuracy``: the family studies that would give the as-written points evidence (issue 21 § 3).

    Each is listed with its break-even; one that pays runs first (resumable, as any study) and is
    published into the first ``--studies`` folder (default ``WORKSPACE/studies``), which the sweep's
    own model selection then reads. With ``--dry-run`` or the SLURM launcher nothing runs. Returns 0,
    or a study's non-zero exit status (the sweep then does not start; run it again to resume).
    """
    from .scene import dumps_toml
    from .selection import STUDIES_ENV, plan_studies
    from .sweep import DEMO, load_sweep, with_model_selection

    sweep = load_sweep(args.sweep or DEMO, workspace=args.workspace)
    chosen, evidence = with_model_selection(sweep, None, args.accuracy, args.adequacy_fraction)
    models = [evidence.get(c.digest) for c in chosen.points]
    plans = plan_studies([p.scene for p in sweep.points], models)
    rates = _cpu_rates()
    folder = Path(args.studies[0]) if args.studies else Path(sweep.workspace) / "studies"
    todo = []
    for pl in plans:
        rate = rates.get(pl.scene.particles.shape) or 5e6
        dest = folder / f"{pl.scene.name}_family"
        done = (dest / "tradeoff.json").exists()
        first = "would run first (--dry-run)" if args.dry_run else "runs first"
        verdict = "published" if done else first if pl.pays else "not worth it (the points run as written)"
        print(
            f"study on demand: {pl.scene.name} ({', '.join(_kind_text(pl.scene))}) for "
            f"{len(pl.points)} point(s): as written ~{pl.as_written / rate / 3600:.3g} CPU h, with the study "
            f"~{pl.with_study / rate / 3600:.3g} CPU h: {verdict}"
        )
        if pl.pays and not done:
            todo.append((pl, dest))
    if args.dry_run or args.launcher != "local" or not todo:
        if todo and args.launcher != "local":
            log.info("study on demand: run the studies above first (tradeoff SCENE --design family --publish DIR)")
        return 0
    from .tradeoff import command as tradeoff

    work = Path(sweep.workspace) / "studies_work"
    work.mkdir(parents=True, exist_ok=True)
    for pl, dest in todo:
        scene_path = work / f"{pl.scene.name}.toml"
        scene_path.write_text(dumps_toml(pl.scene))
        log.info(
            "study on demand: %s first (%d points would run reduced if it is adequate)", pl.scene.name, len(pl.points)
        )
        code = tradeoff(
            str(scene_path),
            output=str(work / pl.scene.name),
            design="family",
            jobs=args.jobs or 1,
            publish_to=str(dest),
            quiet=args.quiet,
        )
        if code != 0:
            log.error("study on demand: %s ended with status %d; run the sweep again to resume it", pl.scene.name, code)
            return code
    os.environ[STUDIES_ENV] = os.pathsep.join(
        [str(folder.resolve()), *os.environ.get(STUDIES_ENV, "").split(os.pathsep)]
    ).rstrip(os.pathsep)
    return 0


def _kind_text(scene) -> list[str]:
    from .selection import scene_kind

    return [f"{k} {v}" for k, v in scene_kind(scene).items()]


def cmd_sweep(args) -> int:
    from .sweep import command

    if args.accuracy and not (args.point or args.collect):
        first = _studies_on_demand(args)
        if first:
            return first
    status = command(
        args.sweep,
        workspace=args.workspace,
        jobs=args.jobs,
        np=args.np,
        oversubscribe=args.oversubscribe,
        launcher=args.launcher,
        timeout_s=args.timeout_s,
        retry_failed=args.retry_failed,
        dry_run=args.dry_run,
        quiet=args.quiet,
        point=args.point,
        collect_dir=args.collect,
        slurm_time=args.slurm_time,
        slurm_partition=args.slurm_partition,
        slurm_account=args.slurm_account,
        mpi=args.mpi,
        slurm_setup=args.slurm_setup,
        requeue=args.requeue,
        requeue_lead_s=args.requeue_lead_s,
        sbatch=args.sbatch,
        tolerance=args.tolerance,
        accuracy=args.accuracy,
        fraction=args.adequacy_fraction,
        allow_inaccurate=args.allow_inaccurate,
        vtk=args.vtk,
    )
    return status


def cmd_check(args) -> int:
    from .campaign.store import store_results
    from .check import command

    return command(args.results, values=args.values, paper=args.paper, show=args.show, published=store_results)


def cmd_crosscheck(args) -> int:
    from .crosscheck import command

    return command(args.output, quick=args.quick, levels=args.level)


def cmd_tradeoff(args) -> int:
    from .tradeoff import command

    return command(
        args.scene,
        output=args.output,
        quick=args.quick,
        timeout_s=args.timeout_s,
        budget_cpu_s=args.budget_cpu_s,
        retry_failed=args.retry_failed,
        dry_run=args.dry_run,
        quiet=args.quiet,
        design=args.design,
        jobs=args.jobs,
        adopt_runs=tuple(args.adopt),
        publish_to=args.publish,
    )


def cmd_transfer(args) -> int:
    from .tradeoff.transfer import command

    return command(run_points=args.run, jobs=args.jobs, names=args.names, output=args.output)


def cmd_reproduce(args) -> int:
    from .campaign.reproduce import command

    status = command(
        args.paper_dir,
        output=args.output,
        store=args.store,
        full=args.full,
        fraction=args.adequacy_fraction,
        jobs=args.jobs,
        np=args.np,
        budget_cpu_h=args.budget_cpu_h,
        timeout_s=args.timeout_s,
        retry_failed=args.retry_failed,
        dry_run=args.dry_run,
        report_only=args.report_only,
        report_dir=args.report_dir,
        quiet=args.quiet,
        launcher=args.launcher,
        slurm=_slurm_options(args),
        adopt_runs=tuple(args.adopt),
        only=tuple(args.point),
    )
    if not (args.dry_run or args.report_only):
        _paraview_tree(args.output, args.vtk)
    return status


def cmd_slipmap(args) -> int:
    from .slipmap import command

    if args.criterion:
        from .slipmap.criterion import command as criterion

        return criterion(args.sources, output=args.output)
    if args.predict:
        from .slipmap.predict import command as predict

        return predict(args.predict)
    return command(
        args.sweep,
        output=args.output,
        quick=args.quick,
        jobs=args.jobs,
        accuracy=args.accuracy,
        fraction=args.adequacy_fraction,
        dry_run=args.dry_run,
        timeout_s=args.timeout_s,
        retry_failed=args.retry_failed,
        quiet=args.quiet,
        allow_inaccurate=args.allow_inaccurate,
        store=args.store,
        no_store=args.no_store,
        publish_only=args.publish_only,
        reanalyse=args.reanalyse,
    )


def _fraction(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not 0 < v <= 1:
        raise argparse.ArgumentTypeError(f"--adequacy-fraction: {text} — a fraction in (0, 1]")
    return v


def _add_studies(r: argparse.ArgumentParser) -> None:
    r.add_argument(
        "--studies",
        action="append",
        default=[],
        metavar="DIR",
        help="also use the tradeoff studies below DIR as evidence (every tradeoff.json; repeatable; "
        "also the environment variable LIGGGHTS_DRUM_STUDIES, os.pathsep-separated)",
    )


def _use_studies(args) -> None:
    """``--studies``: checked now (one-line error, exit 2), then handed on the way the variable is,
    so every process of the command (sweep workers, SLURM tasks) sees the same evidence."""
    from .selection import STUDIES_ENV, load_study, user_study_files

    dirs = [str(Path(d).resolve()) for d in getattr(args, "studies", None) or []]
    if not dirs:
        return
    for f in user_study_files(dirs):
        load_study(f)
    old = [p for p in os.environ.get(STUDIES_ENV, "").split(os.pathsep) if p]
    os.environ[STUDIES_ENV] = os.pathsep.join(dirs + old)


def _add_accuracy(r: argparse.ArgumentParser) -> None:
    """``--accuracy`` and ``--adequacy-fraction``: model = auto in physical units (run and sweep)."""
    _add_studies(r)
    r.add_argument(
        "--accuracy",
        default=None,
        metavar="Q=A,...",
        help="model = auto in physical units: the cheapest studied model whose measured |bias| + error "
        "is within a fraction of each, e.g. tvp=0.02,theta_deg=0.5,wall=0.01 (TVP as a fraction of "
        "omega R; keys tvp, theta_deg, wall, spin, fill)",
    )
    r.add_argument(
        "--adequacy-fraction",
        type=_fraction,
        default=None,
        metavar="F",
        help="with --accuracy: the fraction of each accuracy the bias bound may use (default 1/3)",
    )


def _int_or_text(text: str) -> int | str:
    """An integer option's value, or the text as given when it is none (its checker then refuses it)."""
    try:
        return int(text)
    except ValueError:
        return text


def _add_slurm(r: argparse.ArgumentParser) -> None:
    """The ``--launcher slurm`` options of sweep and reproduce (checked by ``sweep.slurm.write_slurm``)."""
    from .sweep.slurm import MPI_CHOICES

    r.add_argument("--slurm-time", default="24:00:00", help="sbatch --time of each point (default 24:00:00)")
    r.add_argument("--slurm-partition", default=None, help="sbatch --partition")
    r.add_argument("--slurm-account", default=None, help="sbatch --account")
    r.add_argument(
        "--mpi", choices=list(MPI_CHOICES), default="mpirun", help="how a multi-rank point starts LIGGGHTS in the job"
    )
    r.add_argument(
        "--slurm-setup", default=None, metavar="FILE", help="shell lines (module load ...) run before each point"
    )
    r.add_argument(
        "--requeue",
        action="store_true",
        help="SIGUSR1 --requeue-lead-s before --slurm-time stops the point (restart written) and requeues its task",
    )
    r.add_argument(
        "--requeue-lead-s",
        type=_int_or_text,
        default=None,
        metavar="S",
        help="with --requeue: seconds before --slurm-time SLURM sends SIGUSR1 (default 300; more than the 30 s "
        "LIGGGHTS gets to write its restart, less than --slurm-time)",
    )
    r.add_argument(
        "--sbatch",
        action="append",
        default=[],
        metavar="OPTION",
        help="extra '#SBATCH OPTION' line (repeatable), e.g. --sbatch=--mem=4G",
    )


def _slurm_options(args) -> dict:
    """:func:`_add_slurm`'s options as :func:`liggghts_drum.sweep.slurm.write_slurm`'s keywords."""
    return {
        "time_limit": args.slurm_time,
        "partition": args.slurm_partition,
        "account": args.slurm_account,
        "extra": tuple(args.sbatch),
        "mpi": args.mpi,
        "setup": args.slurm_setup,
        "requeue": args.requeue,
        "requeue_lead_s": args.requeue_lead_s,
    }


def _add_vtk(r: argparse.ArgumentParser, default: bool) -> None:
    """``--vtk/--no-vtk``: ParaView series of the run(s) (liggghts_drum/paraview.py)."""
    r.add_argument(
        "--vtk",
        action=argparse.BooleanOptionalAction,
        default=default,
        help="write the ParaView series (particles.pvd, drum.pvd) of each finished run into its "
        f"paraview/ folder (default: {'on' if default else 'off'})",
    )


def _add_allow_inaccurate(r: argparse.ArgumentParser) -> None:
    """``--allow-inaccurate`` (run and sweep): run a scene the evidence says is wrong, with a warning."""
    r.add_argument(
        "--allow-inaccurate",
        action="store_true",
        help="run a scene whose dt/t_col is where the project's stability and tradeoff studies found the "
        "result wrong (refused otherwise, liggghts_drum/guards.py); run.json and the analysis summary "
        "then carry the warning",
    )


def _scene_help() -> str:
    from .data import scene_names

    return f"scene TOML file, or the name of a shipped scene ({', '.join(scene_names())})"


def build_parser() -> argparse.ArgumentParser:
    from .engines import names

    p = _Parser(prog="python -m liggghts_drum", description=__doc__.splitlines()[0])
    p.add_argument("--version", action=_Version, help="this package's version and the LIGGGHTS version found")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("render", help="write the LIGGGHTS deck and its files without running")
    r.add_argument("scene", help=_scene_help())
    r.add_argument("-o", "--output", required=True, help="run folder to write")
    r.set_defaults(func=cmd_render)

    r = sub.add_parser("run", help="run a scene (LIGGGHTS or the numpy engine) and analyse it")
    r.add_argument("scene", help=_scene_help())
    r.add_argument("-o", "--output", required=True, help="run folder (re-running resumes)")
    r.add_argument("--np", type=_positive_int("--np"), default=None, help="MPI ranks for LIGGGHTS")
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
    _add_accuracy(r)
    _add_allow_inaccurate(r)
    _add_vtk(r, default=True)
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
    r.add_argument("--every", type=_positive_int("--every"), default=1, help="take every N-th frame (default 1)")
    r.set_defaults(func=cmd_vtk)

    r = sub.add_parser("analyze", help="TVP, spin, angle of repose, fits and wall slip from dump files")
    from .analysis import add_analyze_arguments

    add_analyze_arguments(r)
    r.set_defaults(func=cmd_analyze)

    r = sub.add_parser(
        "convert-dumps", help="rewrite dumps as compressed binary (small, fast to analyse), LIGGGHTS binary or text"
    )
    from .convert import add_convert_arguments

    add_convert_arguments(r)
    r.set_defaults(func=cmd_convert)

    r = sub.add_parser("sweep", help="run a sweep of scenes (default: the demo sweep) and collect its results")
    r.add_argument("sweep", nargs="?", default=None, help="sweep TOML file (default: reference/third2010/demo.toml)")
    r.add_argument(
        "-w",
        "-o",
        "--workspace",
        "--output",
        dest="workspace",
        default=None,
        help="workspace folder (default: the sweep file's, else runs/<name>)",
    )
    r.add_argument(
        "-j", "--jobs", type=_positive_int("--jobs"), default=None, help="points at a time (default: cores // np)"
    )
    r.add_argument("--np", type=_positive_int("--np"), default=None, help="MPI ranks per LIGGGHTS sphere point")
    r.add_argument("--oversubscribe", action="store_true", help="allow jobs x np above the core count")
    r.add_argument(
        "--launcher",
        choices=["local", "slurm"],
        default="local",
        help="run here (default) or write an sbatch job array and collect step",
    )
    r.add_argument("--timeout-s", type=float, default=None, help="per-point time limit (the point resumes later)")
    r.add_argument("--retry-failed", action="store_true", help="run failed points again")
    r.add_argument("--dry-run", action="store_true", help="list the points and their status, run nothing")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    r.add_argument(
        "--tolerance", type=float, default=None, metavar="T", help="model = auto for every point (see run --tolerance)"
    )
    _add_accuracy(r)
    _add_allow_inaccurate(r)
    _add_vtk(r, default=False)
    r.add_argument(
        "--point", default=None, metavar="DIR", help="run one point folder (what pool workers and SLURM tasks run)"
    )
    r.add_argument("--collect", default=None, metavar="WS", help="write summary.csv and figures of a workspace")
    _add_slurm(r)
    r.set_defaults(func=cmd_sweep)

    r = sub.add_parser("check", help="compare results with the paper's numbers (reference/third2010/values.toml)")
    r.add_argument(
        "results", nargs="?", default="runs", help="a sweep workspace or a folder of run folders (default: runs)"
    )
    r.add_argument("--values", default=None, help="claims file (default: reference/third2010/values.toml)")
    r.add_argument(
        "--paper", default=None, help="sweep file naming the claims' scenes (default: reference/third2010/paper.toml)"
    )
    r.add_argument(
        "--show",
        choices=["all", "run", "fail"],
        default="all",
        help="rows to print: all (default), only the checked ones, only failures",
    )
    r.set_defaults(func=cmd_check)

    r = sub.add_parser("crosscheck", help="cross-validate LIGGGHTS, the numpy engine and closed forms")
    r.add_argument("-o", "--output", default="crosscheck", help="folder for crosscheck.json and figures")
    r.add_argument("--quick", action="store_true", help="the small CI set (a few minutes)")
    r.add_argument(
        "--level",
        type=int,
        action="append",
        choices=[1, 2, 3, 4],
        default=None,
        help="run only this level (repeatable; 4 = stability)",
    )
    r.set_defaults(func=cmd_crosscheck)

    r = sub.add_parser(
        "tradeoff", help="speed against accuracy: each knob's cost and error against a converged reference (resumable)"
    )
    r.add_argument("scene", nargs="?", default=None, help="scene TOML (default: the base case)")
    r.add_argument("-o", "--output", default=None, help="study folder (default: runs/tradeoff_<name>[_quick])")
    r.add_argument("--quick", action="store_true", help="the quick subset of knobs (docs/tradeoff.md)")
    r.add_argument(
        "--design",
        choices=["quick", "base", "slip", "family", "transfer", "full"],
        default=None,
        help="preset of knobs (default: quick with --quick, else full; base: the 100 mm base case "
        "sized for one session; slip: the same for the f = 26 %% slipping case; family: the "
        "campaign's reduced model against the scene as written, at two seeds; transfer: family plus "
        "dt = t_col/10 alone, a point of the transfer study)",
    )
    r.add_argument(
        "-j",
        "--jobs",
        type=_positive_int("--jobs"),
        default=1,
        help="variants run at once (reference first, then cheapest first)",
    )
    r.add_argument(
        "--adopt",
        action="append",
        default=[],
        metavar="RUN_DIR",
        help="a finished run of one of the study's scenes to take as its point (hard-linked)",
    )
    r.add_argument("--budget-cpu-s", type=float, default=None, help="start no variant after this many CPU s")
    r.add_argument("--timeout-s", type=float, default=None, help="per-variant time limit (it resumes later)")
    r.add_argument("--retry-failed", action="store_true", help="run failed variants again")
    r.add_argument("--dry-run", action="store_true", help="list the variants and their status, run nothing")
    r.add_argument(
        "--publish",
        default=None,
        metavar="DIR",
        help="when every variant is done, copy the study (table, charts, tradeoff.json, each variant's "
        "analysis) to DIR, e.g. docs/tradeoff/<family>",
    )
    r.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    r.set_defaults(func=cmd_tradeoff)

    r = sub.add_parser(
        "transfer",
        help="the transfer study: the reduced model against the scene as written over drums of other "
        "groups; fit and validate the bias model (docs/tradeoff.md § Evidence that transfers)",
    )
    r.add_argument("--run", action="store_true", help="study every point not yet published first (resumable)")
    r.add_argument("--names", default=None, metavar="A,B", help="only these points (reference/transfer/points.toml)")
    r.add_argument("-j", "--jobs", type=_positive_int("--jobs"), default=1, help="variants of a point run at once")
    r.add_argument(
        "-o", "--output", default=None, help="report folder (default: docs/tradeoff/transfer: model.json, transfer.md)"
    )
    r.set_defaults(func=cmd_transfer)

    r = sub.add_parser(
        "reproduce",
        help="run every simulation of a paper with adequate models, keep the results, "
        "decide every claim and write the report (resumable)",
    )
    r.add_argument(
        "paper_dir",
        nargs="?",
        default=None,
        help="paper folder with paper.toml, values.toml, results/ (default: reference/third2010)",
    )
    r.add_argument("-o", "--output", default="runs/third2010", help="campaign workspace (default: runs/third2010)")
    r.add_argument("--store", default=None, help="results store (default: PAPER_DIR/results; commit it)")
    r.add_argument("--full", action="store_true", help="run every point exactly as written")
    r.add_argument(
        "--adequacy-fraction",
        type=_fraction,
        default=1 / 3,
        metavar="F",
        help="a reduced model is adequate for a claim when its measured |bias| + error <= F x the "
        "claim's tolerance (default 1/3)",
    )
    r.add_argument("-j", "--jobs", type=_positive_int("--jobs"), default=None, help="points at a time")
    r.add_argument("--np", type=_positive_int("--np"), default=None, help="MPI ranks per LIGGGHTS sphere point")
    r.add_argument("--budget-cpu-h", type=float, default=None, help="start no point past this predicted CPU time")
    r.add_argument("--timeout-s", type=float, default=None, help="per-point time limit (it resumes later)")
    r.add_argument("--retry-failed", action="store_true", help="run failed points again")
    r.add_argument("--launcher", choices=["local", "slurm"], default="local", help="run here or write sbatch files")
    _add_slurm(r)
    r.add_argument("--dry-run", action="store_true", help="print the plan (model and cost per point), run nothing")
    r.add_argument("--report-only", action="store_true", help="decide the claims and write the report from the store")
    r.add_argument("--report-dir", default=None, help="also write the report here (the committed copy: docs/third2010)")
    r.add_argument(
        "--adopt",
        action="append",
        default=[],
        metavar="RUN_DIR",
        help="publish a finished run made elsewhere (e.g. a family study's reference) as its point",
    )
    r.add_argument(
        "--point",
        action="append",
        default=[],
        metavar="NAME",
        help="run only this point of the plan (repeatable; the report covers the whole store)",
    )
    _add_vtk(r, default=False)
    _add_studies(r)
    r.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    r.set_defaults(func=cmd_reproduce)

    r = sub.add_parser(
        "slipmap", help="the slip map: wall-layer regime and wall mechanics over fill, mu, Froude number, shape"
    )
    r.add_argument("sweep", nargs="?", default=None, help="map sweep file (default: reference/slipmap/full.toml)")
    r.add_argument("-o", "--output", default=None, help="map folder = its sweep workspace (default: the file's)")
    r.add_argument("--quick", action="store_true", help="the quick map (reference/slipmap/quick.toml: small drum)")
    r.add_argument("-j", "--jobs", type=_positive_int("--jobs"), default=None, help="points at a time")
    _add_accuracy(r)
    r.add_argument("--dry-run", action="store_true", help="print the plan (model, why, predicted CPU h), run nothing")
    r.add_argument("--timeout-s", type=float, default=None, help="per-point time limit (it resumes later)")
    r.add_argument("--retry-failed", action="store_true", help="run failed points again")
    _add_allow_inaccurate(r)
    r.add_argument(
        "--store",
        default=None,
        metavar="DIR",
        help="results store: each finished point's analysis, published as it finishes; a point published "
        "with the planned scene and model is done (default: reference/slipmap/results for the full map, "
        "none for other maps)",
    )
    r.add_argument("--no-store", action="store_true", help="keep the results in the workspace only")
    r.add_argument(
        "--publish-only",
        action="store_true",
        help="publish the finished points of the workspace -o into the store and re-render the map; runs nothing",
    )
    r.add_argument(
        "--reanalyse",
        action="store_true",
        help="with --publish-only: analyse the finished points again with this code (their dumps must be "
        "there) and publish them again, replacing their store entries",
    )
    r.add_argument(
        "--criterion",
        action="store_true",
        help="fit the transition criteria on the training points, test them on held-out points (-o DIR: "
        "criterion.csv, criterion.md, criterion.png, and the prediction from inputs: prediction.md, "
        "prediction.json); runs nothing",
    )
    r.add_argument(
        "--predict",
        metavar="SCENE",
        default=None,
        help="print the predicted regime of a scene file (no slip / wall-layer slip / bulk slide) from its "
        "inputs alone, with its probability and margin; flagged when outside the mapped range; runs nothing",
    )
    r.add_argument(
        "--from",
        dest="sources",
        action="append",
        default=None,
        metavar="DIR",
        help="--criterion's points: a results store or sweep workspace, repeatable (default: the committed "
        "stores and runs/slipmap)",
    )
    r.add_argument("-q", "--quiet", action="store_true", help="no progress line")
    r.set_defaults(func=cmd_slipmap)
    return p


def _file_system_error(exc: BaseException) -> int | None:
    """The one handler of file-system errors: one line ``error: <path>: <reason>``, no traceback.

    Exit status 2 when it came before any work (a read-only or missing folder, ``-o`` under a
    file, a symlink loop), 1 when it stopped a run: the run's layer recorded the attempt
    (never ``running``) and put its folder on the error (``exc.run_dir``), which is named here as
    resumable. Returns None for anything that is not a file-system error.
    """
    from .errors import as_os_error, os_error_text

    err = as_os_error(exc)
    if err is None:
        return None
    run_dir = getattr(exc, "run_dir", None)
    if run_dir is None:
        log.error("error: %s", os_error_text(err))
        return 2
    log.error("error: %s (run folder %s left resumable: run the same command again)", os_error_text(err), run_dir)
    return 1


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    from .analysis import join_signed_values
    from .console import configure

    configure()  # progress and warnings on stderr; stdout keeps what a command produces
    parser = build_parser()
    # "--gravity -y" would otherwise be read as an option named -y.
    args = parser.parse_args(join_signed_values(sys.argv[1:] if argv is None else list(argv)))
    # SIGTERM and SIGHUP outside a simulation (the analysis, a ParaView export, a plan) are an
    # interruption like Ctrl-C: the message and the resume line, not a silent exit 143. A simulation
    # installs its own handlers (it records the run interrupted) and puts these back.
    previous = {s: signal.signal(s, _interrupt) for s in (signal.SIGTERM, signal.SIGHUP)} if _main_thread() else {}
    try:
        # Budgets and time limits, of every command: refused before any work (NaN fails too).
        for dest, unit in (("budget_cpu_h", "CPU hours"), ("budget_cpu_s", "CPU seconds"), ("timeout_s", "seconds")):
            limit = getattr(args, dest, None)
            if limit is not None and not 0 < limit < float("inf"):
                raise InputError("--" + dest.replace("_", "-"), limit, f"a positive finite number of {unit}")
        _use_studies(args)
        return args.func(args)
    except RunFailure as exc:
        log.error("%s", exc.details())
        return exc.exit_status
    except DrumError as exc:
        log.error("%s", exc.one_line())
        return exc.exit_status
    except BrokenPipeError:
        # Output piped into e.g. `head`, which closed early: not an error of ours.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (OSError, RuntimeError) as exc:  # RuntimeError: pathlib's symlink loop (Python < 3.13)
        status = _file_system_error(exc)
        if status is None:
            raise
        return status
    except RequeueStop:  # the requeue signal outside a simulation (before it, or in the analysis)
        from .engines import REQUEUE_REASON
        from .runfolder import this_command

        log.error("stopped outside the simulation; resume with: %s (%s)", this_command(), REQUEUE_REASON)
        return 3
    except KeyboardInterrupt:
        log.error("error: interrupted; run the same command again to resume")
        return 130
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _interrupt(signum, frame):
    raise KeyboardInterrupt(signal.Signals(signum).name)


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
