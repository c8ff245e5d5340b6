"""The sweep workspace: one folder per state point, named by its scene digest (signac style).

::

    WS/
      sweep.json            index: every point (digest, name, series, params, status), the series
      points.csv            the same, one line per point
      .lock                 flock held while the index is rewritten
      <digest>/
        scene.toml          the canonical scene, written first
        .lock               flock held by the process running the point
        point.json          the point runner's record: status, reason, attempts, CPU and wall time
        sweep.log           the point runner's output
        run.json, analysis/ ...   the run folder (docs/architecture.md)
      summary.csv, figures/ results (liggghts_drum.sweep.results)

A point is *done* when ``run.json`` says ``ok`` and ``analysis/summary.json`` exists. Files are
written atomically (tmp + rename); two sweeps on one workspace never run the same point (the point
lock) and never interleave index writes (the index lock).
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import io
import json
import os
from pathlib import Path
from typing import Iterator

from ..errors import InputError
from ..io import atomic_write_text, read_json, write_json
from ..scene import load, write_identity
from .spec import Sweep

INDEX = "sweep.json"
STATUSES = ("done", "failed", "running", "interrupted", "pending")


@contextlib.contextmanager
def flock(path: Path, *, blocking: bool = True) -> Iterator[bool]:
    """Hold an exclusive ``fcntl.flock`` on ``path``; yields False if non-blocking and busy."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


def is_locked(path: Path) -> bool:
    """True when another process holds the flock on ``path``."""
    if not path.exists():
        return False
    with flock(path, blocking=False) as got:
        return not got


class Workspace:
    """A sweep workspace folder."""

    def __init__(self, root: str | Path):
        self.root = Path(root).resolve()

    def point_dir(self, digest: str) -> Path:
        return self.root / digest

    # ---- state of one point, from its files only ----------------------------------------------
    def status(self, digest: str) -> tuple[str, str]:
        """``(status, reason)``: done | failed | running | interrupted | pending."""
        d = self.point_dir(digest)
        if is_locked(d / ".lock"):
            return "running", ""
        run = read_json(d / "run.json") or {}
        point = read_json(d / "point.json") or {}
        if run.get("status") == "ok" and (d / "analysis" / "summary.json").exists():
            return "done", ""
        if point.get("status") == "failed":
            return "failed", point.get("reason", "")
        if run.get("status") == "failed":
            return "failed", run.get("reason", "")
        started = run or point or (d / "restart").is_dir() and any((d / "restart").iterdir())
        if started:
            return "interrupted", point.get("reason", "") or run.get("reason", "")
        return "pending", ""

    # ---- set-up and index ------------------------------------------------------------------------
    def prepare(self, sweep: Sweep) -> None:
        """Write every point's ``scene.toml`` (first, before anything else) and merge the index."""
        self.root.mkdir(parents=True, exist_ok=True)
        for p in sweep.points:
            d = self.point_dir(p.digest)
            saved = d / "scene.toml"
            if saved.exists():
                try:
                    same = load(saved).digest() == p.digest
                except InputError:
                    same = False
                if not same:
                    raise InputError("workspace", str(d), "a point folder holding its own scene; "
                                     "this one holds another (remove it or use another workspace)")
                continue
            d.mkdir(parents=True, exist_ok=True)
            write_identity(d, p.scene)
        series = [{"name": s.name, "swept": list(s.swept), "figures_x": s.figures_x} for s in sweep.series]
        entries = [{"digest": p.digest, "name": p.scene.name, "series": list(p.series), "params": p.params}
                   for p in sweep.points]
        self.update_index(entries, series, sweep_name=sweep.name, source=sweep.source)

    def read_index(self) -> dict:
        return read_json(self.root / INDEX) or {"points": [], "series": [], "sweeps": []}

    def update_index(self, entries: list[dict] = (), series: list[dict] = (), *, sweep_name: str | None = None,
                     source: str | None = None) -> dict:
        """Merge points and series into the index under its lock, refresh every status, write atomically."""
        with flock(self.root / ".lock"):
            index = self.read_index()
            by_digest = {e["digest"]: e for e in index["points"]}
            for e in entries:
                old = by_digest.get(e["digest"])
                if old is None:
                    by_digest[e["digest"]] = dict(e)
                else:
                    old["series"] = list(dict.fromkeys(old.get("series", []) + e["series"]))
                    old["params"] = {**e["params"], **old.get("params", {})}
            by_series = {s["name"]: s for s in index["series"]}
            by_series.update({s["name"]: s for s in series})
            sweeps = index.get("sweeps", [])
            if sweep_name and not any(s.get("name") == sweep_name for s in sweeps):
                sweeps.append({"name": sweep_name, "source": source})
            for e in by_digest.values():
                e["status"], e["reason"] = self.status(e["digest"])
            index = {"workspace": str(self.root), "sweeps": sweeps, "series": list(by_series.values()),
                     "points": list(by_digest.values())}
            write_json(self.root / INDEX, index)
            atomic_write_text(self.root / "points.csv", _points_csv(index["points"]))
        return index


def _points_csv(points: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["digest", "name", "status", "reason", "series", "params"])
    for e in points:
        w.writerow([e["digest"], e["name"], e.get("status", ""), e.get("reason", ""), ";".join(e["series"]),
                    json.dumps(e["params"], sort_keys=True)])
    return buf.getvalue()
