"""One scene, start to finish: run it on its engine, then analyze its dumps.

This is what ``python -m liggghts_drum run`` and each sweep point call, so both engines get the
same run folder, the same ``run.json`` and the same analysis (:func:`analyze_dumps`, which the
``analyze`` command calls too: compute in one pass, write, draw, write the summary once).
:func:`reanalyse_run` analyzes a finished folder again, the same way, with the current code
(``slipmap --publish-only --reanalyse``).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path

from .engines import engine_for
from .errors import InputError, RunFailure
from .frames import dump_files
from .guards import require_accurate
from .io import read_json, write_json
from .layout import DUMPS_DIR
from .runfolder import RunFolder
from .scene import Scene, derive

log = logging.getLogger(__name__)


def analysis_band_m(scene: Scene) -> float | None:
    """The axial band the analysis averages over: the paper's central 100 mm (None: a periodic slice, all of it)."""
    return None if scene.drum.end_caps == "periodic" else min(0.100, scene.drum.length_m)


def analyze_dumps(
    paths, out_dir, *, plots: bool = True, amend: Callable[[dict], dict] | None = None, **options
) -> dict:
    """Analyse dumps into ``out_dir``: compute, write the tables, draw, write the summary once.

    The composition the command line and every run use: :class:`~liggghts_drum.analysis.DrumAnalysis`
    (one pass over the frames), :meth:`~liggghts_drum.analysis.io.AnalysisFolder.write_tables`,
    :func:`liggghts_drum.plots.draw` (with ``plots``; the figures' names go into the summary) and
    ``summary.json``, written once, last, after ``amend`` (e.g. what the run's record adds) has
    had its say.

    Parameters
    ----------
    paths, out_dir
        The dumps, and the analysis folder.
    plots : bool
        Draw the figures.
    amend : callable, optional
        Gets the summary (``summary.json``'s form) and returns the one to write and return.
    **options
        :class:`~liggghts_drum.analysis.DrumAnalysis`'s.

    Returns
    -------
    dict
        The summary as written.
    """
    from .analysis import AnalysisFolder, DrumAnalysis
    from .plots import draw

    folder = AnalysisFolder(out_dir).check()
    results = DrumAnalysis(paths, where=str(folder.summary_file), **options).run()
    folder.write_tables(results)
    summary = results.summary_json()
    if plots:
        summary["figures"] = draw(results, folder.path)
    if amend is not None:
        summary = amend(summary)
    folder.write_summary(summary)
    return summary


def analyze_run(scene: Scene, run_dir: str | Path, amend: Callable[[dict], dict] | None = None) -> dict:
    """Analyse a finished run folder's dumps into its ``analysis/`` and return the summary
    (:func:`analyze_dumps`; ``amend``: what goes into the summary before it is written)."""
    folder = RunFolder(run_dir)
    d = derive(scene)
    return analyze_dumps(
        dump_files(folder.dumps_dir),
        folder.analysis_dir,
        amend=amend,
        rpm=scene.drum.rpm,
        drum_diameter_m=scene.drum.diameter_m,
        band_m=analysis_band_m(scene),
        wall_friction=d.mu_wall,
        g_mps2=scene.run.gravity_mps2,
        dt_s=d.dt_s,
    )


MODEL_SELECTION = "model_selection.json"


def record_model_selection(run_dir: Path, scene: Scene, evidence: dict) -> None:
    """Write the chosen scene (the folder's identity) and the evidence for it, before the run."""
    folder = RunFolder(run_dir)
    with folder.lock():
        engine_for(scene).claim(scene, folder)  # a new folder is set up first: a rejected scene writes nothing
        write_json(folder.path / MODEL_SELECTION, evidence)


def _with_model_selection(folder: RunFolder | Path, record: dict) -> dict:
    folder = folder if isinstance(folder, RunFolder) else RunFolder(folder)
    evidence = read_json(folder.path / MODEL_SELECTION)
    if evidence is not None and record.get("model_selection") != evidence:
        record = folder.update(record, model_selection=evidence)
    return record


def check_accuracy(scene: Scene, allow_inaccurate: bool, *, where: str = "") -> list[str]:
    """Refuse ``scene`` where the evidence says its result is wrong, unless ``allow_inaccurate``.

    What ``run`` and ``sweep`` call before anything is written (:mod:`liggghts_drum.guards`, with the
    integrator of the scene's engine). Returns the warnings ``run.json`` will carry.

    Raises
    ------
    InputError
        One line naming the key, its value and the limit with its evidence (exit 2).
    """
    return require_accurate(scene, engine_for(scene).integrator(scene), allow_inaccurate, where=where)


def run_scene(
    scene: Scene,
    run_dir: str | Path | RunFolder,
    *,
    timeout_s: float | None = None,
    progress: bool = True,
    analyze: bool = True,
    stop_at_step: int | None = None,
    vtk: bool = False,
) -> dict:
    """Run ``scene`` on its engine (:mod:`liggghts_drum.engines`) in ``run_dir``, analyze it, return ``run.json``.

    The folder's lock is held throughout (another process running it: FolderBusy, exit 2). A
    ``model_selection.json`` in the folder (``run --tolerance``) is copied into the record, and the
    record's accuracy ``warnings`` into the analysis summary. With ``vtk`` a finished run also gets
    its ParaView series in ``run_dir/paraview`` (:func:`liggghts_drum.paraview.write_run`; frames
    already written are kept).
    """
    folder = RunFolder.of(run_dir)  # the caller's, lock and all, when it holds one (a sweep point)
    with folder.lock():
        try:
            record = engine_for(scene).run(
                scene, folder, timeout_s=timeout_s, progress=progress, stop_at_step=stop_at_step
            )
        except RunFailure:
            failed = folder.record()
            if failed is not None:
                _with_model_selection(folder, failed)
            raise
        record = _with_model_selection(folder, record)
        if analyze and folder.finished():
            summary = read_json(folder.summary_file)
            try:
                if summary is None:
                    record = _analyze(folder, scene, record)
                else:
                    record = folder.update(record, analysis_summary=_with_record(folder, summary, record))
            except OSError as exc:  # e.g. disk full: the run stays ok, the next run analyzes it again
                exc.run_dir = folder.path
                raise
        if vtk and folder.finished():
            _write_paraview(folder, scene)
        return record


def _analyze(folder: RunFolder, scene: Scene, record: dict, extra: dict | None = None) -> dict:
    """Analyse the finished ``folder`` (its lock held) into ``analysis/``; return ``run.json`` with the summary.

    ``extra`` goes into the summary beside what the record says made it (:func:`_with_record`).
    """

    def amend(summary: dict) -> dict:  # the summary is written once, with all of it
        return _record_fields({**summary, **extra} if extra else summary, record)

    try:
        summary = analyze_run(scene, folder.path, amend=amend)
    except (ValueError, RuntimeError) as exc:
        raise RunFailure(f"analysis failed: {exc}", folder.path) from exc
    return folder.update(record, analysis_summary=summary)


def reanalyse_run(run_dir: str | Path) -> dict:
    """Analyse a finished run folder again with the current code, as its run did; return the summary.

    The analysis :func:`run_scene` gives a run (:func:`analyze_run` on the folder's own
    ``scene.toml``, its dumps, wall forces when they were dumped), replacing ``analysis/`` file by
    file and the record's ``analysis_summary``; the summary says when, and by which version
    (``reanalysed``). The run itself (status, cost, attempts) is left as it is.

    Raises
    ------
    FolderBusy
        Another process holds the folder's lock (it is running or analyzing).
    InputError
        The folder's run has not finished, or its dumps are gone (e.g. on another machine).
    RunFailure
        The analysis failed.
    """
    from . import __version__
    from .runfolder import now

    folder = RunFolder(run_dir)
    with folder.lock():
        record = folder.record()
        if not folder.finished() or record is None:
            raise InputError("run folder", str(folder.path), "a finished run (run.json status ok) to re-analyse")
        if not dump_files(folder.dumps_dir):
            raise InputError(
                "run folder", str(folder.path), f"a run folder that still has its {DUMPS_DIR}/ to re-analyse"
            )
        scene = folder.saved_scene()
        again = {"reanalysed": {"at": now(), "liggghts_drum_version": __version__}}
        return _analyze(folder, scene, record, again)["analysis_summary"]


def _write_paraview(folder: RunFolder, scene: Scene) -> None:
    """The run's ParaView series; a disk that cannot take them warns and leaves the run as it is."""
    from .paraview import write_run

    try:
        write_run(folder.path, scene=scene)
    except OSError as exc:
        log.warning(
            "paraview files not written (%s); the run is kept: python -m liggghts_drum vtk %s", exc, folder.path
        )


def _record_fields(summary: dict, record: dict) -> dict:
    """The summary with what ``run.json`` says made it: the versions, and the accuracy warnings.

    ``summary.csv`` then shows the versions and ``inaccurate`` per point. ``summary`` itself when
    it has them already.
    """
    extra = {k: record.get(k) for k in ("liggghts_drum_version", "liggghts_version")}
    warnings = record.get("warnings") or []
    if warnings:
        extra.update(warnings=list(warnings), inaccurate=True)
    if any(summary.get(k) != v for k, v in extra.items()):
        return {**summary, **extra}
    return summary


def _with_record(folder: RunFolder, summary: dict, record: dict) -> dict:
    """:func:`_record_fields` of an analysis already written, rewriting its ``summary.json`` if they changed it."""
    amended = _record_fields(summary, record)
    if amended is not summary:
        from .analysis import AnalysisFolder

        AnalysisFolder(folder.analysis_dir).write_summary(amended)
    return amended
