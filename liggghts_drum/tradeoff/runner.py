"""Run a study's variants as points of a sweep workspace (resumable; one or more simulations at a time)."""

from __future__ import annotations

import logging
import os
import shutil
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from ..errors import InputError
from ..io import read_json, write_json
from ..runfolder import LOCK_FILE, RunFolder
from ..scene import SCENE_FILE
from ..sweep import Workspace
from ..sweep.execute import point_command, run_pool
from ..sweep.spec import Point, Series, Sweep
from ..sweep.workspace import settled as skipped_status
from .study import Variant, describe, predicted_particle_steps

log = logging.getLogger(__name__)

STUDY_JSON = "study.json"
# A variant whose point lock another process holds is that process's: two drivers on one study
# share the work instead of one waiting for the other's point.
RUN_ELSEWHERE = "being run by another process"


def study_record(variants: Sequence[Variant], *, scene_name: str, quick: bool) -> dict:
    return {
        "scene": scene_name,
        "quick": quick,
        "variants": [
            {
                "name": v.name,
                "knob": v.knob,
                "setting": v.setting,
                "digest": v.digest,
                "params": v.params,
                "predicted_particle_steps": predicted_particle_steps(v.scene),
            }
            for v in variants
        ],
    }


def prepare(out_dir: str | Path, variants: Sequence[Variant], *, scene_name: str, quick: bool) -> Workspace:
    """Write every variant's point folder and the study's index (``study.json``)."""
    ws = Workspace(out_dir)
    points = tuple(Point(v.scene, ("tradeoff",), {"variant": v.name, "knob": v.knob}) for v in variants)
    sweep = Sweep(
        name=f"tradeoff_{scene_name}",
        description="tradeoff study",
        workspace=ws.root,
        series=(Series("tradeoff", ("variant",), None),),
        points=points,
        source="tradeoff",
    )
    ws.prepare(sweep)
    rec = read_json(ws.root / STUDY_JSON) or {}
    new = study_record(variants, scene_name=scene_name, quick=quick)
    # Keep variants of earlier runs of the study (another design) listed when they hold a run: they
    # are still results. One that never started belongs to no design any more and is dropped.
    known = {v["name"]: v for v in rec.get("variants", []) if ws.status(v["digest"])[0] != "pending"}
    known.update({v["name"]: v for v in new["variants"]})
    new["variants"] = list(known.values())
    write_json(ws.root / STUDY_JSON, new)
    return ws


def adoptable(variants: Sequence[Variant], run_dirs: Sequence[str | Path]) -> list[tuple[Path, Variant]]:
    """Check runs made outside the study before anything is written: ``[(run folder, its variant)]``.

    A run is adoptable when its ``scene.toml`` has the digest of a variant (the same scene, so the
    same simulation) and its ``run.json`` says ok with an analysis; otherwise an InputError
    names the folder and what was expected.
    """
    by_digest = {v.digest: v for v in variants}
    out = []
    for src in map(Path, run_dirs):
        folder = RunFolder(src, key="--adopt")
        try:
            saved = folder.saved_scene()
        except InputError as exc:
            raise InputError("--adopt", str(src), f"a finished run folder with {SCENE_FILE}") from exc
        if saved is None:
            raise InputError("--adopt", str(src), f"a finished run folder with {SCENE_FILE}")
        dg = saved.digest()
        if dg not in by_digest:
            raise InputError(
                "--adopt", str(src), f"a run of one of the study's scenes (its digest {dg} is not among them)"
            )
        if not folder.done():
            raise InputError("--adopt", str(src), "a run that finished ok and was analysed")
        out.append((src, by_digest[dg]))
    return out


def adopt(ws: Workspace, variants: Sequence[Variant], run_dirs: Sequence[str | Path]) -> dict[str, str]:
    """Take finished runs made outside the study as its points; returns ``{variant name: source}``.

    Each run must be :func:`adoptable`. Its files are hard-linked (copied across file systems)
    into the point folder, never moved, so the source stays intact; a point that already has a
    ``run.json`` is left alone.
    """
    taken = {}
    for src, v in adoptable(variants, run_dirs):
        run = RunFolder(src).record()
        dest = RunFolder(ws.point_dir(v.digest))
        if dest.record() is not None:
            continue
        with dest.lock():
            _link_run(src, dest.path)
            write_json(
                dest.path / "point.json",
                {
                    "status": "ok",
                    "reason": "",
                    "digest": v.digest,
                    "name": v.scene.name,
                    "adopted_from": str(src.resolve()),
                    "attempts": [
                        {
                            "started": run.get("started"),
                            "finished": run.get("finished"),
                            "host": run.get("host"),
                            "wall_s": run.get("wall_s"),
                            "cpu_s": run.get("cpu_s"),
                            "outcome": "ok",
                            "reason": "",
                            "adopted": True,
                        }
                    ],
                    "wall_s_total": run.get("wall_s"),
                    "cpu_s_total": run.get("cpu_s"),
                },
            )
        taken[v.name] = str(src)
    return taken


def _link_run(src: Path, dest: Path) -> None:
    """Hard-link (or copy) a run folder's files into ``dest``, but its identity and lock."""
    for item in src.iterdir():
        if item.name in (SCENE_FILE, LOCK_FILE):
            continue
        target = dest / item.name
        if item.is_dir():
            shutil.copytree(item, target, copy_function=_link_or_copy, dirs_exist_ok=True)
        else:
            _link_or_copy(item, target)


def _link_or_copy(src, dst) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def _settled(ws: Workspace, v: Variant, retry_failed: bool) -> tuple[str, str] | None:
    """``(status, reason)`` of a variant this call will not run (done, failed, another's), else None."""
    st, why = ws.status(v.digest)
    if st == "running":
        return st, why or RUN_ELSEWHERE
    if skipped_status(st, retry_failed):
        return st, why
    return None


def run_variants(
    ws: Workspace,
    variants: Sequence[Variant],
    *,
    timeout_s: float | None = None,
    budget_cpu_s: float | None = None,
    retry_failed: bool = False,
    progress: bool = True,
    jobs: int = 1,
    particle_steps_per_cpu_s: float = 5e6,
    command: Callable[[Path, float | None], list[str]] = point_command,
) -> dict:
    """Run the unfinished variants through the sweep pool.

    With ``jobs == 1`` they run in the study's order, one at a time, and ``budget_cpu_s`` stops
    before starting a variant once the CPU seconds recorded by the points run in this call exceed
    it. With ``jobs > 1`` the reference starts first (the longest run) and the rest follow,
    cheapest first, so that an interrupted session leaves the most variants finished; the budget is
    then applied to the predicted cost (particle-steps over ``particle_steps_per_cpu_s``).
    The rest stay pending and run next time. A variant another process is running (its point
    lock is held) is left to it and reported as ``running``.
    """
    if jobs > 1:
        return _run_parallel(
            ws,
            variants,
            jobs=jobs,
            timeout_s=timeout_s,
            budget_cpu_s=budget_cpu_s,
            retry_failed=retry_failed,
            progress=progress,
            command=command,
            particle_steps_per_cpu_s=particle_steps_per_cpu_s,
        )
    outcome: dict[str, tuple[str, str]] = {}
    spent = 0.0
    for v in variants:
        settled = _settled(ws, v, retry_failed)
        if settled:
            outcome[v.name] = settled
            continue
        if budget_cpu_s is not None and spent >= budget_cpu_s:
            outcome[v.name] = ("pending", f"CPU budget {budget_cpu_s:g} s spent")
            continue
        if progress:
            log.info("tradeoff: running %s", describe(v))
        t0 = time.monotonic()
        res = run_pool(
            ws,
            [v.digest],
            jobs=1,
            cores=1,
            timeout_s=timeout_s,
            retry_failed=retry_failed,
            progress=False,
            name=v.name,
            command=command,
        )
        outcome[v.name] = res[v.digest]
        point = read_json(ws.point_dir(v.digest) / "point.json") or {}
        att = (point.get("attempts") or [{}])[-1]
        spent += float(att.get("cpu_s") or 0.0)
        if progress:
            log.info(
                "tradeoff: %s: %s in %.0f s wall, %.0f CPU s",
                v.name,
                outcome[v.name][0],
                time.monotonic() - t0,
                float(att.get("cpu_s") or 0),
            )
    ws.update_index()
    return outcome


def _run_parallel(
    ws, variants, *, jobs, timeout_s, budget_cpu_s, retry_failed, progress, command, particle_steps_per_cpu_s
) -> dict:
    outcome: dict[str, tuple[str, str]] = {}
    todo = []
    for v in variants:
        settled = _settled(ws, v, retry_failed)
        if settled:
            outcome[v.name] = settled
        else:
            todo.append(v)
    todo.sort(key=lambda v: (v.knob != "reference", predicted_particle_steps(v.scene)))
    chosen, predicted = [], 0.0
    for v in todo:
        cost = predicted_particle_steps(v.scene) / particle_steps_per_cpu_s
        if budget_cpu_s is not None and chosen and predicted + cost > budget_cpu_s:
            outcome[v.name] = ("pending", f"CPU budget {budget_cpu_s:g} s (predicted) spent")
            continue
        chosen.append(v)
        predicted += cost
    if progress:
        for v in chosen:
            log.info("tradeoff: queued %s", describe(v))
    if chosen:
        res = run_pool(
            ws,
            [v.digest for v in chosen],
            jobs=jobs,
            cores=os.cpu_count() or 1,
            timeout_s=timeout_s,
            retry_failed=retry_failed,
            progress=progress,
            name="tradeoff",
            command=command,
        )
        for v in chosen:
            outcome[v.name] = res[v.digest]
    ws.update_index()
    return outcome
