"""The campaign timed end to end: a log ``reproduce`` appends to, and what it adds up to.

Every ``reproduce`` call that runs points appends to ``WS/timing.jsonl`` (one JSON object a line):
a ``start`` line (UTC, load average, cores, how many of the plan's points the store already had, the
prediction for what it runs), a ``points`` line per stage (the run folders it ran, with their ranks),
a ``load`` line a minute while it runs, and an ``end`` line (its exit status and the verdicts) when it
returns. A call that is killed leaves no ``end`` line: its session is counted
to its last line, and said so. :func:`summarise` adds the sessions up: the wall time of the sessions
(the stopped time between them is reported apart, never counted), the CPU of every point from its
run folder's record, the load, and the last verdicts. :func:`write_summary` writes it as
``timing_totals.json`` and ``timing.md`` beside the log (for ``benchmarks/results/``), and
:func:`timing_entry` is the paper folder's ``timing.json`` (the report's "measured" row), given only
for a campaign that started from an empty store and decided every claim.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import socket
import threading
from collections.abc import Iterator, Sequence
from datetime import UTC, datetime
from pathlib import Path

from ..io import atomic_write_text, write_json
from ..runfolder import RunFolder

log = logging.getLogger(__name__)

TIMING_LOG = "timing.jsonl"
SUMMARY_FILE = "timing_totals.json"
SUMMARY_MD = "timing.md"
#: Seconds between two load samples while a campaign runs.
LOAD_EVERY_S = 60.0


def _now() -> datetime:
    return datetime.now(UTC)


def _load() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:  # pragma: no cover - not on this platform
        return None


class TimingLog:
    """``WS/timing.jsonl`` of one campaign workspace: appended to, never rewritten."""

    def __init__(self, workspace: str | Path):
        self.workspace = Path(workspace)
        self.path = self.workspace / TIMING_LOG

    def append(self, event: str, **fields) -> None:
        """One line: ``{"event": event, "utc": ..., **fields}``, flushed to disk at once."""
        self.workspace.mkdir(parents=True, exist_ok=True)
        line = json.dumps({"event": event, "utc": _now().isoformat(timespec="seconds"), "pid": os.getpid(), **fields})
        with open(self.path, "a", encoding="utf-8") as f:
            f.write(line + "\n")
            f.flush()
            os.fsync(f.fileno())

    def read(self) -> list[dict]:
        """The log's lines in order (a line cut by a crash is skipped with a warning)."""
        if not self.path.exists():
            return []
        out = []
        for k, text in enumerate(self.path.read_text(encoding="utf-8").splitlines(), 1):
            try:
                out.append(json.loads(text))
            except ValueError:
                log.warning("%s:%d: not a JSON line, skipped (a write cut short?)", self.path, k)
        return out

    @contextlib.contextmanager
    def session(self, **start_fields) -> Iterator[dict]:
        """Log a ``start`` line, a ``load`` line every :data:`LOAD_EVERY_S` and, on return, an ``end`` line.

        The caller fills the yielded dict (``status``, ``verdicts``, ``summary``) for the ``end`` line;
        an exception leaves ``status`` "raised" unless the caller set it. A killed process writes no
        ``end`` line (the summary counts the session to its last line).
        """
        self.append("start", host=socket.gethostname(), load=_load(), **start_fields)
        stop = threading.Event()

        def sample():
            while not stop.wait(LOAD_EVERY_S):
                self.append("load", load=_load())

        sampler = threading.Thread(target=sample, name="timing-load", daemon=True)
        sampler.start()
        end: dict = {}
        try:
            yield end
        except BaseException as exc:
            end.setdefault("status", "raised")
            end.setdefault("error", type(exc).__name__)
            raise
        finally:
            stop.set()
            sampler.join(timeout=5)
            self.append("end", load=_load(), **end)


def _t(utc: str) -> datetime:
    return datetime.fromisoformat(utc)


def sessions(lines: Sequence[dict]) -> list[dict]:
    """The log's sessions: ``start``/``end`` UTC, ``wall_s``, ``ended`` (False: killed, counted to its last line)."""
    out: list[dict] = []
    open_: dict = {}  # by process: two calls on one workspace at once keep their own lines
    for line in lines:
        ev, pid = line.get("event"), line.get("pid")
        if ev == "start":
            if pid in open_:  # the same pid started again: its earlier session was killed
                out.append(open_.pop(pid))
            open_[pid] = {"start": line, "last": line, "end": None, "loads": [line.get("load")]}
        elif pid in open_:
            cur = open_[pid]
            cur["last"] = line
            cur["loads"].append(line.get("load"))
            if ev == "end":
                cur["end"] = line
                out.append(open_.pop(pid))
    out += open_.values()  # killed: each ends at its last line
    out.sort(key=lambda s: s["start"]["utc"])
    result = []
    for s in out:
        t0, t1 = _t(s["start"]["utc"]), _t((s["end"] or s["last"])["utc"])
        result.append(
            {
                "start": s["start"]["utc"],
                "end": (s["end"] or s["last"])["utc"],
                "wall_s": (t1 - t0).total_seconds(),
                "ended": s["end"] is not None,
                "status": (s["end"] or {}).get("status"),
                "load1": [x[0] for x in s["loads"] if x],
                "end_line": s["end"],
                "start_line": s["start"],
            }
        )
    return result


def point_costs(workspace: Path, points: Sequence[dict]) -> list[dict]:
    """Each logged point's CPU and wall from its run folder's record.

    A folder never made reads status "not started" and 0 s.
    """
    out = []
    for p in points:
        rec = RunFolder(workspace / p["digest"]).record() or {}
        attempts = rec.get("attempts") or []
        out.append(
            {
                "name": p["name"],
                "digest": p["digest"],
                "status": rec.get("status", "not started"),
                "cpu_s": float(rec.get("cpu_s") or 0.0),
                "wall_s": float(rec.get("wall_s") or 0.0),
                "attempts": len(attempts),
                "np": p.get("np", 1),
                "started": attempts[0].get("started") if attempts else None,
                "finished": attempts[-1].get("finished") if attempts else None,
            }
        )
    return out


def summarise(workspace: str | Path) -> dict:
    """What the workspace's timing log adds up to (see the module docstring); ``{}`` without a log."""
    ws = Path(workspace)
    lines = TimingLog(ws).read()
    ss = sessions(lines)
    if not ss:
        return {}
    seen: dict[str, dict] = {}
    for line in lines:  # the points each stage ran, by run folder (a resumed point is one folder)
        for p in line.get("points") or [] if line.get("event") == "points" else []:
            seen[p["digest"]] = p
    points = point_costs(ws, list(seen.values()))
    # the sessions' union (two at once count once); what lies between them is stopped time
    spans = sorted((_t(x["start"]), _t(x["end"])) for x in ss)
    merged = [list(spans[0])]
    for a, b in spans[1:]:
        if a <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    running_s = sum((b - a).total_seconds() for a, b in merged)
    stopped_s = (merged[-1][1] - merged[0][0]).total_seconds() - running_s
    loads = [x for s in ss for x in s["load1"]]
    # the end line written last decides
    last_end = next((x for x in reversed(lines) if x.get("event") == "end"), {})
    first = ss[0]
    return {
        "workspace_log": TIMING_LOG,
        "from_empty_store": first["start_line"].get("store_done") == 0,
        "cores": first["start_line"].get("cores"),
        "predicted": first["start_line"].get("predicted"),
        "sessions": [{k: s[k] for k in ("start", "end", "wall_s", "ended", "status")} for s in ss],
        "resumed": len(ss) > 1,
        "killed_sessions": sum(not s["ended"] for s in ss),
        "wall_h": running_s / 3600.0,
        "stopped_h": stopped_s / 3600.0,
        "cpu_h": sum(p["cpu_s"] for p in points) / 3600.0,
        "points": points,
        "load1": {
            "mean": sum(loads) / len(loads) if loads else None,
            "max": max(loads) if loads else None,
            "samples": len(loads),
        },
        "status": last_end.get("status"),
        "verdicts": last_end.get("verdicts"),
        "summary": last_end.get("summary"),
        "complete": bool(last_end.get("status") == 0 and last_end.get("verdicts", {}).get("undecided") == 0),
    }


def timing_entry(summary: dict, source: str) -> dict | None:
    """The paper folder's ``timing.json`` from a summary: only for a campaign from an empty store that
    decided every claim (else None: the report keeps "not yet timed")."""
    if not summary or not summary["from_empty_store"] or not summary["complete"]:
        return None
    return {
        "cpu_h": summary["cpu_h"],
        "wall_h": summary["wall_h"],
        "cores": summary["cores"],
        "source": source,
        "resumed": summary["resumed"],
        "stopped_h": summary["stopped_h"],
    }


def markdown(summary: dict) -> str:
    """The summary as a page (for ``benchmarks/results/``)."""
    if not summary:
        return "# The campaign, timed\n\nNo timing log.\n"
    pred = summary.get("predicted") or {}
    load = summary["load1"]
    lines = [
        "# The campaign, timed",
        "",
        f"- from an empty store: {'yes' if summary['from_empty_store'] else 'no'}; cores: {summary['cores']}",
        f"- predicted: {pred.get('cpu_h', float('nan')):.2f} CPU h, {pred.get('wall_h', float('nan')):.2f} h wall"
        if pred
        else "- predicted: (not logged)",
        f"- measured: **{summary['cpu_h']:.2f} CPU h, {summary['wall_h']:.2f} h wall** in "
        f"{len(summary['sessions'])} session(s)"
        + (f"; stopped between them {summary['stopped_h']:.2f} h (not counted)" if summary["resumed"] else ""),
        f"- load average (1 min) while it ran: mean {load['mean']:.2f}, max {load['max']:.2f} "
        f"({load['samples']} samples)"
        if load["samples"]
        else "- load average: no samples",
        f"- verdicts: {summary.get('summary') or '(no end line)'}",
        f"- complete (exit 0, nothing undecided): {'yes' if summary['complete'] else 'no'}",
        "",
        "| session | start (UTC) | end (UTC) | wall h | ended | status |",
        "|---:|---|---|---:|:---:|---|",
    ]
    for k, s in enumerate(summary["sessions"], 1):
        lines.append(
            f"| {k} | {s['start']} | {s['end']} | {s['wall_s'] / 3600:.2f} | "
            f"{'yes' if s['ended'] else 'no (killed; to its last line)'} | {s['status']} |"
        )
    lines += [
        "",
        "| point | ranks | status | attempts | CPU h | wall h | started | finished |",
        "|---|---:|---|---:|---:|---:|---|---|",
    ]
    for p in summary["points"]:
        lines.append(
            f"| {p['name']} | {p['np']} | {p['status']} | {p['attempts']} | {p['cpu_s'] / 3600:.2f} | "
            f"{p['wall_s'] / 3600:.2f} | {p['started'] or ''} | {p['finished'] or ''} |"
        )
    return "\n".join(lines) + "\n"


def write_summary(workspace: str | Path) -> dict:
    """Write ``timing_totals.json`` and ``timing.md`` beside the log; returns the summary."""
    ws = Path(workspace)
    summary = summarise(ws)
    if summary:
        write_json(ws / SUMMARY_FILE, summary)
        atomic_write_text(ws / SUMMARY_MD, markdown(summary))
    return summary
