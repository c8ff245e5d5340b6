"""Cross-validation of the LIGGGHTS decks, the numpy engine and closed forms (docs/crosscheck.md).

Levels: 1 single contacts against closed forms (:mod:`.closed`, :mod:`.clump`), 2 trajectories of
the same initial state (:mod:`.trajectory`), 3 drum statistics (:mod:`.statistics`); and the
stability scan over dt/t_col, stiffness and damping (:mod:`.stability`).

Entry point: :func:`run_crosscheck` (``python -m liggghts_drum crosscheck``).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

from ..io import write_json
from .common import FAIL, KNOWN, KNOWN_LIMITS, Record, exit_status, mark_known, regressions

__all__ = ["KNOWN_LIMITS", "Record", "exit_status", "format_table", "run_crosscheck"]


def _level1(out: Path, quick: bool) -> list[Record]:
    from .closed import head_on_records, oblique_records, rotating_wall_records
    from .clump import clump_records

    recs = head_on_records(out, wall=False) + head_on_records(out, wall=True)
    recs += oblique_records(out, "sliding") + oblique_records(out, "sticking")
    recs += rotating_wall_records(out)
    recs += clump_records(out)
    return recs


def _levels(quick: bool):
    from . import stability, statistics, trajectory

    return [
        ("level 1: closed forms", _level1),
        ("level 2: trajectories", trajectory.records),
        ("level 3: drum statistics", statistics.records),
        ("stability", stability.records),
    ]


def run_crosscheck(
    out_dir: str | Path, *, quick: bool = False, levels: tuple[int, ...] | None = None, echo=print
) -> dict:
    """Run the cross-check set into ``out_dir``; write ``crosscheck.json``; return its content.

    ``levels`` selects parts (1, 2, 3, 4 = stability); default all.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    records: list[Record] = []
    timings = {}
    for k, (title, fn) in enumerate(_levels(quick), start=1):
        if levels and k not in levels:
            continue
        t0 = time.monotonic()
        echo(f"# {title} ...")
        part = mark_known([r.judge() for r in fn(out / f"level{k}", quick)])
        timings[title] = time.monotonic() - t0
        records += part
        echo(format_table(part))
    result = {
        "quick": quick,
        "n_records": len(records),
        "n_failed": len(regressions(records)),
        "n_known_limits": sum(r.verdict == KNOWN for r in records),
        "exit_status": exit_status(records),
        "seconds": timings,
        "records": [r.to_dict() for r in records],
        "figures": sorted(str(p.relative_to(out)) for p in out.rglob("*.png")),
    }
    write_json(out / "crosscheck.json", result)
    return result


def _num(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float) and not math.isfinite(v):
        return "failed"
    return f"{v:.6g}"


def format_table(records: list[Record]) -> str:
    """The table: case, quantity, LIGGGHTS, numpy, closed form, tolerance, verdict."""
    head = ("case", "quantity", "LIGGGHTS", "numpy", "closed form", "tolerance", "verdict")
    rows = [head]
    for r in records:
        tol = "-" if r.tolerance is None else (f"{r.tolerance:.3g}" + (" rel" if r.relative else " abs"))
        rows.append((r.case, r.quantity, _num(r.liggghts), _num(r.numpy), _num(r.closed_form), tol, r.verdict))
    widths = [max(len(row[i]) for row in rows) for i in range(len(head))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    for r in records:
        if r.verdict in (FAIL, KNOWN) and r.detail:
            lines.append(f"  {r.verdict} {r.case} / {r.quantity}: {r.detail}")
    return "\n".join(lines)


def command(output: str | Path, *, quick: bool = False, levels=None) -> int:
    """``python -m liggghts_drum crosscheck``: run, print the tables; the exit status is :func:`exit_status`'s.

    0 when every record is pass, info, unstable or a documented known limit (:data:`KNOWN_LIMITS`),
    1 on a regression (a FAIL no known limit covers).
    """
    result = run_crosscheck(output, quick=quick, levels=tuple(levels) if levels else None)
    print(
        f"crosscheck: {result['n_records']} records, {result['n_failed']} failed, "
        f"{result['n_known_limits']} known limits (docs/crosscheck.md#known-limits); "
        f"wrote {Path(output) / 'crosscheck.json'} and {len(result['figures'])} figures"
    )
    return result["exit_status"]
