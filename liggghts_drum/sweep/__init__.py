"""Parameter sweeps over drum scenes: ``python -m liggghts_drum sweep [SWEEP.toml]``.

Modules: :mod:`.spec` (sweep files → state points), :mod:`.workspace` (one folder per point, locks,
index), :mod:`.execute` (one point; the local pool), :mod:`.slurm` (job array + collect),
:mod:`.results` (``summary.csv``, figures). See docs/sweep.md.
"""

from __future__ import annotations

import dataclasses
import logging
import shlex
from collections.abc import Mapping, Sequence

from .. import data
from ..engines import engine_for
from ..errors import InputError
from ..io import write_json
from ..selection import select_model
from ..workflow import MODEL_SELECTION, check_accuracy
from .execute import cores_available, plan_jobs, run_point, run_pool
from .results import collect
from .spec import Point, Series, Sweep, load_sweep, parse_sweep
from .workspace import Workspace

log = logging.getLogger(__name__)

__all__ = [
    "DEMO",
    "PAPER",
    "Point",
    "Series",
    "Sweep",
    "Workspace",
    "collect",
    "command",
    "load_sweep",
    "parse_sweep",
    "run_point",
    "run_sweep",
    "with_model_selection",
    "with_np",
]

DEMO = data.demo_sweep()
PAPER = data.paper_sweep()


def with_np(sweep: Sweep, np: int) -> Sweep:
    """Every point that can run on MPI ranks on ``np`` of them (LIGGGHTS spheres; clumps and numpy stay on 1)."""
    points = []
    for p in sweep.points:
        if engine_for(p.scene).parallel(p.scene) and p.scene.engine.np != np:
            p = dataclasses.replace(p, scene=p.scene.on_ranks(np), params={**p.params, "engine.np": np})
        points.append(p)
    return dataclasses.replace(sweep, points=tuple(points))


def with_model_selection(
    sweep: Sweep,
    tolerance: float | None,
    accuracy: str | None = None,
    fraction: float | None = None,
    studies: Sequence[dict] | None = None,
) -> tuple[Sweep, dict[str, dict]]:
    """Every point's scene replaced by its ``model = auto`` choice; evidence by chosen digest.

    ``studies``: the evidence (default: the shipped studies, :func:`~liggghts_drum.selection.default_studies`).
    """
    points, evidence = [], {}
    for p in sweep.points:
        scene, ev = select_model(p.scene, tolerance, accuracy, fraction, studies)
        p = dataclasses.replace(p, scene=scene)
        evidence[p.digest] = ev
        points.append(p)
    return dataclasses.replace(sweep, points=tuple(points)), evidence


def run_sweep(
    sweep: Sweep,
    *,
    jobs: int | None = None,
    oversubscribe: bool = False,
    timeout_s: float | None = None,
    retry_failed: bool = False,
    progress: bool = True,
    cores: int | None = None,
    command=None,
) -> dict:
    """Run every point of ``sweep`` in its workspace with a local pool, then collect the results."""
    cores = cores or cores_available()
    ranks = [engine_for(p.scene).ranks(p.scene) for p in sweep.points]
    jobs = plan_jobs(jobs, max(ranks), oversubscribe=oversubscribe, cores=cores, min_np=min(ranks))
    ws = Workspace(sweep.workspace)
    ws.prepare(sweep)
    kwargs = {"command": command} if command is not None else {}
    try:
        outcome = run_pool(
            ws,
            [p.digest for p in sweep.points],
            jobs=jobs,
            cores=cores if not oversubscribe else 10**6,
            timeout_s=timeout_s,
            retry_failed=retry_failed,
            progress=progress,
            name=sweep.name,
            **kwargs,
        )
    finally:
        ws.update_index()
    result = collect(ws)
    result["outcome"] = outcome
    result["jobs"] = jobs
    return result


def _print_points(sweep: Sweep, ws: Workspace) -> None:
    from ..regime import plan_note

    for p in sweep.points:
        st, why = ws.status(p.digest) if ws.point_dir(p.digest).exists() else ("pending", "")
        params = ", ".join(f"{k}={v}" for k, v in p.params.items() if k != "name")
        print(f"{p.digest}  {st:<11} {p.scene.name:<28} {params}{('  (' + why + ')') if why else ''}")
        print(f"{'':14}predicted regime: {plan_note(p.scene)}")


def command(
    sweep_file: str | None = None,
    *,
    workspace: str | None = None,
    jobs: int | None = None,
    np: int | None = None,
    oversubscribe: bool = False,
    launcher: str = "local",
    timeout_s: float | None = None,
    retry_failed: bool = False,
    dry_run: bool = False,
    quiet: bool = False,
    point: str | None = None,
    collect_dir: str | None = None,
    slurm: Mapping | None = None,
    tolerance: float | None = None,
    accuracy: str | None = None,
    fraction: float | None = None,
    allow_inaccurate: bool = False,
    vtk: bool = False,
) -> int:
    """What ``python -m liggghts_drum sweep`` does; returns the exit status.

    ``slurm``: with ``launcher="slurm"``, keywords of :func:`liggghts_drum.sweep.slurm.write_slurm`
    (``time_limit``, ``partition``, ``mpi``, ``requeue``, ...), which checks them.

    With ``vtk`` every finished point gets its ParaView series (:func:`liggghts_drum.paraview.write_tree`)
    after the run or ``--collect``.

    With ``tolerance`` every point runs the cheapest variant of its scene that the tradeoff study
    found within ``tolerance`` x the error bars (``model = auto``); the point folder is named by the
    chosen scene and keeps the evidence in ``model_selection.json`` (copied into ``run.json``).
    A point whose timestep the evidence says is wrong refuses the whole sweep (exit 2) unless
    ``allow_inaccurate`` (:func:`liggghts_drum.workflow.check_accuracy`).
    """
    if point is not None:
        return run_point(point, timeout_s=timeout_s)
    if collect_dir is not None:
        ws = Workspace(collect_dir)
        if not (ws.root / "sweep.json").exists():
            raise InputError("--collect", collect_dir, "a sweep workspace (a folder holding sweep.json)")
        res = collect(ws)
        _report(res)
        _paraview(ws, vtk)
        return 0
    sweep = load_sweep(sweep_file or DEMO, workspace=workspace)
    if np is not None:
        sweep = with_np(sweep, np)
    evidence = {}
    if tolerance is not None and accuracy is not None:
        raise InputError("--accuracy", accuracy, "either --accuracy or --tolerance, not both")
    if tolerance is not None or accuracy is not None:
        sweep, evidence = with_model_selection(sweep, tolerance, accuracy, fraction)
    for p in sweep.points:
        for w in check_accuracy(p.scene, allow_inaccurate, where=f"point {p.scene.name!r} "):
            log.warning("point %s: %s", p.scene.name, w)
    ws = Workspace(sweep.workspace)
    if dry_run:
        print(f"sweep {sweep.name}: {len(sweep.points)} points in {ws.root}")
        _print_points(sweep, ws)
        return 0

    def prepare():
        ws.prepare(sweep)
        for digest, ev in evidence.items():
            write_json(ws.point_dir(digest) / MODEL_SELECTION, ev)

    if launcher == "slurm":
        from .slurm import write_slurm

        todo = [
            p.digest
            for p in sweep.points
            if ws.status(p.digest)[0] not in ("done",) and (retry_failed or ws.status(p.digest)[0] != "failed")
        ]
        if not todo:  # a finished workspace: nothing to submit is an answer, not an error
            log.info("sweep %s: every point of %s is done; nothing to submit", sweep.name, ws.root)
            return 0
        paths = write_slurm(
            ws,
            todo,
            name=sweep.name,
            jobs=jobs,
            timeout_s=timeout_s,
            prepare=prepare,  # once the options are checked: a refused sweep writes nothing
            **(slurm or {}),
        )
        log.info("sweep %s: %d of %d points to run in %s", sweep.name, len(todo), len(sweep.points), ws.root)
        log.info("wrote %s (job array) and %s (collect step)", paths["array"], paths["collect"])
        log.info("submit with: bash %s", shlex.quote(str(paths["submit"])))  # a line to copy: quoted
        return 0
    if evidence:
        prepare()
    print(f"sweep {sweep.name}: {len(sweep.points)} points in {ws.root}")  # stdout: the plan, with the report
    res = run_sweep(
        sweep,
        jobs=jobs,
        oversubscribe=oversubscribe,
        timeout_s=timeout_s,
        retry_failed=retry_failed,
        progress=not quiet,
    )
    _report(res)
    _paraview(ws, vtk)
    failed = [
        e for e in res["index"]["points"] if e["status"] == "failed" and e["digest"] in {p.digest for p in sweep.points}
    ]
    return 1 if failed else 3 if res["counts"]["interrupted"] else 0  # 3: stopped or interrupted, resumable


def _paraview(ws: Workspace, vtk: bool) -> None:
    if vtk:
        from ..paraview import describe, write_tree

        for r in write_tree(ws.root):
            print(describe(r))


def _report(res: dict) -> None:
    c = res["counts"]
    print(
        f"points: {c['done']} done, {c['failed']} failed, {c['interrupted']} interrupted, "
        f"{c['running']} running elsewhere, {c['pending']} pending"
    )
    for e in res["index"]["points"]:
        if e["status"] == "failed":
            print(f"failed: {e['name']} ({e['digest']}): {e['reason']}")
    print(f"summary: {res['summary_csv']}")
    for f in res["figures"]:
        print(f"figure: {f}")
