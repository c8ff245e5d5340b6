"""What ``python -m liggghts_drum tradeoff`` does."""

from __future__ import annotations

import logging
from pathlib import Path

from .. import data, groups
from ..errors import InputError
from ..figstyle import FORMATS
from ..io import write_json
from ..runfolder import RunFolder
from ..scene import derive, load
from ..selection import STUDY_FILE, scene_kind
from .report import (
    calibration,
    charts,
    figure_list,
    markdown,
    portable,
    profile_charts,
    table,
    values_markdown,
    write_csv,
)
from .runner import adopt, adoptable, prepare, run_variants
from .study import DESIGNS, POINTS, build_variants, describe, point_folder, predicted_particle_steps

log = logging.getLogger(__name__)

BASE = data.scene_file("base")


def write_outputs(
    out: Path, scene, *, quick: bool, progress: bool = True, design: str | None = None, transfer_role: str | None = None
) -> dict:
    """Table (``tradeoff.csv``, ``table.md``), ``tradeoff.json`` (what choose_model reads) and charts."""
    rows = table(out)
    ref = next((r for r in rows if r["knob"] == "reference"), None)
    ref_scene = load(out / ref["digest"] / "scene.toml") if ref else None
    write_csv(rows, out / "tradeoff.csv")
    (out / "table.md").write_text(
        markdown(rows) + "\nMeasured values (± block errors):\n\n" + values_markdown(out, rows)
    )
    study = {
        "scene": scene.name,
        "kind": scene_kind(scene),
        "quick": quick,
        "design": design,
        "source": str(out / STUDY_FILE),
        "d_over_dp": scene.drum.diameter_m / derive(scene).d_p_m,
        "groups": groups.of_scene(scene),  # where the study sits among drums (liggghts_drum.biasmodel)
        "scene_digest": scene.digest(),
        "calibration": calibration(rows),
        "reference_settings": (
            {"dt_fraction": ref_scene.run.dt_fraction, "end_caps": ref_scene.drum.end_caps, "wall": ref_scene.drum.wall}
            if ref_scene
            else {}
        ),
        "rows": rows,
    }
    if transfer_role:  # a point of the transfer study: evidence through the bias model only (selection)
        study["transfer_role"] = transfer_role  # fit: fitted on; test: held out of every fit (a proof point)
    write_json(out / STUDY_FILE, study)  # what choose_model reads, before the charts are drawn
    figs = []
    if any("tvp_rms_rel" in r for r in rows):
        title = f"{scene.name} ({design or ('quick' if quick else 'full')} design)"
        figs = charts(rows, out / "figures", title=title) + profile_charts(out, rows, out / "figures", title=title)
    study["figures"] = figure_list(figs)  # PNG and SVG of each chart
    write_json(out / STUDY_FILE, study)
    if progress:
        log.info("table: %s", out / "tradeoff.csv")
        for f in figs:
            log.info("figure: %s", f)
    return study


def publish(study_dir: str | Path, dest: str | Path) -> list[Path]:
    """Copy a study's table, charts and ``tradeoff.json`` (what choose_model reads) to ``dest``.

    Every finished variant's analysis goes too, as a results-store point under ``dest/points/<variant>``
    (summary, profile, scene, record without machine paths): the run folders do not outlive the
    machine, and a claim quantity added later is measured from these (:func:`requantify`).
    """
    import json
    import shutil

    from ..campaign.store import publish as publish_point

    src, dest = Path(study_dir), Path(dest)
    (dest / "figures").mkdir(parents=True, exist_ok=True)
    out = []
    charts = [f"figures/tradeoff_{c}.{ext}" for c in ("pareto", "profiles") for ext in FORMATS]
    for name in ("tradeoff.csv", "table.md", *charts):
        if (src / name).exists():
            out.append(Path(shutil.copy2(src / name, dest / name)))
    study = json.loads((src / STUDY_FILE).read_text())
    study["source"] = portable(dest / STUDY_FILE)
    study["figures"] = figure_list(dest / c for c in charts if (dest / c).exists())  # PNG and SVG, as copied
    for row in study.get("rows", []):
        run_dir = src / row.get("digest", "")
        if row.get("status") == "done" and RunFolder(run_dir).analysis_dir.is_dir():
            out.append(
                publish_point(
                    run_dir,
                    dest / POINTS,
                    point_folder(row["variant"]),
                    paper_scene=RunFolder(run_dir).saved_scene(),
                    model={"name": row["variant"], "study": portable(dest)},
                )
            )
    write_json(dest / STUDY_FILE, study)
    return out + [dest / STUDY_FILE]


def requantify(study_dir: str | Path) -> dict:
    """Measure every claim quantity again from a published study's ``points/`` (after values.toml changes).

    Rows whose point was not kept keep their quantities. Rewrites ``tradeoff.json``; returns it.
    """
    import json
    import tempfile

    from ..campaign.store import as_run_folder, read_point
    from ..check import claim_quantities, result_of

    root = Path(study_dir)
    study = json.loads((root / STUDY_FILE).read_text())
    with tempfile.TemporaryDirectory() as tmp:
        for row in study.get("rows", []):
            pub = read_point(root / POINTS / point_folder(row["variant"]))
            if pub is None:
                continue
            r = result_of(as_run_folder(pub, Path(tmp) / point_folder(row["variant"])))
            if r is not None:
                row["quantities"] = claim_quantities(r)
    write_json(root / STUDY_FILE, study)
    return study


def _published_as_runs(paths, out: Path) -> tuple[str, ...]:
    """``--adopt`` folders; a published campaign point (record.json, no run folder) becomes a run-folder view."""
    from ..campaign.store import as_run_folder, read_point

    res = []
    for p in paths:
        pub = read_point(p) if (Path(p) / "record.json").exists() else None
        res.append(str(as_run_folder(pub, out.parent / f".adopted_{out.name}" / pub.name)) if pub else p)
    return tuple(res)


def command(
    scene_path: str | None = None,
    *,
    output: str | None = None,
    quick: bool = False,
    timeout_s: float | None = None,
    budget_cpu_s: float | None = None,
    retry_failed: bool = False,
    dry_run: bool = False,
    quiet: bool = False,
    revolutions: float | None = None,
    reference_revolutions: float | None = None,
    design: str | None = None,
    jobs: int = 1,
    adopt_runs: tuple[str, ...] = (),
    publish_to: str | None = None,
    transfer_role: str | None = None,
) -> int:
    """Run the study (or the quick subset) of a scene; returns the exit status.

    ``design`` names a preset of :data:`~liggghts_drum.tradeoff.study.DESIGNS` (default: ``quick``
    with ``quick``, else ``full``); ``adopt_runs`` are finished run folders of the study's scenes
    taken as its points (:func:`~liggghts_drum.tradeoff.runner.adopt`).
    """
    scene = load(data.resolve_scene(scene_path) if scene_path else BASE)
    name = design or ("quick" if quick else "full")
    if name not in DESIGNS:
        raise InputError("--design", name, "one of " + ", ".join(sorted(DESIGNS)))
    quick = quick or name != "full"
    suffix = "" if name == "full" else f"_{name}"
    out = Path(output or f"runs/tradeoff_{scene.name}{suffix}")
    variants = build_variants(
        scene, DESIGNS[name], revolutions=revolutions, reference_revolutions=reference_revolutions
    )
    total = sum(predicted_particle_steps(v.scene) for v in variants)
    print(  # stdout: the plan, like the listing of --dry-run
        f"tradeoff {scene.name}: {len(variants)} variants, {total:.3g} particle-steps "
        f"(~{total / 5e6 / 3600:.2g} CPU h at 5e6 particle-steps/s) in {out}"
    )
    adopt_runs = _published_as_runs(adopt_runs, out)
    adoptable(variants, adopt_runs)  # bad --adopt folders are refused before the study folder is written
    ws = prepare(out, variants, scene_name=scene.name, quick=quick)
    for vname, src in adopt(ws, variants, adopt_runs).items():
        log.info("tradeoff: adopted %s as %s", src, vname)
    if dry_run:
        for v in variants:
            print(f"{ws.status(v.digest)[0]:<11} {describe(v)}  {v.digest}")
        return 0
    outcome = run_variants(
        ws,
        variants,
        timeout_s=timeout_s,
        budget_cpu_s=budget_cpu_s,
        retry_failed=retry_failed,
        progress=not quiet,
        jobs=jobs,
    )
    write_outputs(ws.root, scene, quick=quick, design=name, transfer_role=transfer_role)
    bad = {n: o for n, o in outcome.items() if o[0] != "done"}
    if publish_to and not bad:
        publish(ws.root, publish_to)
        log.info("published to %s (commit it: the campaign reads the evidence there)", publish_to)
    for n, (st, why) in bad.items():
        log.warning("%s: %s%s", st, n, ": " + why if why else "")
    print(f"variants: {len(outcome) - len(bad)} done, {len(bad)} not done (run the same command again to resume)")
    return 0 if not bad else (1 if any(st == "failed" for st, _ in bad.values()) else 3)
