"""One scene, start to finish: run it on its engine, then analyse its dumps.

This is what ``python -m liggghts_drum run`` and each sweep point call, so both engines get the
same run folder, the same ``run.json`` and the same analysis.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from pathlib import Path

from .errors import RunFailure, RunInterrupted
from .io import read_json, write_json
from .runfolder import RunFolder, this_command
from .scene import Scene, derive


def analysis_band_m(scene: Scene) -> float | None:
    """The axial band the analysis averages over: the paper's central 100 mm (None: a periodic slice, all of it)."""
    return None if scene.drum.end_caps == "periodic" else min(0.100, scene.drum.length_m)


def analyze_run(scene: Scene, run_dir: str | Path) -> dict:
    """Analyse a finished run folder's dumps into ``run_dir/analysis`` and return the summary."""
    from .analysis import analyze
    run_dir = Path(run_dir)
    dumps = sorted(str(p) for p in (run_dir / "dumps").glob("dump.*.txt*"))
    band = analysis_band_m(scene)
    return analyze(dumps, run_dir / "analysis", rpm=scene.drum.rpm, drum_diameter_m=scene.drum.diameter_m,
                   band_m=band, wall_friction=derive(scene).mu_wall, g_mps2=scene.run.gravity_mps2)


MODEL_SELECTION = "model_selection.json"


def select_model(scene: Scene, tolerance: float | None, accuracy: str | None = None,
                 fraction: float | None = None) -> tuple[Scene, dict | None]:
    """``model = auto``: the cheapest studied variant within ``tolerance`` or ``accuracy`` (None: as written).

    ``tolerance`` is in error-bar units (:func:`liggghts_drum.tradeoff.choose_model`);
    ``accuracy`` in physical units, e.g. ``"tvp=0.02,theta_deg=0.5,wall=0.01"``
    (:func:`liggghts_drum.campaign.adequacy.choose`: measured |bias| + error within ``fraction``
    of each). With no study for this kind and size of scene the scene is returned unchanged and
    the evidence says why.
    """
    if accuracy is not None:
        from .campaign.adequacy import DEFAULT_FRACTION, choose, parse_accuracy
        from .tradeoff import default_studies
        needs = parse_accuracy(accuracy)
        chosen, model = choose(scene, needs, default_studies(), fraction=fraction or DEFAULT_FRACTION)
        reason = (f"{model['name']} (predicted {model['predicted_speedup']:.3g}x cheaper) is adequate for "
                  f"{accuracy} at {model['fraction']:.2g} of each" if model["name"] != "as written"
                  else f"as written: {model.get('why')}")
        return chosen, {"accuracy": accuracy, "reason": reason, **model}
    if tolerance is None:
        return scene, None
    from .tradeoff import choose_model, default_studies
    return choose_model(scene, tolerance, default_studies())


def record_model_selection(run_dir: Path, scene: Scene, evidence: dict) -> None:
    """Write the chosen scene (the folder's identity) and the evidence for it, before the run."""
    folder = RunFolder(run_dir)
    with folder.lock():
        folder.claim(scene)
        write_json(folder.path / MODEL_SELECTION, evidence)


def _with_model_selection(folder: RunFolder | Path, record: dict) -> dict:
    folder = folder if isinstance(folder, RunFolder) else RunFolder(folder)
    evidence = read_json(folder.path / MODEL_SELECTION)
    if evidence is not None and record.get("model_selection") != evidence:
        record = folder.update(record, model_selection=evidence)
    return record


def run_scene(scene: Scene, run_dir: str | Path, *, timeout_s: float | None = None, progress: bool = True,
              analyze: bool = True, stop_at_step: int | None = None) -> dict:
    """Run ``scene`` on ``scene.engine.name`` in ``run_dir``, analyse it, return ``run.json``'s record.

    The folder's lock is held throughout (another process running it: FolderBusy, exit 2). A
    ``model_selection.json`` in the folder (``run --tolerance``) is copied into the record.
    """
    folder = RunFolder(run_dir)
    with folder.lock():
        try:
            record = _run_engine(scene, folder, timeout_s=timeout_s, progress=progress, stop_at_step=stop_at_step)
        except RunFailure:
            failed = folder.record()
            if failed is not None:
                _with_model_selection(folder, failed)
            raise
        record = _with_model_selection(folder, record)
        if analyze and folder.finished():
            summary = read_json(folder.summary_file)
            if summary is None:
                try:
                    summary = analyze_run(scene, folder.path)
                except (ValueError, RuntimeError) as exc:
                    raise RunFailure(f"analysis failed: {exc}", folder.path) from exc
            record = folder.update(record, analysis_summary=summary)
        return record


def _run_engine(scene: Scene, folder: RunFolder, *, timeout_s, progress, stop_at_step) -> dict:
    if scene.engine.name != "numpy":
        from .liggghts.runner import run_liggghts
        return run_liggghts(scene, folder.path, timeout_s=timeout_s, progress=progress, stop_at_step=stop_at_step)
    from .engine.runner import newest_restart, restart_step, run as run_numpy
    record = folder.claim(scene)
    if folder.finished():
        return record
    restart = newest_restart(folder.path)
    record = folder.begin(scene, engine="numpy", np=1, command=["numpy engine", this_command()],
                          resumed_from_step=restart_step(restart) if restart else 0)
    info = None
    try:
        with _signals_interrupt():
            info = run_numpy(scene, folder.path, stop_after_steps=stop_at_step,
                             progress=None if not progress else _progress_for(scene))
    except RunFailure as exc:
        folder.end(record, "failed", reason=exc.reason, last_step=record["last_step"])
        raise
    except KeyboardInterrupt as exc:
        reason = f"stopped by {exc.args[0] if exc.args else 'SIGINT'}"
        restart = newest_restart(folder.path)
        folder.end(record, "interrupted", reason=reason, last_step=restart_step(restart) if restart else 0)
        raise RunInterrupted(reason, folder.path, resume=this_command()) from None
    finally:
        if info is None and folder.record().get("status") == "running":
            folder.end(record, "interrupted", reason="the numpy engine was stopped before it ended")
    spent = {k: info.pop(k) for k in ("wall_s", "cpu_s", "particle_steps")}
    return folder.end(record, info.pop("status"), last_step=info.pop("final_step"), **spent, **info)


@contextlib.contextmanager
def _signals_interrupt():
    """SIGTERM and SIGHUP raise KeyboardInterrupt (as SIGINT does), so an interruption is recorded."""
    def interrupt(signum, frame):
        raise KeyboardInterrupt(signal.Signals(signum).name)
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, interrupt) for s in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _progress_for(scene: Scene):
    from .progress import Progress
    d = derive(scene)
    bar = Progress(d.total_steps, label=scene.name, per_step=d.n_particles)
    return lambda step, total: bar.update(step)
