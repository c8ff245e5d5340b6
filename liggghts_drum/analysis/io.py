"""The analysis folder: its file names, and the one reader and writer of each file.

An analysis writes one folder (a run folder's ``analysis/``, :attr:`~liggghts_drum.runfolder.RunFolder.analysis_dir`,
or ``analyze -o``)::

    summary.json     the summary (:data:`SUMMARY_JSON`; its name is the run folder's, whose done rule reads it)
    profile.csv      the TVP and spin profile along A-B (:data:`PROFILE_COLUMNS`)
    timeseries.csv   θ(t), ω_bed(t) and the particle count per frame
    wall_arc.csv     the wall layer along the arc (:data:`~.wall_arc.WALL_ARC_COLUMNS`)
    snapshot.npz     the last frame's cross-section, for its figure
    *.png, *.svg     the figures (:mod:`liggghts_drum.plots`, which reads through :class:`AnalysisFolder`)

Every other module names these files through :class:`AnalysisFolder` (or the constants here) and
reads them with its readers. Every write is atomic (a temporary file in the folder, then
``os.replace``): a reader sees the old file or the new one, and a write that fails leaves the old
file as it was. The tables are CSV, floats to 9 significant digits, an empty cell for NaN;
:func:`table_columns` is what a reader of the file gets back, so figures drawn from results in
memory are drawn from the same numbers as figures drawn from the folder.
"""

from __future__ import annotations

import csv
import io as _io
import math
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io import atomic_write, atomic_write_text, read_json, write_json
from ..runfolder import SUMMARY_JSON

__all__ = [
    "PROFILE_COLUMNS",
    "PROFILE_CSV",
    "SNAPSHOT_NPZ",
    "SUMMARY_JSON",
    "TIMESERIES_CSV",
    "WALL_ARC_CSV",
    "AnalysisFolder",
    "jsonable",
    "read_rows",
    "read_table",
    "table_columns",
    "table_text",
    "write_table",
]

PROFILE_CSV = "profile.csv"
TIMESERIES_CSV = "timeseries.csv"
WALL_ARC_CSV = "wall_arc.csv"
SNAPSHOT_NPZ = "snapshot.npz"

#: The columns of ``profile.csv``: one row per slice along A-B.
PROFILE_COLUMNS = ("r_m", "v_t_mps", "v_t_err_mps", "spin_radps", "spin_err_radps", "count")


def jsonable(obj):
    """``obj`` with numpy values as Python ones and non-finite floats as None (``summary.json``'s form)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return None if not math.isfinite(float(obj)) else float(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def _cell(v) -> str:
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.9g}"
    return str(v)


def table_text(header, rows) -> str:
    """The CSV text of a table (floats to 9 significant digits, NaN as an empty cell)."""
    buf = _io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(header)
    for row in rows:
        w.writerow([_cell(v) for v in row])
    return buf.getvalue()


def _parse(text: str) -> dict[str, np.ndarray]:
    rows = list(csv.reader(_io.StringIO(text, newline="")))
    head, body = rows[0], rows[1:]
    return {h: np.array([float(r[i]) if r[i] != "" else np.nan for r in body]) for i, h in enumerate(head)}


def table_columns(header, rows) -> dict[str, np.ndarray]:
    """The table as a reader of its file gets it: one float array per column (empty cell: NaN)."""
    return _parse(table_text(header, rows))


def read_table(path) -> dict[str, np.ndarray]:
    """An analysis table (``profile.csv``, ``timeseries.csv``, ``wall_arc.csv``) as arrays, empty cells NaN.

    The one reader of the analysis's tables.
    """
    with open(path, newline="") as fh:
        return _parse(fh.read())


def read_rows(path) -> list[dict[str, float]]:
    """An analysis table as one ``{column: value}`` per row (:func:`read_table`'s numbers)."""
    cols = read_table(path)
    n = len(next(iter(cols.values()), ()))
    return [{k: float(v[i]) for k, v in cols.items()} for i in range(n)]


def write_table(path, header, rows) -> Path:
    """Write a table atomically (:func:`table_text`)."""
    return atomic_write_text(path, table_text(header, rows))


class AnalysisFolder:
    """One analysis folder's files (signac-``Job`` style: the folder owns its names).

    Parameters
    ----------
    path : path
        The folder (a run folder's ``analysis/`` or ``analyze -o``); need not exist yet.
    """

    def __init__(self, path):
        self.path = Path(path)

    def __repr__(self) -> str:
        return f"AnalysisFolder({str(self.path)!r})"

    # ---- names
    @property
    def summary_file(self) -> Path:
        return self.path / SUMMARY_JSON

    @property
    def profile_file(self) -> Path:
        return self.path / PROFILE_CSV

    @property
    def timeseries_file(self) -> Path:
        return self.path / TIMESERIES_CSV

    @property
    def wall_arc_file(self) -> Path:
        return self.path / WALL_ARC_CSV

    @property
    def snapshot_file(self) -> Path:
        return self.path / SNAPSHOT_NPZ

    # ---- readers
    def read_summary(self) -> dict | None:
        """``summary.json``, or None when missing or unreadable (:func:`liggghts_drum.io.read_json`)."""
        return read_json(self.summary_file)

    def read_profile(self) -> dict[str, np.ndarray] | None:
        """``profile.csv``'s columns, None without the file (a run that was not averaged)."""
        return read_table(self.profile_file) if self.profile_file.exists() else None

    def read_timeseries(self) -> dict[str, np.ndarray] | None:
        return read_table(self.timeseries_file) if self.timeseries_file.exists() else None

    def read_wall_arc(self) -> dict[str, np.ndarray] | None:
        return read_table(self.wall_arc_file) if self.wall_arc_file.exists() else None

    def read_snapshot(self) -> dict[str, np.ndarray] | None:
        """``snapshot.npz``'s arrays, None without the file."""
        if not self.snapshot_file.exists():
            return None
        with np.load(self.snapshot_file) as z:
            return {k: z[k] for k in z.files}

    # ---- writers
    def check(self) -> AnalysisFolder:
        """Refuse a path that cannot become the folder (a file); returns ``self``.

        Called before a long read; the folder itself is made by the first write.
        """
        if self.path.exists() and not self.path.is_dir():
            raise InputError("-o", str(self.path), "a folder for the results (this is a file)")
        return self

    def write(self, results, *, summary: bool = True) -> None:
        """Write an :class:`~.pipeline.AnalysisResults`: its tables, its snapshot and (``summary``)
        ``summary.json``, last, so that a folder whose summary reads holds the rest."""
        self.write_tables(results)
        if summary:
            self.write_summary(results.summary)

    def write_tables(self, results) -> None:
        """The results' tables (``timeseries.csv``, ``wall_arc.csv``, ``profile.csv``) and snapshot."""
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError("-o", str(self.path), f"a folder that can be written ({exc.strerror})") from None
        for name, (header, rows) in results.tables.items():
            self.write_table(name, header, rows)
        if results.snapshot is not None:
            self.write_snapshot(results.snapshot)

    def write_summary(self, summary: dict) -> Path:
        """Write ``summary.json`` atomically (:func:`jsonable`, indented)."""
        return write_json(self.summary_file, jsonable(summary))

    def write_table(self, name: str, header, rows) -> Path:
        """Write the table ``name`` (one of this module's ``*_CSV`` names) atomically."""
        return write_table(self.path / name, header, rows)

    def write_snapshot(self, arrays: dict) -> Path:
        """Write ``snapshot.npz`` atomically."""
        return atomic_write(self.snapshot_file, lambda fh: np.savez_compressed(fh, **arrays), binary=True)
