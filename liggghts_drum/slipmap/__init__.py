"""The slip map: where the wall layer slips, over fill, friction, rotation rate and shape.

``python -m liggghts_drum slipmap [SWEEP.toml] -o DIR [--jobs J] [--accuracy ...] [--dry-run] [--quick]``

A study on top of the sweep machinery (docs/slip.md):

* the map is a sweep file (``reference/slipmap/full.toml``, ``--quick``: ``quick.toml``), every
  point with ``run.wall_forces = true`` so that its ``summary.json`` has ``wall_mechanics``
  (:mod:`liggghts_drum.analysis.wallforce`);
* each point runs the cheapest model adequate for the wall-layer quantities
  (:func:`liggghts_drum.sweep.with_model_selection` with ``--accuracy`` in physical units, default
  :data:`DEFAULT_ACCURACY`), chosen from the **family studies** only (:func:`evidence`): the campaign's
  reduced model (a 10 d_p periodic slice at dt = t_col/10) measured against the paper's scenes as
  written. The other studied variants change k_n and k_t, which set the tangential spring and so
  the wall contacts' sliding, a quantity no study has measured; a point with no adequate family
  evidence runs as written;
* DIR is the sweep workspace (resumable, one folder per point, nothing done twice: docs/sweep.md);
  when the points are done (or on any re-run) :mod:`.table` writes ``DIR/slipmap.csv`` and
  ``DIR/slipmap.md`` and :mod:`.figures` ``DIR/regime_map.png``, ``DIR/wall_vs_fill.png`` and
  ``DIR/wall_along_arc.png`` (+ SVG, :data:`FIGURES`).

``--dry-run`` prints the plan: every point, its model and why, and the predicted CPU hours
(particle-steps at this machine's measured rate, :func:`liggghts_drum.campaign.reproduce.calibrated_rates`).

Results outlive the workspace in a **results store** (:mod:`.published`; the campaign's layout and
done rule, :mod:`liggghts_drum.campaign.store`): default ``reference/slipmap/results`` for the
committed full map (``--store DIR``, ``--no-store``). Each point is published as it finishes; a
point published with the scene the plan runs and its model is done and not run again; the table
and figures come from the workspace and the store, so a clone with the committed store re-renders
the map without running anything. ``--publish-only`` publishes a workspace's finished points (from
its folders alone, whatever code made them) and re-renders (the table always; the figures only
when it published a point or one of them is missing: :func:`figure_files`); with ``--reanalyse`` it first analyses
every finished point folder again with the current code (:func:`liggghts_drum.workflow.reanalyse_run`,
the dumps must still be there) and publishes it again even where the store holds it with the same
scene and model (the entry is replaced as a whole), so a new analysis reaches the committed points.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from pathlib import Path

from .. import data
from ..campaign.planned import PlannedPoint
from ..campaign.store import Store
from ..errors import InputError
from ..io import write_json
from ..selection import default_studies
from ..sweep import Sweep, Workspace, load_sweep, run_sweep, with_model_selection
from ..workflow import MODEL_SELECTION, check_accuracy

log = logging.getLogger(__name__)

__all__ = ["DEFAULT_ACCURACY", "EVIDENCE_DESIGN", "PlannedPoint", "command", "evidence", "plan", "sweep_file", "why"]

#: The accuracy the map needs, in physical units (``--accuracy``; a model is adequate when its
#: measured |bias| + error is within 1/3 of each): the wall velocity ratio to 0.02 (a fifth of the
#: regime rule's 0.1 slip threshold), the wall layer's spin to 0.33 Ω (a sixth of the rule's 2 Ω),
#: θ to 0.5° (Mellmann's μ_w* ∝ sin θ moves by cot θ · 0.5° ≈ 2 % at θ = 25°).
DEFAULT_ACCURACY = "wall=0.06,spin=1,theta_deg=1.5"

#: The map's figures in its workspace (each as PNG and SVG, :func:`figure_files`), drawn by
#: :mod:`.figures`' function of the same name.
FIGURES = ("regime_map", "wall_vs_fill", "wall_along_arc")
#: The studies whose evidence the map uses (``tradeoff.json`` ``design``).
EVIDENCE_DESIGN = "family"


def sweep_file(quick: bool = False) -> Path:
    """The committed map: ``reference/slipmap/full.toml`` (or ``quick.toml``)."""
    return data.slipmap_sweep(quick)


def evidence() -> list[dict]:
    """The shipped family studies (the reduced model against the paper's scenes as written)."""
    return [s for s in default_studies() if s.get("design") == EVIDENCE_DESIGN]


def why(point: PlannedPoint) -> str:
    """Why the map runs ``point``'s model: the study and the accuracy, or why as written (and what was rejected)."""
    m = point.model or {}
    if point.as_written:
        rejected = "; ".join(
            f"{r['model']} ({Path(r['study']).parent.name}): {r['why']}" for r in m.get("rejected", [])
        )
        return m.get("why", "no model selection") + (f" — {rejected}" if rejected else "")
    study = Path(m.get("study", "?")).parent.name
    return f"{study}: adequate for {m.get('accuracy')} at {m.get('fraction', 0):.2g} of each"


def plan(
    sweep_path: str | Path, *, workspace: str | Path | None, accuracy: str, fraction: float | None = None
) -> tuple[Sweep, list[PlannedPoint]]:
    """The sweep with every point's chosen model, and the planned points in the sweep's order."""
    written = load_sweep(sweep_path, workspace=workspace)
    chosen, models = with_model_selection(written, None, accuracy, fraction, evidence())
    points = [
        PlannedPoint(p.scene.name, p.scene, c.scene, models[c.digest], series=p.series, per_step_cpu=True)
        for p, c in zip(written.points, chosen.points, strict=True)
    ]
    return chosen, points


def rates() -> dict[str, float]:
    """Particle-steps per CPU second by shape, measured on this machine (the campaign's store)."""
    from ..campaign.reproduce import calibrated_rates

    return calibrated_rates(data.paper_dir() / "results")


def print_plan(points: list[PlannedPoint], ws: Workspace, in_store: set[str] = frozenset()) -> None:
    """The plan on stdout: point, status (``done`` too when published in the store), model, CPU hours, why."""
    r = rates()
    total = full = 0.0
    print(f"{'point':<24} {'status':<11} {'model':<20} {'CPU h':>6} {'as written':>10}  why")
    for p in points:
        st = ws.status(p.digest)[0] if ws.point_dir(p.digest).exists() else "pending"
        st = "done" if p.name in in_store else st
        cpu, cpu_full = p.cpu_s(r), p.cpu_s(r, as_written=True)
        if st != "done":
            total += cpu
        full += cpu_full
        print(f"{p.name:<24} {st:<11} {p.model_name:<20} {cpu / 3600:6.2f} {cpu_full / 3600:10.2f}  {why(p)}")
    rate_text = ", ".join(f"{k} {v:.3g}" for k, v in sorted(r.items()))
    print(
        f"predicted: {total / 3600:.2f} CPU h for the points not done ({full / 3600:.2f} CPU h all as "
        f"written); rates in particle-steps per CPU s: {rate_text}"
    )


def command(
    sweep_path: str | None = None,
    *,
    output: str | None = None,
    quick: bool = False,
    jobs: int | None = None,
    accuracy: str | None = None,
    fraction: float | None = None,
    dry_run: bool = False,
    timeout_s: float | None = None,
    retry_failed: bool = False,
    quiet: bool = False,
    allow_inaccurate: bool = False,
    store: str | None = None,
    no_store: bool = False,
    publish_only: bool = False,
    reanalyse: bool = False,
) -> int:
    """What ``python -m liggghts_drum slipmap`` does; returns the exit status (as ``sweep``'s).

    ``store`` / ``no_store``: the results store (default :func:`.published.default_store`: the full
    map's ``reference/slipmap/results``); ``publish_only``: publish the workspace's finished points
    and re-render the map, run nothing; ``reanalyse`` (with ``publish_only``): analyse them again
    first and publish them again (:func:`reanalyse_points`).
    """
    from ..campaign.store import publish_finished, publishing
    from .published import candidates, default_store, done_in_store, settled

    if quick and sweep_path is not None:
        raise InputError("--quick", sweep_path, "either a sweep file or --quick (the committed quick map), not both")
    if no_store and store is not None:
        raise InputError("--no-store", store, "either --store DIR or --no-store, not both")
    if publish_only and dry_run:
        raise InputError("--publish-only", "--dry-run", "one of --publish-only and --dry-run")
    if reanalyse and not publish_only:
        raise InputError(
            "--reanalyse", "without --publish-only", "--reanalyse with --publish-only (re-analyse and republish)"
        )
    path = sweep_path or sweep_file(quick)
    store_dir = None if no_store else Path(store) if store is not None else default_store(path)
    if publish_only and store_dir is None:
        raise InputError("--publish-only", str(path), "a results store to publish into (--store DIR)")
    if fraction is not None and not (0 < fraction <= 1):
        raise InputError("--adequacy-fraction", fraction, "a fraction in (0, 1]")
    sweep, points = plan(path, workspace=output, accuracy=accuracy or DEFAULT_ACCURACY, fraction=fraction)
    stored = Store.of(store_dir)  # every entry read once; read again only where this command publishes
    points = settled(points, stored)
    ws = Workspace(sweep.workspace)
    in_store = {p.name for p in points if done_in_store(stored, p)}
    print(f"slipmap {sweep.name}: {len(points)} points in {ws.root}")  # stdout: the plan, then the outputs
    if store_dir is not None:
        print(f"results store {store_dir}: {len(in_store)} of the points done there")
    if publish_only:
        if not ws.root.is_dir():
            raise InputError("-o", str(ws.root), "an existing slip-map workspace to publish from")
        found = candidates(ws, points, planned_only=False)
        again = reanalyse_points(ws, points, found, store_dir) if reanalyse else []
        if reanalyse:
            print(f"republished {len(again)} points to {store_dir}: {', '.join(again) or 'none'}")
        new = publish_finished(found, store_dir, set(again))
        print(f"published {len(new)} points to {store_dir}: {', '.join(new) or 'none new'}")
        stored.refresh(again + new)
        # Drawing the figures is most of the render's time; with nothing published they show what they showed.
        draw = bool(again or new) or not all(f.exists() for f in figure_files(ws.root))
        if not draw:
            print(f"figures in {ws.root}: not redrawn (nothing published)")
        return _render(ws, points, stored, draw=draw)
    for p in points:
        for w in check_accuracy(p.scene, allow_inaccurate, where=f"point {p.name!r} "):
            log.warning("point %s: %s", p.name, w)
    if dry_run:
        print_plan(points, ws, in_store)
        return 0
    todo = [p for p in points if p.name not in in_store]
    res = {"counts": {"done": 0, "failed": 0, "interrupted": 0, "pending": 0}, "index": {"points": []}}
    if todo:
        run = dataclasses.replace(
            sweep, points=tuple(sp for sp in sweep.points if sp.digest in {p.digest for p in todo})
        )
        ws.prepare(run)
        for p in todo:
            write_json(ws.point_dir(p.digest) / MODEL_SELECTION, p.model)
        if store_dir is None:
            res = run_sweep(run, jobs=jobs, timeout_s=timeout_s, retry_failed=retry_failed, progress=not quiet)
        else:
            with publishing(lambda: candidates(ws, todo), store_dir):
                res = run_sweep(run, jobs=jobs, timeout_s=timeout_s, retry_failed=retry_failed, progress=not quiet)
            stored.refresh(p.name for p in todo)  # what the run published
    _render(ws, points, stored)
    c = res["counts"]
    print(
        f"points: {c['done'] + len(in_store)} done ({len(in_store)} from the store), {c['failed']} failed, "
        f"{c['interrupted']} interrupted, {c['pending']} pending"
    )
    mine = {p.digest for p in todo}
    failed = [e for e in res["index"]["points"] if e["status"] == "failed" and e["digest"] in mine]
    return 1 if failed else 3 if c["interrupted"] else 0


def reanalyse_points(ws: Workspace, points: list[PlannedPoint], found: list, store: Path) -> list[str]:
    """Analyse each finished point folder ``found`` again and publish it again; returns the names republished.

    Parameters
    ----------
    ws : Workspace
        The map's workspace.
    points : list of PlannedPoint
        The plan (its finished folders still locked, their analysis under way, are named and skipped).
    found : list of Finished
        The finished folders to publish (:func:`.published.candidates`).
    store : Path
        The results store.

    Notes
    -----
    A folder whose dumps are gone, or that another process holds (running or analysing), is skipped
    with a one-line warning and its store entry stays as it is; a failed analysis likewise.
    """
    from ..campaign.store import publish
    from ..errors import DrumError
    from ..runfolder import RunFolder
    from ..workflow import reanalyse_run

    names = {c.name for c in found}
    for p in points:  # finished but still held: the run's own analysis, or a publisher, is at work
        folder = RunFolder(ws.point_dir(p.digest))
        if p.name not in names and folder.finished() and folder.locked():
            log.warning("%s: not re-analysed, %s holds %s", p.name, folder.holder(), folder.path)
    done = []
    for k, c in enumerate(found, 1):
        t0 = time.monotonic()
        try:
            reanalyse_run(c.run_dir)
        except DrumError as exc:  # no dumps, busy, analysis failed: the store keeps its entry
            log.warning("%s: not re-analysed (%s)", c.name, str(exc).splitlines()[0])
            continue
        publish(c.run_dir, store, c.name, paper_scene=c.paper_scene, model=c.model, extra=c.extra)
        done.append(c.name)
        log.info("reanalysed %d/%d: %s (%.0f s)", k, len(found), c.name, time.monotonic() - t0)
    return done


def _render(ws: Workspace, points: list[PlannedPoint], store: Store | Path | None, *, draw: bool = True) -> int:
    ws.root.mkdir(parents=True, exist_ok=True)
    for f in write_outputs(ws, points, store, draw=draw):
        print(f"wrote {f}")
    return 0


def figure_files(root: Path) -> list[Path]:
    """The map's figure files in the workspace ``root`` (:data:`FIGURES`, each in every figure format)."""
    from ..figstyle import FORMATS

    return [root / f"{name}.{fmt}" for name in FIGURES for fmt in FORMATS]


def write_outputs(
    ws: Workspace, points: list[PlannedPoint], store: str | Path | Store | None = None, *, draw: bool = True
) -> list[Path]:
    """``slipmap.csv``, ``slipmap.md`` and (``draw``) the figures of the points' current results
    (workspace + store; ``store``: the results store as read, or its path, read once here)."""
    from . import figures, table

    rows = table.rows(ws, points, Store.of(store))
    out = [table.write_csv(ws.root / "slipmap.csv", rows), table.write_md(ws.root / "slipmap.md", rows)]
    for name in FIGURES if draw else ():
        out += getattr(figures, name)(ws.root / f"{name}.png", rows)
    return out
