"""The slip map's committed results: a results store of the campaign's layout (:mod:`liggghts_drum.campaign.store`).

A workspace under ``runs/`` does not outlive the machine; the analysis of each finished point does,
once it is published into the store and committed (default ``reference/slipmap/results/<point>/``
for the committed full map, none for other maps unless ``--store DIR``):

* :func:`candidates`: the map's finished points as the workspace holds them, from its folders
  alone (``sweep.json``, each point's ``scene.toml``, ``run.json``, ``analysis/``,
  ``model_selection.json``, ``point.json``), so a workspace made by older code publishes too;
* a point published with the scene the plan runs and its model is **done**
  (:func:`liggghts_drum.campaign.store.matches`, the one rule, of the entry as the map's
  :class:`~liggghts_drum.campaign.store.Store` read it): not run again;
* :func:`settled`: a point published *as written* is done whatever model the plan would choose
  now (the campaign's rule: a reduced model adds nothing to the scene as written);
* :func:`result`: what the table shows for a point, from the workspace when it is done there, else
  from the store, so the map re-renders from the store alone (no dumps, no runs) in seconds.
"""

from __future__ import annotations

import logging
from pathlib import Path

from .. import data
from ..analysis.io import AnalysisFolder
from ..campaign.store import Finished, Store, matches
from ..io import read_json
from ..runfolder import RunFolder
from ..workflow import MODEL_SELECTION

log = logging.getLogger(__name__)

__all__ = ["RESULTS", "candidates", "default_store", "result", "settled"]

#: The full map's store, beside its sweep file (``reference/slipmap/results``).
RESULTS = "results"


def default_store(map_path: str | Path) -> Path | None:
    """``reference/slipmap/results`` for the committed full map in a clone, else None (no store)."""
    full = Path(data.slipmap_sweep(False)).resolve()
    if Path(map_path).resolve() != full:
        return None
    if not data.in_checkout():
        log.info("slipmap: an installed package keeps no results store; --store DIR to keep them")
        return None
    return full.parent / RESULTS


def _finished(ws, digest: str, point) -> Finished:
    folder = ws.point_dir(digest)
    pj = read_json(folder / "point.json") or {}
    extra = {
        "map_point": {"series": list(point.series), "digest_planned": point.digest},
        "cpu_s_total": pj.get("cpu_s_total"),
        "wall_s_total": pj.get("wall_s_total"),
    }
    model = read_json(folder / MODEL_SELECTION) or point.model  # what ran, as the run recorded it
    return Finished(point.name, folder, point.written, model=model, extra=extra)


def candidates(ws, points, *, planned_only: bool = True) -> list[Finished]:
    """The map's points the workspace has finished, to publish under their names.

    ``planned_only``: only the folder of the scene the plan runs (a run in progress). Else any
    finished folder of the workspace index under a point's name (``--publish-only`` on a workspace
    made by other code), the plan's own folder first when it is finished too.
    """
    by_name = {p.name: p for p in points}
    found: dict[str, tuple[str, object]] = {}
    digests = [(p.digest, p) for p in points]
    if not planned_only:
        digests += [(e["digest"], by_name[e["name"]]) for e in ws.read_index()["points"] if e.get("name") in by_name]
    for digest, p in digests:
        if p.name in found or RunFolder(ws.point_dir(digest)).state()[0] != "done":
            continue
        if digest != p.digest:
            log.warning(
                "%s: the finished folder %s is not the scene this plan runs (%s); published, it does "
                "not count as done for this plan",
                p.name,
                digest,
                p.digest,
            )
        found[p.name] = (digest, p)
    return [_finished(ws, d, p) for d, p in found.values()]


def result(ws, point, store: str | Path | Store | None) -> dict:
    """What the map shows for ``point``: status, summary, CPU s, its tables and where they came from.

    ``source``: ``workspace`` (done there), ``store`` (published with the planned scene and model),
    else empty (the workspace's status: pending, running, failed, ...). ``wall_arc``: the point's
    ``wall_arc.csv`` from the same source, None when its analysis has none (older code). ``store``:
    the results store as read (:class:`~liggghts_drum.campaign.store.Store`), or its path.
    """
    folder = ws.point_dir(point.digest)
    status = ws.status(point.digest)[0] if folder.exists() else "pending"
    if status == "done":
        run = RunFolder(folder)
        pj = read_json(folder / "point.json") or {}
        cpu = pj.get("cpu_s_total", (run.record() or {}).get("cpu_s"))
        arc = AnalysisFolder(run.analysis_dir).wall_arc_file
        return {
            "status": status,
            "summary": read_json(run.summary_file) or {},
            "cpu_s": cpu,
            "source": "workspace",
            "wall_arc": arc if arc.is_file() else None,
        }
    store = Store.of(store)
    pub = store.entry(point.name) if store is not None else None
    if matches(pub, point.scene, point.model):
        cpu = pub.record.get("cpu_s_total") or (pub.record.get("cost") or {}).get("cpu_s")
        return {
            "status": "done",
            "summary": pub.summary or {},
            "cpu_s": cpu,
            "source": "store",
            "wall_arc": pub.wall_arc,
        }
    if pub is not None:
        log.warning(
            "%s: the store holds another scene or model (%s), not this plan's (%s)",
            point.name,
            pub.digest,
            point.digest,
        )
    return {"status": status, "summary": {}, "cpu_s": None, "source": "", "wall_arc": None}


def settled(points, store: str | Path | Store | None) -> list:
    """``points`` with each point whose scene as written is in ``store`` planned as that publication.

    Newer evidence can make the plan choose a reduced model for a point published as written (the
    transfer study found one for ``f0.4_mu0.3``); without this the map would run it again for a
    less accurate answer than it holds.
    """
    import dataclasses

    if store is None:
        return list(points)
    store = Store.of(store)
    out = []
    for p in points:
        published = store.as_written_in(p.name, p.written) if p.scene.digest() != p.written.digest() else None
        out.append(dataclasses.replace(p, scene=p.written, model=published) if published else p)
    return out


def done_in_store(store: str | Path | Store | None, point) -> bool:
    """The point is published with the scene the plan runs and its model (the store's done rule, of
    the entry as read)."""
    return store is not None and Store.of(store).is_published(point.name, point.scene, point.model)
