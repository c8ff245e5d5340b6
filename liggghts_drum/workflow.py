"""One scene, start to finish: run it on its engine, then analyse its dumps.

This is what ``python -m liggghts_drum run`` and each sweep point call, so both engines get the
same run folder, the same ``run.json`` and the same analysis.
"""

from __future__ import annotations

from pathlib import Path

from .errors import RunFailure
from .io import read_json, write_json
from .scene import Scene, derive, write_identity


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


def select_model(scene: Scene, tolerance: float | None) -> tuple[Scene, dict | None]:
    """``model = auto``: the cheapest studied variant within ``tolerance`` (None: as written).

    See :func:`liggghts_drum.tradeoff.choose_model`; with no study for this kind and size of
    scene the scene is returned unchanged and the evidence says why.
    """
    if tolerance is None:
        return scene, None
    from .tradeoff import choose_model, default_studies
    return choose_model(scene, tolerance, default_studies())


def record_model_selection(run_dir: Path, scene: Scene, evidence: dict) -> None:
    """Write the chosen scene (the folder's identity) and the evidence for it, before the run."""
    if not (run_dir / "scene.toml").exists():
        write_identity(run_dir, scene)
    write_json(run_dir / MODEL_SELECTION, evidence)


def _with_model_selection(run_dir: Path, record: dict) -> dict:
    evidence = read_json(run_dir / MODEL_SELECTION)
    if evidence is not None and record.get("model_selection") != evidence:
        record["model_selection"] = evidence
        write_json(run_dir / "run.json", record)
    return record


def run_scene(scene: Scene, run_dir: str | Path, *, timeout_s: float | None = None, progress: bool = True,
              analyze: bool = True, stop_at_step: int | None = None) -> dict:
    """Run ``scene`` on ``scene.engine.name`` in ``run_dir``, analyse it, return ``run.json``'s record.

    A ``model_selection.json`` in the folder (``run --tolerance``) is copied into the record.
    """
    run_dir = Path(run_dir)
    try:
        record = _run_engine(scene, run_dir, timeout_s=timeout_s, progress=progress, stop_at_step=stop_at_step)
    except RunFailure:
        failed = read_json(run_dir / "run.json")
        if failed is not None:
            _with_model_selection(run_dir, failed)
        raise
    record = _with_model_selection(run_dir, record)
    if analyze and record.get("status") == "ok":
        summary_path = run_dir / "analysis" / "summary.json"
        summary = read_json(summary_path)
        if summary is None:
            try:
                summary = analyze_run(scene, run_dir)
            except (ValueError, RuntimeError) as exc:
                raise RunFailure(f"analysis failed: {exc}", run_dir) from exc
        record["analysis_summary"] = summary
        write_json(run_dir / "run.json", record)
    return record


def _run_engine(scene: Scene, run_dir: Path, *, timeout_s, progress, stop_at_step) -> dict:
    if scene.engine.name == "numpy":
        from .engine import run as run_numpy
        from .liggghts.runner import check_run_folder
        record = check_run_folder(scene, run_dir)
        write_identity(run_dir, scene)  # written first, as the LIGGGHTS render does
        if not (record and record.get("status") == "ok"):
            info = run_numpy(scene, run_dir, stop_after_steps=stop_at_step,
                             progress=None if not progress else _progress_for(scene))
            record = {"status": "ok", "engine": "numpy", "scene": scene.to_dict(),
                      "scene_digest": scene.digest(), "derived": derive(scene).to_dict(), **info}
            write_json(run_dir / "run.json", record)
    else:
        from .liggghts.runner import run_liggghts
        record = run_liggghts(scene, run_dir, timeout_s=timeout_s, progress=progress, stop_at_step=stop_at_step)
    return record


def _progress_for(scene: Scene):
    from .progress import Progress
    d = derive(scene)
    bar = Progress(d.total_steps, label=scene.name, per_step=d.n_particles)
    return lambda step, total: bar.update(step)
