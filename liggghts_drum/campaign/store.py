"""Committed results: the analysis of a finished campaign point, kept in the repository.

Run folders (dumps, restarts) do not outlive the machine they ran on; a campaign is longer than one
session. So each finished point's analysis is *published* into a results store, by default
``reference/third2010/results/<point>/``, and committed:

```
<point>/
  record.json     point name, scene digest as run, the paper scene's digest, the model used
                  (``as written`` or a reduced model with its overrides and adequacy evidence),
                  cost (CPU s, wall s, particle-steps, ranks), versions; no absolute paths
  scene.toml      the scene as run (the folder's identity)
  summary.json    analysis summary (dump paths made relative)
  profile.csv     TVP and spin profile with block errors
  wall_arc.csv    the other analysis tables of :data:`TABLES`, when the analysis wrote them
                  (the wall layer along the arc, :mod:`liggghts_drum.analysis.wall_arc`)
  figures/        the analysis figures: each *.png and the *.svg beside it
```

A published point whose scene digest matches the scene a campaign would run is **done**: the
campaign does not run it again, and ``check`` / the report read it like a run folder. The
"done" rule of a published point lives here and nowhere else (:func:`is_published`,
:func:`matches`; with a model record also the model's name and settings, :func:`same_model`).
The slip map (:mod:`liggghts_drum.slipmap`) keeps its points in a store of the same layout
(``reference/slipmap/results``); both it and ``reproduce`` publish their points as they finish by
:func:`publishing`.
"""

from __future__ import annotations

import logging
import os
import re
import shutil
import threading
from collections.abc import Callable, Iterable
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..analysis.bounds import guard
from ..analysis.io import PROFILE_CSV, SUMMARY_JSON, WALL_ARC_CSV, AnalysisFolder
from ..errors import InputError
from ..io import atomic_write_text, read_json, write_json
from ..runfolder import RUN_JSON, RunFolder
from ..runfolder import SUMMARY as RUN_SUMMARY
from ..scene import SCENE_FILE, Scene, derive, dumps_toml, from_dict, load
from ..selection import AS_WRITTEN, as_written, model_name

log = logging.getLogger(__name__)

RECORD = "record.json"
SUMMARY = SUMMARY_JSON
PROFILE = PROFILE_CSV
FIGURES = "figures"
#: The analysis tables published beside ``profile.csv`` when the analysis wrote them (an older
#: analysis did not: its entries lack them). None holds a path, so they are copied as they are.
TABLES = (WALL_ARC_CSV,)
#: run.json keys that are machine-specific and never published.
_PRIVATE = ("host", "user", "command")


@dataclass(frozen=True)
class Published:
    """One published point: its folder, record, scene as run, summary, profile path and other tables.

    ``tables``: the entry's tables of :data:`TABLES` by file name (only those it holds).
    """

    path: Path
    record: dict
    scene: Scene
    summary: dict | None
    profile: Path | None
    tables: dict[str, Path] = field(default_factory=dict)

    @property
    def wall_arc(self) -> Path | None:
        """``wall_arc.csv`` (the wall layer along the arc), None when the entry has none."""
        return self.tables.get(WALL_ARC_CSV)

    @property
    def name(self) -> str:
        return self.record["point"]

    @property
    def digest(self) -> str:
        return self.record["scene_digest"]

    @property
    def model(self) -> dict:
        return self.record.get("model") or {"name": AS_WRITTEN}


def _relative(value: Any, roots: list[str], folder: str | None = None) -> Any:
    """``value`` with every absolute path below one of ``roots`` made relative (recursively).

    ``folder``: the run folder's own name; an absolute path through a folder of that name that is
    none of ``roots`` (the folder was moved or copied since its analysis was written) is made
    relative to it too, so no machine path is ever published.
    """
    if isinstance(value, dict):
        return {k: _relative(v, roots, folder) for k, v in value.items()}
    if isinstance(value, list):
        return [_relative(v, roots, folder) for v in value]
    if isinstance(value, str):
        for root in roots:
            if root and root in value:
                value = value.replace(root.rstrip("/") + "/", "").replace(root, ".")
        if folder:
            through = re.compile(r"(?<!\S)/(?:[^\s/]+/)*" + re.escape(folder) + r"(/|(?=\s|$))")
            value = through.sub(lambda m: "" if m.group(1) else ".", value)
    return value


def publish(
    run_dir: str | Path,
    store: str | Path,
    point: str,
    *,
    paper_scene: Scene,
    model: dict | None = None,
    extra: dict | None = None,
) -> Path:
    """Copy a finished run folder's analysis into ``store/point`` and write its record.

    Parameters
    ----------
    run_dir : path
        A run folder whose ``run.json`` says ``ok`` and which holds ``analysis/summary.json``.
    store : path
        The results store (e.g. ``reference/third2010/results``).
    point : str
        The campaign point's name (the paper scene's name).
    paper_scene : Scene
        The point as the paper states it; its digest is recorded so a reduced model is never
        mistaken for the scene as written.
    model : dict, optional
        The model used (``{"name": ..., "overrides": ..., "adequacy": ...}``); default as written.

    Returns
    -------
    Path
        The published folder. An existing folder of the same point is replaced only as a whole
        (written beside it, then renamed), so a reader never sees a half-published point.
    """
    run_dir, store = Path(run_dir), Path(store)
    folder = RunFolder(run_dir)
    run = folder.record()
    if not run or run.get("status") != "ok":
        raise InputError("publish", str(run_dir), "a finished run folder (run.json status ok)")
    summary = read_json(folder.summary_file)
    if summary is None:
        raise InputError("publish", str(run_dir), f"a run folder with {RUN_SUMMARY}")
    scene = folder.saved_scene()
    roots = [str(run_dir.resolve()), str(run_dir), str(Path.cwd())]
    record = {
        "point": point,
        "scene_digest": scene.digest(),
        "paper_digest": paper_scene.digest(),
        "model": model or {"name": AS_WRITTEN},
        "engine": run.get("engine"),
        "np": run.get("np", 1),
        "cost": {k: run.get(k) for k in ("cpu_s", "wall_s", "particle_steps")},
        "versions": {k: run.get(k) for k in ("liggghts_version", "liggghts_drum_version")},
        "started": run.get("started"),
        "attempts": len(run.get("attempts") or []) or None,
        "derived": run.get("derived"),
        "model_selection": run.get("model_selection"),
        **(extra or {}),
    }
    record = _relative({k: v for k, v in record.items() if k not in _PRIVATE}, roots, run_dir.resolve().name)
    analysis = AnalysisFolder(folder.analysis_dir)
    prof = analysis.profile_file
    dest = write_point(
        store,
        point,
        scene=scene,
        summary=_relative(summary, roots, run_dir.resolve().name),
        record=record,
        profile=prof if prof.exists() else None,
        figures=figure_files(analysis.path),
        tables=table_files(analysis.path),
    )
    log.info("published %s (%s, model %s) to %s", point, record["scene_digest"], record["model"].get("name"), dest)
    return dest


def figure_files(folder: str | Path) -> list[Path]:
    """The figures of an analysis folder to publish: every ``*.png`` and the ``.svg`` beside it, if any.

    The figure style (:mod:`liggghts_drum.figstyle`) writes both; the SVG is the one to edit or
    scale, the PNG the one a page shows.
    """
    out = []
    for png in sorted(Path(folder).glob("*.png")):
        svg = png.with_suffix(".svg")
        out += [png, svg] if svg.exists() else [png]
    return out


def table_files(folder: str | Path) -> list[Path]:
    """The tables of :data:`TABLES` that the analysis folder holds, in that order."""
    return [Path(folder) / t for t in TABLES if (Path(folder) / t).is_file()]


def write_point(
    store: str | Path,
    point: str,
    *,
    scene: Scene,
    summary: dict,
    record: dict,
    profile: Path | None,
    figures: list[Path],
    tables: Iterable[Path] = (),
) -> Path:
    """Write one published point (see the module docstring) as a whole: beside, then renamed.

    ``tables``: the analysis tables to publish beside ``profile.csv`` (:func:`table_files`).
    """
    store = Path(store)
    dest = store / point
    tmp = store / f".{point}.publishing"
    if tmp.exists():
        shutil.rmtree(tmp)
    (tmp / FIGURES).mkdir(parents=True)
    atomic_write_text(tmp / SCENE_FILE, dumps_toml(scene))
    write_json(tmp / SUMMARY, summary)
    if profile is not None:
        shutil.copy2(profile, tmp / PROFILE)
    for table in tables:
        shutil.copy2(table, tmp / Path(table).name)
    for fig in figures:
        shutil.copy2(fig, tmp / FIGURES / Path(fig).name)
    write_json(tmp / RECORD, {**record, "point": point, "scene_digest": scene.digest()})
    if dest.exists():
        old = store / f".{point}.replaced"
        if old.exists():
            shutil.rmtree(old)
        dest.rename(old)
        tmp.rename(dest)
        shutil.rmtree(old)
    else:
        tmp.rename(dest)
    return dest


def refresh_model(store: str | Path, point: str, model: dict, record: dict | None = None) -> bool:
    """Give a published point the current evidence for the model it ran (same name and settings).

    The evidence (bias, bound per claim) belongs to the study, not the run: when a study is re-run
    or a claim reads a new quantity, the point's record follows without re-running it. Returns
    whether the record changed; a point published with another model is left alone. ``record``:
    the entry's ``record.json`` as the caller read it (default: read here).
    """
    folder = Path(store) / point
    record = read_json(folder / RECORD) if record is None else record
    if not record:
        return False
    old = record.get("model") or {}
    if model_name(model) == AS_WRITTEN:
        return False  # no evidence to refresh; keep how it came (adopted, escalated)
    same = old.get("name") == model.get("name") and old.get("params") == model.get("params")
    if not same or old == model:
        return False
    write_json(folder / RECORD, {**record, "model": model})
    log.info("%s: model evidence refreshed (%s)", point, model.get("name"))
    return True


def read_point(folder: str | Path) -> Published | None:
    """The published point in ``folder``, or None when it is not one, or not a whole one.

    The one reader of a store entry, so the owner of its done rule's other half: a point is
    published only when its ``record.json``, its scene and its ``summary.json`` all read. An entry
    with any of them truncated, corrupt or missing is named in a warning and read as not published:
    the campaign runs (or republishes) it again, ``check`` and the report count it as not run, never
    as a result without values. A folder without ``record.json`` is not an entry (silent). The
    summary is read through the physical bounds (:func:`liggghts_drum.analysis.bounds.guard`): a
    value an older analysis wrote out of bounds reads NaN with its reason, and is warned about.
    """
    folder = Path(folder)
    if not os.path.lexists(folder / RECORD):  # lexists: a link to nowhere is a broken entry, named
        return None
    record = read_json(folder / RECORD)  # a broken one is named there
    if record is None:
        return None
    if "point" not in record or "scene_digest" not in record:
        log.warning("%s: not a published point's record (no point or scene_digest); not published", folder / RECORD)
        return None
    try:
        scene = load(folder / SCENE_FILE) if (folder / SCENE_FILE).exists() else from_dict(record["scene"])
    except (InputError, KeyError) as exc:
        log.warning("%s: unreadable scene (%s); not published", folder / SCENE_FILE, exc)
        return None
    if scene.digest() != record["scene_digest"]:
        log.warning("%s: scene.toml does not match the record's digest; not published", folder)
        return None
    summary = read_json(folder / SUMMARY)
    if summary is None:
        if not (folder / SUMMARY).exists():
            log.warning("%s: missing; the point is not published", folder / SUMMARY)
        return None
    # an entry analysed before the bounds guard: its impossible numbers are NaN with a reason here too
    summary, _ = guard(summary, where=str(folder / SUMMARY))
    prof = folder / PROFILE
    tables = {t.name: t for t in table_files(folder)}
    return Published(folder, record, scene, summary, prof if prof.exists() else None, tables)


def read_store(store: str | Path) -> dict[str, Published | None]:
    """Every entry folder of ``store`` read once, by folder name, in name order (None: not published).

    The one scan of a store (:func:`load_store`, :class:`~liggghts_drum.campaign.reproduce.Campaign`).
    """
    store = Path(store)
    if not store.is_dir():
        return {}
    return {
        folder.name: read_point(folder)
        for folder in sorted(p for p in store.iterdir() if p.is_dir() and not p.name.startswith("."))
    }


def by_point(entries: dict[str, Published | None]) -> dict[str, Published]:
    """The published points of :func:`read_store`'s entries, by point name (the record's)."""
    return {pub.name: pub for pub in entries.values() if pub is not None}


def load_store(store: str | Path) -> dict[str, Published]:
    """Every published point below ``store``, by point name (an empty dict if there is none)."""
    return by_point(read_store(store))


class Store:
    """A results store read once: its entries by folder name (:func:`read_store`), each read again
    only when told (:meth:`refresh`, after a publish changed it).

    What the campaign (:class:`~liggghts_drum.campaign.reproduce.Campaign`) and the slip map ask
    instead of reading an entry each time they need it. The done rule is :func:`matches` of the entry
    as read (:meth:`is_published`), as :func:`is_published` is of the entry on disk.

    Parameters
    ----------
    path : path
        The store (need not exist: then it has no entries).
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.entries: dict[str, Published | None] = read_store(self.path)
        self._published: dict[str, Published] | None = None

    def __repr__(self) -> str:
        return f"Store({str(self.path)!r})"

    @classmethod
    def of(cls, store: str | Path | Store | None) -> Store | None:
        """``store`` itself when it is a Store (read already), a Store of the path, or None."""
        return store if isinstance(store, Store) or store is None else cls(store)

    @property
    def published(self) -> dict[str, Published]:
        """The published points by point name (:func:`by_point` of the entries as read)."""
        if self._published is None:
            self._published = by_point(self.entries)
        return self._published

    def entry(self, point: str) -> Published | None:
        """The entry ``store/point`` as read (None: none, or not a whole one)."""
        return self.entries.get(point)

    def refresh(self, points: Iterable[str] | None = None) -> None:
        """Read again the entries ``points`` (a publish changed them; None: the whole store)."""
        if points is None:
            self.entries = read_store(self.path)
        else:
            for name in points:
                self.entries[name] = read_point(self.path / name)
            self.entries = dict(sorted(self.entries.items()))
        self._published = None

    def is_published(self, point: str, scene: Scene, model: dict | None = None) -> bool:
        """The done rule (:func:`matches`) of the entry ``point`` as read."""
        return matches(self.entry(point), scene, model)

    def as_written_in(self, point: str, written: Scene) -> dict | None:
        """:func:`as_written_of` the entry ``point`` as read."""
        return as_written_of(self.entry(point), written)


def same_model(a: dict | None, b: dict | None) -> bool:
    """Two model records name the same model: the same name and settings (the evidence may differ)."""
    return model_name(a) == model_name(b) and (a or {}).get("params") == (b or {}).get("params")


def rank_free_digest(scene: Scene) -> str:
    """``scene``'s digest on one MPI rank: how many ranks ran a point is not what it is."""
    return scene.on_ranks(1).digest()


def matches(pub: Published | None, scene: Scene, model: dict | None = None) -> bool:
    """``pub`` holds exactly ``scene`` as run (digest, whatever the MPI ranks of either: ``reproduce
    --np`` may run a point on two), and, when ``model`` is given, that model."""
    if pub is None or not (model is None or same_model(pub.model, model)):
        return False
    return pub.digest == scene.digest() or rank_free_digest(pub.scene) == rank_free_digest(scene)


def is_published(store: str | Path, point: str, scene: Scene, model: dict | None = None) -> bool:
    """The done rule: ``point`` is published with exactly this scene (digest) as run (and ``model``)."""
    return matches(read_point(Path(store) / point), scene, model)


def as_written_of(pub: Published | None, written: Scene) -> dict | None:
    """The model record of a point whose entry ``pub`` holds its scene *as written*, else None.

    The campaign's and the slip map's rule: a reduced model adds nothing to the scene as written,
    so such a point is planned as that publication whatever model newer evidence would choose.
    """
    return as_written("published as written") if matches(pub, written) else None


def as_written_in(store: str | Path, point: str, written: Scene) -> dict | None:
    """:func:`as_written_of` the entry ``store/point``."""
    return as_written_of(read_point(Path(store) / point), written)


@dataclass(frozen=True)
class Finished:
    """A run folder that is published as ``name`` once it is done (the arguments of :func:`publish`)."""

    name: str
    run_dir: Path
    paper_scene: Scene
    model: dict | None = None
    extra: dict | None = None


def publish_finished(candidates: Iterable[Finished], store: str | Path, published: set[str]) -> list[str]:
    """Publish every candidate whose run folder is done and not in ``store`` with its scene and model yet.

    ``published`` (updated) names the points published or found published already; a folder still
    locked (its run or analysis under way) waits. Returns the names published now.
    """
    from ..runfolder import RunFolder

    new = []
    for c in candidates:
        folder = RunFolder(c.run_dir)
        if c.name in published or folder.state()[0] != "done":
            continue
        try:
            if not is_published(store, c.name, folder.saved_scene(), c.model):
                publish(c.run_dir, store, c.name, paper_scene=c.paper_scene, model=c.model, extra=c.extra)
                new.append(c.name)
        except InputError as exc:  # e.g. analysed but not averaged: left for the table to say
            log.warning("%s: not published (%s)", c.name, exc)
            continue
        published.add(c.name)
    return new


@contextmanager
def publishing(candidates: Callable[[], Iterable[Finished]], store: str | Path, *, poll_s: float = 30.0):
    """While the block runs, publish each candidate the moment it is done (every ``poll_s``), then once more.

    Yields the set of names published (or found published) so far; a watcher thread does the work,
    so a long sweep inside the block loses at most ``poll_s`` of publishing if the machine goes.
    """
    published: set[str] = set()
    stop = threading.Event()

    def watch():
        while not stop.wait(poll_s):
            for name in publish_finished(candidates(), store, published):
                log.info("%s finished and published to %s", name, store)

    watcher = threading.Thread(target=watch, name="store-publish", daemon=True)
    watcher.start()
    try:
        yield published
    finally:
        stop.set()
        watcher.join()
        for name in publish_finished(candidates(), store, published):
            log.info("%s published to %s", name, store)


__all__ = [
    "Finished",
    "Published",
    "Store",
    "as_written_in",
    "as_written_of",
    "by_point",
    "is_published",
    "matches",
    "publish_finished",
    "publishing",
    "same_model",
    "load_store",
    "read_store",
    "publish",
    "as_run_folder",
    "figure_files",
    "table_files",
    "TABLES",
    "publish_saved",
    "rank_free_digest",
    "read_point",
    "write_point",
]


def publish_saved(
    folder: str | Path,
    store: str | Path,
    point: str,
    *,
    scene: Scene,
    paper_scene: Scene,
    cost: dict,
    note: str,
    rpm: float | None = None,
) -> Path:
    """Publish an analysis saved without its run folder (``summary.json``, ``profile.csv``, figures).

    For results committed before the store existed (``docs/third2010_runs/``): the scene is the
    one the run used (given, since the run folder is gone), the cost as documented. Analyses that
    only need the profile (the paper's Fig. 4 procedure) are recomputed from ``profile.csv``.
    """
    from ..analysis.fits import paper_procedure_from_profile

    folder = Path(folder)
    summary = read_json(folder / SUMMARY)
    if summary is None:
        raise InputError("publish", str(folder), f"a folder holding {SUMMARY}")
    prof = folder / PROFILE
    if prof.exists() and "paper_procedure" not in (summary.get("nakagawa") or {}):
        summary.setdefault("nakagawa", {})["paper_procedure"] = paper_procedure_from_profile(
            prof, rpm if rpm is not None else scene.drum.rpm
        )
    record = {
        "paper_digest": paper_scene.digest(),
        "model": {"name": AS_WRITTEN},
        "engine": scene.engine.name,
        "np": scene.engine.np,
        "cost": cost,
        "note": note,
    }
    figs = figure_files(folder)
    return write_point(
        store,
        point,
        scene=scene,
        summary=summary,
        record=record,
        profile=prof if prof.exists() else None,
        figures=figs,
        tables=table_files(folder),
    )


def as_run_folder(pub: Published, dest: str | Path) -> Path:
    """A run-folder view of a published point (``run.json`` ok, ``analysis/``) for tools that read run folders.

    The tradeoff study adopts finished runs by folder; a point whose run folder is gone (only its
    analysis is committed) becomes one again this way. No dumps: it can be compared, not re-analysed.
    """
    dest = Path(dest)
    analysis = RunFolder(dest).analysis_dir
    analysis.mkdir(parents=True, exist_ok=True)
    atomic_write_text(dest / SCENE_FILE, dumps_toml(pub.scene))
    if pub.summary is not None:
        write_json(analysis / SUMMARY, pub.summary)
    if pub.profile is not None:
        shutil.copy2(pub.profile, analysis / PROFILE)
    for table in pub.tables.values():
        shutil.copy2(table, analysis / table.name)
    cost = pub.record.get("cost") or {}
    d = derive(pub.scene)
    write_json(
        dest / RUN_JSON,
        {
            "status": "ok",
            "engine": pub.record.get("engine") or pub.scene.engine.name,
            "scene": pub.scene.to_dict(),
            "scene_digest": pub.digest,
            "derived": pub.record.get("derived") or d.to_dict(),
            "np": pub.record.get("np", 1),
            "cpu_s": cost.get("cpu_s"),
            "wall_s": cost.get("wall_s"),
            "particle_steps": cost.get("particle_steps") or float(d.total_steps) * d.n_particles,
            "published_from": pub.path.name,
            **{k: v for k, v in (pub.record.get("versions") or {}).items()},
        },
    )
    return dest
