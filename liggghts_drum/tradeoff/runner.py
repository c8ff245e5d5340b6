"""Run a study's variants as points of a sweep workspace (resumable, one simulation at a time)."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Callable, Sequence

from ..io import read_json, write_json
from ..sweep import Workspace
from ..sweep.execute import point_command, run_pool
from ..sweep.spec import Point, Series, Sweep
from .study import Variant, describe, predicted_particle_steps

STUDY_JSON = "study.json"


def study_record(variants: Sequence[Variant], *, scene_name: str, quick: bool) -> dict:
    return {"scene": scene_name, "quick": quick,
            "variants": [{"name": v.name, "knob": v.knob, "setting": v.setting, "digest": v.digest,
                          "params": v.params, "predicted_particle_steps": predicted_particle_steps(v.scene)}
                         for v in variants]}


def prepare(out_dir: str | Path, variants: Sequence[Variant], *, scene_name: str, quick: bool) -> Workspace:
    """Write every variant's point folder and the study's index (``study.json``)."""
    ws = Workspace(out_dir)
    points = tuple(Point(v.scene, ("tradeoff",), {"variant": v.name, "knob": v.knob}) for v in variants)
    sweep = Sweep(name=f"tradeoff_{scene_name}", description="tradeoff study", workspace=ws.root,
                  series=(Series("tradeoff", ("variant",), None),), points=points, source="tradeoff")
    ws.prepare(sweep)
    rec = read_json(ws.root / STUDY_JSON) or {}
    new = study_record(variants, scene_name=scene_name, quick=quick)
    # Keep variants of earlier runs of the study (another design) listed: they are still points.
    known = {v["name"]: v for v in rec.get("variants", [])}
    known.update({v["name"]: v for v in new["variants"]})
    new["variants"] = list(known.values())
    write_json(ws.root / STUDY_JSON, new)
    return ws


def run_variants(ws: Workspace, variants: Sequence[Variant], *, timeout_s: float | None = None,
                 budget_cpu_s: float | None = None, retry_failed: bool = False, progress: bool = True,
                 command: Callable[[Path, float | None], list[str]] = point_command) -> dict:
    """Run the unfinished variants in order, one at a time, through the sweep pool.

    ``budget_cpu_s`` stops before starting a variant once the CPU seconds recorded by the points
    run in this call exceed it (the rest stay pending and run next time).
    """
    outcome: dict[str, tuple[str, str]] = {}
    spent = 0.0
    for v in variants:
        st, why = ws.status(v.digest)
        if st == "done" or (st == "failed" and not retry_failed):
            outcome[v.name] = (st, why)
            continue
        if budget_cpu_s is not None and spent >= budget_cpu_s:
            outcome[v.name] = ("pending", f"CPU budget {budget_cpu_s:g} s spent")
            continue
        if progress:
            print(f"tradeoff: running {describe(v)}", file=sys.stderr, flush=True)
        t0 = time.monotonic()
        res = run_pool(ws, [v.digest], jobs=1, cores=1, timeout_s=timeout_s, retry_failed=retry_failed,
                       progress=False, name=v.name, command=command)
        outcome[v.name] = res[v.digest]
        point = read_json(ws.point_dir(v.digest) / "point.json") or {}
        att = (point.get("attempts") or [{}])[-1]
        spent += float(att.get("cpu_s") or 0.0)
        if progress:
            print(f"tradeoff: {v.name}: {outcome[v.name][0]} in {time.monotonic() - t0:.0f} s wall, "
                  f"{att.get('cpu_s', 0):.0f} CPU s", file=sys.stderr, flush=True)
    ws.update_index()
    return outcome
