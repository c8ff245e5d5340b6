"""``sweep``: a sweep of scenes, its points (``--point``, what workers run) and its collect step.

``sweep --accuracy``'s studies on demand (:func:`_studies_on_demand`) stay here: they run a
tradeoff study (a sibling of the sweep layer, which the sweep layer must not import) and price it
at the campaign's measured rates (the top floor), so the sweep layer cannot hold them.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

from .options import (
    AccuracyOptions,
    PoolOptions,
    SlurmOptions,
    add_accuracy,
    add_allow_inaccurate,
    add_slurm,
    add_vtk,
    positive_int,
)
from .run import cpu_rates

log = logging.getLogger(__name__)


def _studies_on_demand(args) -> int:
    """``sweep --accuracy``: the family studies that would give the as-written points evidence.

    Each is listed with its break-even; one that pays runs first (resumable, as any study) and is
    published into the first ``--studies`` folder (default ``WORKSPACE/studies``), which the sweep's
    own model selection then reads. With ``--dry-run`` or the SLURM launcher nothing runs. Returns 0,
    or a study's non-zero exit status (the sweep then does not start; run it again to resume).
    """
    from ..scene import dumps_toml
    from ..selection import STUDIES_ENV, plan_studies
    from ..sweep import DEMO, load_sweep, with_model_selection

    sweep = load_sweep(args.sweep or DEMO, workspace=args.workspace)
    chosen, evidence = with_model_selection(sweep, None, args.accuracy, args.adequacy_fraction)
    models = [evidence.get(c.digest) for c in chosen.points]
    plans = plan_studies([p.scene for p in sweep.points], models)
    rates = cpu_rates()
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
    from ..tradeoff import command as tradeoff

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
    from ..selection import scene_kind

    return [f"{k} {v}" for k, v in scene_kind(scene).items()]


def cmd_sweep(args) -> int:
    from ..sweep import command

    if args.accuracy and not (args.point or args.collect):
        first = _studies_on_demand(args)
        if first:
            return first
    status = command(
        args.sweep,
        workspace=args.workspace,
        np=args.np,
        oversubscribe=args.oversubscribe,
        launcher=args.launcher,
        point=args.point,
        collect_dir=args.collect,
        slurm=SlurmOptions.from_args(args).keywords(),
        tolerance=args.tolerance,
        vtk=args.vtk,
        **PoolOptions.from_args(args).keywords(),
        **AccuracyOptions.from_args(args).keywords(),
    )
    return status


def add_parser(sub) -> None:
    """Add ``sweep`` to the subparsers ``sub``."""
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
        "-j", "--jobs", type=positive_int("--jobs"), default=None, help="points at a time (default: cores // np)"
    )
    r.add_argument("--np", type=positive_int("--np"), default=None, help="MPI ranks per LIGGGHTS sphere point")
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
    add_accuracy(r)
    add_allow_inaccurate(r)
    add_vtk(r, default=False)
    r.add_argument(
        "--point", default=None, metavar="DIR", help="run one point folder (what pool workers and SLURM tasks run)"
    )
    r.add_argument("--collect", default=None, metavar="WS", help="write summary.csv and figures of a workspace")
    add_slurm(r)
    r.set_defaults(func=cmd_sweep)
