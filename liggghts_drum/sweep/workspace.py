"""The sweep workspace: one folder per state point, named by its scene digest (signac style).

::

    WS/
      sweep.json            index: every point (digest, name, series, params, status), the series
      points.csv            the same, one line per point
      .lock                 flock held while the index is rewritten
      <digest>/
        scene.toml          the canonical scene, written first
        .lock               the run folder's lock, held by the process running the point
        point.json          the point runner's record: status, reason, attempts, CPU and wall time
        sweep.log           the point runner's output
        run.json, analysis/ ...   the run folder (docs/architecture.md)
      summary.csv, figures/ results (liggghts_drum.sweep.results)

Each point folder is a :class:`~liggghts_drum.runfolder.RunFolder`: its identity, lock, done rule
and ``run.json`` are that class's. Files are written atomically (tmp + rename); two sweeps on one
workspace never run the same point (the run folder's lock) and never interleave index writes (the
index lock).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from ..engines import engine_for
from ..io import atomic_write_text, read_json, write_json
from ..runfolder import RunFolder, flock
from .spec import Sweep

INDEX = "sweep.json"


def settled(status: str, retry_failed: bool = False) -> bool:
    """A driver does not run a point in ``status`` (:meth:`Workspace.status`): done, or failed
    unless ``retry_failed``. The one skip rule of the sweep pool and the tradeoff study."""
    return status == "done" or (status == "failed" and not retry_failed)


class Workspace:
    """A sweep workspace folder."""

    def __init__(self, root: str | Path):
        self.root = Path(root).resolve()

    def point_dir(self, digest: str) -> Path:
        return self.root / digest

    # ---- state of one point, from its files only ----------------------------------------------
    def status(self, digest: str) -> tuple[str, str]:
        """``(status, reason)``: done | failed | running | interrupted | pending.

        The run folder's state (:meth:`RunFolder.state`), with the point runner's record
        (``point.json``) for what happened outside the run (a set-up error, an analysis failure).
        """
        d = self.point_dir(digest)
        st, why = RunFolder(d).state()
        if st in ("running", "done"):
            return st, why
        point = read_json(d / "point.json") or {}
        if point.get("status") == "failed":
            return "failed", point.get("reason", "")
        if st == "failed":
            return st, why
        if st == "pending" and point:
            return "interrupted", point.get("reason", "")
        return st, point.get("reason", "") or why

    # ---- set-up and index ------------------------------------------------------------------------
    def prepare(self, sweep: Sweep) -> None:
        """Write every point's ``scene.toml`` (first, before anything else) and merge the index."""
        self.root.mkdir(parents=True, exist_ok=True)
        for p in sweep.points:  # a new point is set up first: one that cannot be writes no scene.toml
            engine_for(p.scene).claim(p.scene, RunFolder(self.point_dir(p.digest), key="workspace"))
        series = [{"name": s.name, "swept": list(s.swept), "figures_x": s.figures_x} for s in sweep.series]
        entries = [
            {"digest": p.digest, "name": p.scene.name, "series": list(p.series), "params": p.params}
            for p in sweep.points
        ]
        self.update_index(entries, series, sweep_name=sweep.name, source=sweep.source)

    def read_index(self) -> dict:
        return read_json(self.root / INDEX) or {"points": [], "series": [], "sweeps": []}

    def update_index(
        self,
        entries: list[dict] = (),
        series: list[dict] = (),
        *,
        sweep_name: str | None = None,
        source: str | None = None,
    ) -> dict:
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
            index = {
                "workspace": str(self.root),
                "sweeps": sweeps,
                "series": list(by_series.values()),
                "points": list(by_digest.values()),
            }
            write_json(self.root / INDEX, index)
            atomic_write_text(self.root / "points.csv", _points_csv(index["points"]))
        return index


def _points_csv(points: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["digest", "name", "status", "reason", "series", "params"])
    for e in points:
        w.writerow(
            [
                e["digest"],
                e["name"],
                e.get("status", ""),
                e.get("reason", ""),
                ";".join(e["series"]),
                json.dumps(e["params"], sort_keys=True),
            ]
        )
    return buf.getvalue()
