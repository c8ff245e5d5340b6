"""Streaming reader and writer for LIGGGHTS ``dump custom`` files: text, gzipped text, binary.

Both engines (LIGGGHTS and the numpy DEM) write these formats, so everything downstream
(:mod:`liggghts_drum.analysis`) reads trajectories only through :func:`iter_frames`, which
tells the formats apart by a file's first bytes (:func:`dump_format`), not its name. The
binary layout is the one LIGGGHTS 3.8 writes for a dump file named ``*.bin`` (see the
*binary dumps* section below; its column names come from :data:`COLUMNS_FILE`).

Format (one frame per ``ITEM: TIMESTEP``)::

    ITEM: TIMESTEP
    1000
    ITEM: NUMBER OF ATOMS
    2
    ITEM: BOX BOUNDS ff ff pp
    -0.05 0.05
    -0.05 0.05
    -0.076 0.076
    ITEM: ATOMS id type x y z vx vy vz ...
    1 1 0.01 -0.02 0.003 ...

Design
------
* The file is read in large binary chunks; a frame's atom block is located with one
  C-level search for the next ``ITEM:`` and parsed with a single vectorised
  ``pandas.read_csv`` call on that byte range (measured at ~2.3 M rows/s for 14
  columns, against ~0.9 M rows/s for ``numpy.fromstring`` and ~1.2 M rows/s for
  ``numpy.loadtxt``; see ``benchmarks/bench_frames.py``).
* Memory is bounded by about two frames plus one read chunk, whatever the trajectory
  length: frames are yielded one at a time and consumed bytes are dropped.
* Binary dumps come in two format versions, told apart frame by frame by their first bytes:
  version 1 is LIGGGHTS' own layout, version 2 the compressed, lossless one ``convert-dumps``
  writes (:mod:`liggghts_drum.dumpcodec`, about a quarter to a third of the text's size).
* A truncated *last* frame (the writer was killed) is dropped with a warning; any other
  inconsistency, and a file that cannot be read or decompressed to its end, raises
  :class:`DumpError` (an :class:`~liggghts_drum.errors.InputError`: exit status 2) naming the
  file and the line.
"""

from __future__ import annotations

import dataclasses
import glob as _glob
import gzip
import io
import math
import os
import re
import warnings
import zlib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from .errors import InputError

__all__ = [
    "COLUMNS_FILE",
    "DUMP_PATTERNS",
    "dump_files",
    "DumpError",
    "Frame",
    "INT_COLUMNS",
    "collapse_bodies",
    "dump_format",
    "expand_paths",
    "iter_frames",
    "read_frames",
    "write_columns_file",
    "write_dump",
]

#: Columns stored as integers (everything else is float64).
INT_COLUMNS = frozenset({"id", "type", "mol", "proc", "procp1", "ix", "iy", "iz"})

_CHUNK = 4 << 20  # bytes per read (measured: 4 MB beats 16 and 64 MB); big frames grow the buffer
_ITEM = b"ITEM:"


class DumpError(InputError):
    """A dump file is malformed or unreadable; the message names the file and the (1-based) line.

    To ``analyze`` a dump is input, so this is an :class:`~liggghts_drum.errors.InputError`
    (exit status 2, the one line ``error: FILE:LINE: what``). ``line`` 0 stands for the whole
    file (it cannot be opened). A binary dump names the byte ``offset`` instead
    (``error: FILE at byte N: what``).
    """

    def __init__(self, path: str | os.PathLike, line: int, message: str, offset: int | None = None):
        self.path = str(path)
        self.line = int(line)
        self.message = message
        self.offset = offset
        if offset is not None:  # a binary dump has bytes, not lines
            where = f"{self.path} at byte {offset}"
        else:
            where = f"{self.path}:{self.line}" if self.line > 0 else self.path
        self.key, self.value, self.allowed = "dump", self.path, message
        # not InputError's "key: value — allowed": the file:line form is what editors jump to
        ValueError.__init__(self, f"{where}: {message}")

    def __reduce__(self):  # picklable across worker processes despite the 3-argument __init__
        return type(self), (self.path, self.line, self.message, self.offset)


@dataclasses.dataclass
class Frame:
    """One dump frame.

    Attributes
    ----------
    step : int
        The ``ITEM: TIMESTEP`` value.
    box : numpy.ndarray
        ``(3, 2)`` array of ``lo, hi`` per dimension (the first two numbers of each
        ``BOX BOUNDS`` line; triclinic tilt factors are kept in ``tilt``).
    boundary : tuple of str
        Boundary flags per dimension, e.g. ``("ff", "ff", "pp")``; ``pp`` is periodic.
    columns : dict of str -> numpy.ndarray
        Per-atom columns by header name (integers for :data:`INT_COLUMNS`, else float64).
    source : str
        File the frame came from.
    line : int
        Line of the frame's ``ITEM: TIMESTEP`` in ``source`` (0 in a binary dump).
    time : float or None
        ``ITEM: TIME`` if the dump has it.
    tilt : numpy.ndarray or None
        ``xy xz yz`` for triclinic boxes.
    offset : int or None
        Byte offset of the frame in a binary dump (None for text).
    """

    step: int
    box: np.ndarray
    boundary: tuple[str, ...]
    columns: dict[str, np.ndarray]
    source: str = ""
    line: int = 0
    time: float | None = None
    tilt: np.ndarray | None = None
    offset: int | None = None

    @property
    def where(self) -> str:
        """Where the frame starts: ``FILE:LINE`` (text) or ``FILE at byte N`` (binary)."""
        return f"{self.source} at byte {self.offset}" if self.offset is not None else f"{self.source}:{self.line}"

    @property
    def natoms(self) -> int:
        """Number of rows."""
        return len(next(iter(self.columns.values()))) if self.columns else 0

    @property
    def names(self) -> list[str]:
        """Column names in file order."""
        return list(self.columns)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __contains__(self, name: str) -> bool:
        return name in self.columns

    def get(self, name: str, default=None):
        """Column ``name`` or ``default``."""
        return self.columns.get(name, default)

    def periodic(self, dim: int) -> bool:
        """Whether dimension ``dim`` (0, 1, 2) is periodic."""
        return len(self.boundary) > dim and self.boundary[dim].startswith("p")


# --------------------------------------------------------------------------- paths

_NUM = re.compile(r"(\d+)")


def _natural_key(path: str):
    # dump.200.txt must come before dump.1000.txt
    return [int(t) if t.isdigit() else t for t in _NUM.split(path)]


#: The names of a folder's dump files, both engines, text (optionally gzipped) or binary.
DUMP_PATTERNS = ("dump.*.txt", "dump.*.txt.gz", "dump.*.bin")


def dump_files(folder: str | os.PathLike) -> list[str]:
    """The dump files directly in ``folder`` (:data:`DUMP_PATTERNS`), in step order.

    The one rule for "the dumps of a run": a run folder's ``dumps/`` (or any folder of dumps);
    subfolders (``superseded-<step>/``) and the binary dumps' ``dump.columns`` are not dumps.
    """
    folder = Path(folder)
    return sorted({str(p) for pat in DUMP_PATTERNS for p in folder.glob(pat) if p.is_file()}, key=_natural_key)


def expand_paths(paths: str | os.PathLike | Iterable[str | os.PathLike]) -> list[str]:
    """Turn a path, a folder, a glob pattern or a list of them into an ordered list of files.

    The result is sorted naturally (``dump.200`` before ``dump.1000``) and without
    duplicates, whether the names came from a glob, a list, or a shell that expanded a
    glob lexicographically: per-step files must be read in step order. A folder stands for
    its dump files (:func:`dump_files`; a folder with none of those names, for every file in it);
    the binary dumps' column file (``dump.columns``, which ``dump.*`` also matches) is left out.

    Raises
    ------
    FileNotFoundError
        If a name matches no file, or a folder holds no dump file.
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    out: list[str] = []
    for p in paths:
        p = os.fspath(p)
        if os.path.isdir(p):
            # a run's dumps by their names; else every file of the folder (formats found by content)
            found = dump_files(p) or [
                str(f)
                for f in Path(p).iterdir()
                if f.is_file() and not f.name.startswith(".") and f.name != COLUMNS_FILE
            ]
            if not found:
                raise FileNotFoundError(f"no dump file in folder {p!r}")
            out.extend(found)
            continue
        if os.path.exists(p):
            out.append(p)
            continue
        hits = _glob.glob(p)
        if not hits:
            raise FileNotFoundError(f"no dump file matches {p!r}")
        out.extend(hits)
    out = [p for p in out if os.path.basename(p) != COLUMNS_FILE]
    return sorted(set(out), key=_natural_key)


class _GzipPrefetch:
    """Decompresses a ``.gz`` file in a background thread, a few chunks ahead.

    zlib releases the GIL, so decompression overlaps parsing on a second core. Any error of
    the stream (not gzip, corrupt data, CRC, cut short) is raised by :meth:`read` in the
    reading thread, where :class:`_Reader` turns it into a :class:`DumpError`. A stream cut
    short is an error, not a truncated last frame: both engines write plain-text dumps, so a
    ``.gz`` was made afterwards, a cut one is an incomplete copy, and how much it lost is unknown.
    """

    def __init__(self, path: str, chunk: int = 1 << 20, depth: int = 8):
        import queue
        import threading

        self.path = path
        self._fh = gzip.open(path, "rb")
        self._q: queue.Queue = queue.Queue(depth)
        self._stop = threading.Event()
        self._chunk = chunk
        self._done = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        import queue

        while not self._stop.is_set():
            try:
                data = self._fh.read1(self._chunk)  # read1: an early end loses only its own call
            except BaseException as exc:  # handed to the reader (cut short, not a gzip file, ...)
                data = exc
            while not self._stop.is_set():
                try:
                    self._q.put(data, timeout=0.1)
                    break
                except queue.Full:
                    continue
            if not isinstance(data, bytes) or not data:
                return

    def read(self, n: int = -1) -> bytes:
        """The next decompressed chunk (any size up to ``chunk``); b"" at the end."""
        if self._done:
            return b""
        data = self._q.get()
        if isinstance(data, BaseException):
            self._done = True
            raise data
        if not data:
            self._done = True
        return data

    def close(self):
        self._stop.set()
        self._thread.join()
        self._fh.close()


def _open(path: str):
    if path.endswith(".gz"):
        return _GzipPrefetch(path)
    return open(path, "rb", buffering=0)


# --------------------------------------------------------------------------- reader


class _Reader:
    """Chunked byte buffer over one file that tracks line numbers."""

    def __init__(self, path: str):
        self.path = path
        try:
            self.fh = _open(path)
        except OSError as exc:  # a folder, no permission, ...
            raise DumpError(path, 0, f"cannot be read ({exc.strerror or exc})") from None
        self.buf = b""
        self.pos = 0  # read position in buf
        self.line = 1  # line number at self.pos
        self.eof = False

    def close(self):
        self.fh.close()

    def _fill(self, want: int = _CHUNK) -> bool:
        """Append at least ``want`` more bytes (or up to EOF); False if nothing came."""
        if self.eof:
            return False
        if self.pos:
            # drop consumed bytes so the buffer stays ~ one frame + one chunk
            self.buf = self.buf[self.pos :]
            self.pos = 0
        parts = [self.buf]
        got = 0
        while got < want:
            try:
                data = self.fh.read(max(want - got, 1 << 20))
            except (OSError, EOFError, zlib.error) as exc:
                # the line where the readable data ends
                line = self.line + sum(p.count(b"\n") for p in parts)
                raise DumpError(self.path, line, _unreadable(exc)) from None
            if not data:
                self.eof = True
                break
            parts.append(data)
            got += len(data)
        self.buf = b"".join(parts)
        return got > 0

    def readline(self) -> bytes | None:
        """Next header line without its newline; None at EOF or for a last line that has
        no newline (a header line is always followed by more: that is a cut file)."""
        while True:
            end = self.buf.find(b"\n", self.pos)
            if end >= 0:
                out = self.buf[self.pos : end]
                self.pos = end + 1
                self.line += 1
                return out
            if not self._fill():
                self.pos = len(self.buf)
                return None

    def take_lines(self, n: int, size_hint: int) -> tuple[bytes, int, bool]:
        """The next ``n`` lines as one bytes block.

        Returns ``(block, lines, at_eof)``; ``lines < n`` only at end of file, where
        ``block`` is all that is left. The newlines up to the size estimate are counted
        in one vectorised pass; the few lines the estimate is off by are then walked
        with ``bytes.find``/``rfind`` (cheaper than searching for the next ``ITEM:``).
        """
        if n <= 0:
            return b"", 0, False
        want = max(size_hint, 1)
        while True:
            while len(self.buf) - self.pos < want and self._fill():
                pass
            buf, pos = self.buf, self.pos
            est = min(len(buf) - pos, want)
            view = np.frombuffer(buf, dtype=np.uint8, count=est, offset=pos)
            c = int(np.count_nonzero(view == 10))
            if c >= n:
                p = buf.rfind(b"\n", pos, pos + est)  # the c-th newline
                for _ in range(c - n):
                    p = buf.rfind(b"\n", pos, p)
                self.pos = p + 1
                return buf[pos : p + 1], n, False
            missing = n - c
            if missing <= 256:
                start = pos + est
                for _ in range(missing):
                    p = buf.find(b"\n", start)
                    if p < 0:
                        break
                    start = p + 1
                else:
                    self.pos = start
                    return buf[pos:start], n, False
            if len(buf) - pos > est:  # more is buffered: widen the estimate
                want = est + max(4096, int(missing * est / max(c, 1) * 1.1))
                continue
            if not self._fill(max(_CHUNK, want // 2)):
                block = self.buf[self.pos :]
                self.pos = len(self.buf)
                return block, block.count(b"\n"), True
            want = int(want * 1.5) + 4096

    def at_item_or_eof(self) -> bool:
        """Whether the next bytes start an ``ITEM:`` line or only whitespace remains."""
        while len(self.buf) - self.pos < len(_ITEM) and self._fill():
            pass
        rest = self.buf[self.pos : self.pos + len(_ITEM)]
        if rest == _ITEM:
            return True
        if self.eof and not self.buf[self.pos :].strip():
            return True
        return False

    def block_until_item(self, size_hint: int) -> tuple[bytes, bool]:
        """Bytes from here up to (not including) the next line starting ``ITEM:``.

        Returns ``(block, at_eof)``; ``at_eof`` is True when no further item follows.
        """
        while len(self.buf) - self.pos < len(_ITEM) and self._fill():
            pass
        if self.buf.startswith(_ITEM, self.pos):  # empty block (zero atoms)
            return b"", False
        search_from = self.pos
        while True:
            # the next frame begins with "\nITEM:" (the block ends with a newline)
            hit = self.buf.find(b"\n" + _ITEM, max(search_from - 1, self.pos))
            if hit >= 0:
                block = self.buf[self.pos : hit + 1]
                self.pos = hit + 1
                return block, False
            search_from = len(self.buf) - len(_ITEM)
            offset = self.pos
            if not self._fill(max(_CHUNK, size_hint - (len(self.buf) - self.pos))):
                block = self.buf[self.pos :]
                self.pos = len(self.buf)
                return block, True
            search_from -= offset  # buffer was shifted by _fill


def _unreadable(exc: BaseException) -> str:
    """What a read error means, in words."""
    if isinstance(exc, EOFError):
        return (
            "the compressed stream ends here (the .gz file is cut short: an incomplete copy, or "
            "still being written); compress or copy it again"
        )
    if isinstance(exc, gzip.BadGzipFile):
        return f"not a valid gzip file ({exc})"
    if isinstance(exc, zlib.error):
        return f"corrupt compressed data ({exc})"
    return f"cannot be read ({getattr(exc, 'strerror', None) or exc})"


def _error_line_in_block(block: bytes, ncol: int) -> tuple[int, str]:
    """Slow path: find the first malformed row in ``block`` (0-based row, reason)."""
    for i, raw in enumerate(block.split(b"\n")):
        fields = raw.split()
        if not fields and i == block.count(b"\n"):
            break  # the text after the final newline
        if len(fields) != ncol:
            return i, f"expected {ncol} values, found {len(fields)}"
        for tok in fields:
            try:
                ok = math.isfinite(float(tok))
            except ValueError:
                ok = False
            if not ok:
                return i, f"not a finite number: {tok.decode(errors='replace')!r}"
    return 0, "unparseable atom block"


def _count(block: bytes, byte: int) -> int:
    """Occurrences of one byte value (numpy: ~6x faster than ``bytes.count``)."""
    return int(np.count_nonzero(np.frombuffer(block, dtype=np.uint8) == byte))


def _parse_block(block: bytes, nrows: int, ncol: int, usecols: list[int]) -> list[np.ndarray] | None:
    """Parse rows into float64 columns with one C call; None if the block is malformed."""
    # Fast path: single spaces, as LIGGGHTS and write_dump lay rows out. Counting the
    # spaces (a C-speed scan) proves every row has ncol fields, so usecols may skip
    # converting unwanted columns (~25 % faster) without hiding a row with extra fields.
    if nrows == 0:
        return [np.empty(0) for _ in usecols]
    spaces = _count(block, 32)
    if spaces in (nrows * ncol, nrows * (ncol - 1)):
        try:
            df = pd.read_csv(
                io.BytesIO(block), sep=" ", header=None, usecols=usecols, dtype=np.float64, engine="c", na_filter=False
            )
            if df.shape == (nrows, len(usecols)):
                cols = [df[c].to_numpy(dtype=np.float64) for c in usecols]
                if all(np.isfinite(c).all() for c in cols):
                    return cols
        except (ValueError, pd.errors.ParserError):
            pass
    # Any other whitespace layout: tokenise everything, which checks field counts.
    try:
        df = pd.read_csv(io.BytesIO(block), sep=r"\s+", header=None, dtype=np.float64, engine="c", na_filter=False)
    except (ValueError, pd.errors.ParserError):
        return None
    arr = df.to_numpy(dtype=np.float64, copy=False)
    if arr.shape != (nrows, ncol) or not np.isfinite(arr).all():
        return None
    return [np.ascontiguousarray(arr[:, j]) for j in usecols]


def _frames_in_file(path: str, columns: Sequence[str] | None, optional: Sequence[str]) -> Iterator[_Raw]:
    rd = _Reader(path)
    try:
        yield from _frames_from_reader(rd, columns, optional)
    finally:
        rd.close()


def _value_line(rd, path: str, ln: int, parse, what: str):
    """The one value line after an ``ITEM:`` line, parsed; None if the file ends first."""
    val = rd.readline()
    if val is None:
        return None
    try:
        return parse(val)
    except ValueError:
        raise DumpError(path, ln + 1, f"bad {what} {val[:40]!r}") from None


def _frames_from_reader(rd: _Reader, columns: Sequence[str] | None, optional: Sequence[str]) -> Iterator[_Raw]:
    path = rd.path
    bytes_per_row = 128.0  # running estimate, sizes the next read
    while True:
        # ---------------- header
        start_line = rd.line
        first = rd.readline()
        while first is not None and not first.strip():
            start_line = rd.line
            first = rd.readline()
        if first is None:
            return
        if first.strip() != b"ITEM: TIMESTEP":
            raise DumpError(path, start_line, f"expected 'ITEM: TIMESTEP', found {first[:60]!r}")
        step = natoms = None
        time = None
        box = tilt = None
        boundary: tuple[str, ...] = ()
        names: list[str] | None = None
        truncated = False
        while names is None:
            ln = rd.line
            item = rd.readline()
            if item is None:
                truncated = True
                break
            item = item.strip()
            if step is None:
                try:
                    step = int(item)
                    continue
                except ValueError:
                    raise DumpError(path, ln, f"bad timestep {item[:40]!r}") from None
            if not item.startswith(_ITEM):
                raise DumpError(path, ln, f"expected an ITEM line, found {item[:60]!r}")
            key = item[len(_ITEM) :].strip().decode(errors="replace")
            if key == "NUMBER OF ATOMS":
                natoms = _value_line(rd, path, ln, int, "atom count")
                if natoms is None:
                    truncated = True
                    break
                if natoms < 0:
                    raise DumpError(path, ln + 1, f"bad atom count {natoms}")
            elif key.startswith("BOX BOUNDS"):
                flags = key.split()[2:]
                rows = []
                for k in range(3):
                    val = rd.readline()
                    if val is None:
                        truncated = True
                        break
                    try:
                        rows.append([float(t) for t in val.split()])
                    except ValueError:
                        raise DumpError(path, ln + 1 + k, f"bad box line {val[:60]!r}") from None
                if truncated:
                    break
                if any(len(r) not in (2, 3) for r in rows):
                    raise DumpError(path, ln + 1, "box bounds need 2 or 3 numbers per line")
                if not all(math.isfinite(v) for r in rows for v in r):
                    raise DumpError(path, ln + 1, f"box bounds are not finite numbers: {rows}")
                box = np.array([r[:2] for r in rows])
                if len(rows[0]) == 3:
                    tilt = np.array([r[2] for r in rows])
                    flags = flags[3:]
                boundary = tuple(flags)
            elif key == "TIME":
                time = _value_line(rd, path, ln, float, "time")
                if time is None:
                    truncated = True
                    break
            elif key.startswith("ATOMS"):
                names = key.split()[1:]
            else:
                rd.readline()  # e.g. ITEM: UNITS — one value line we do not need
        if truncated:
            warnings.warn(f"{path}:{start_line}: truncated last frame (header) dropped", stacklevel=3)
            return
        if natoms is None or box is None:
            raise DumpError(path, start_line, "frame header lacks NUMBER OF ATOMS or BOX BOUNDS")
        if not names:
            raise DumpError(path, rd.line - 1, "'ITEM: ATOMS' names no columns")
        # ---------------- atom block
        data_line = rd.line
        block, nl, at_eof = rd.take_lines(natoms, int(natoms * bytes_per_row) + 1024)
        nrows = nl
        if at_eof and block and not block.endswith(b"\n"):
            tail = block[block.rfind(b"\n") + 1 :]
            if tail.strip():
                nrows += 1
                if len(tail.split()) != len(names):
                    # the writer died mid-line
                    nrows = -1
        rd.line += nl
        if at_eof and nrows != natoms:
            item = block.find(b"\nITEM:")
            if item >= 0 or block.startswith(_ITEM):  # frames follow: a wrong count, not a cut file
                rows = 0 if item < 0 else block.count(b"\n", 0, item) + 1
                raise DumpError(path, data_line, f"frame at step {step} has {rows} atom rows, header says {natoms}")
            warnings.warn(f"{path}:{start_line}: truncated last frame (step {step}) dropped", stacklevel=3)
            return
        if not at_eof and not rd.at_item_or_eof():
            item = block.find(b"\nITEM:")
            if item >= 0 or block.startswith(_ITEM):  # the next header was taken as rows
                total = 0 if item < 0 else block.count(b"\n", 0, item) + 1
            else:
                more, _ = rd.block_until_item(4096)
                total = natoms + more.count(b"\n")
            raise DumpError(path, data_line, f"frame at step {step} has {total} atom rows, header says {natoms}")
        if natoms:
            bytes_per_row = 0.5 * bytes_per_row + 0.5 * len(block) / natoms
        if columns is None:
            want = names
        else:
            missing = [c for c in columns if c not in names]
            if missing:
                raise DumpError(path, data_line - 1, f"dump lacks column(s) {missing}; it has {names}")
            want = [c for c in names if c in columns or c in optional]
        idx = [names.index(c) for c in want]
        yield _Raw(
            step=step,
            box=box,
            boundary=boundary,
            source=path,
            line=start_line,
            time=time,
            tilt=tilt,
            block=block,
            natoms=natoms,
            ncol=len(names),
            idx=idx,
            want=want,
            data_line=data_line,
        )


@dataclasses.dataclass
class _Raw:
    """A located but unparsed frame."""

    step: int
    box: np.ndarray
    boundary: tuple
    source: str
    line: int
    time: float | None
    tilt: np.ndarray | None
    block: bytes
    natoms: int
    ncol: int
    idx: list
    want: list
    data_line: int

    def parse(self) -> list[np.ndarray] | None:
        return _parse_block(self.block, self.natoms, self.ncol, self.idx)

    def frame(self, parsed: list[np.ndarray] | None) -> Frame:
        if parsed is None:
            item = self.block.find(b"ITEM:")
            if item >= 0 and (item == 0 or self.block[item - 1 : item] == b"\n"):
                # the next frame's header was taken for atom rows: too few rows
                rows = self.block.count(b"\n", 0, item)
                raise DumpError(
                    self.source,
                    self.data_line,
                    f"frame at step {self.step} has {rows} atom rows, header says {self.natoms}",
                )
            row, why = _error_line_in_block(self.block, self.ncol)
            raise DumpError(self.source, self.data_line + row, f"corrupt atom row in step {self.step}: {why}")
        cols = {name: (c.astype(np.int64) if name in INT_COLUMNS else c) for name, c in zip(self.want, parsed)}
        return Frame(
            step=self.step,
            box=self.box,
            boundary=self.boundary,
            columns=cols,
            source=self.source,
            line=self.line,
            time=self.time,
            tilt=self.tilt,
        )


def _parse_task(args) -> list[np.ndarray] | None:
    block, natoms, ncol, idx = args
    return _parse_block(block, natoms, ncol, idx)


def _raw_frames(paths, columns, optional, every) -> Iterator[_Raw]:
    k = 0
    names_cache: dict = {}  # binary dumps: column names per folder
    for path in expand_paths(paths):
        if dump_format(path) == "binary":
            frames = _bin_frames_in_file(path, columns, optional, names_cache)
        else:
            frames = _frames_in_file(path, columns, optional)
        for raw in frames:
            if k % every == 0:
                yield raw
            k += 1


def iter_frames(
    paths,
    columns: Sequence[str] | None = None,
    *,
    optional: Sequence[str] = (),
    every: int = 1,
    workers: int | None = None,
) -> Iterator[Frame]:
    """Stream frames from one dump file, a glob, or a list of files/globs.

    Parameters
    ----------
    paths : str, os.PathLike or iterable of them
        Files or glob patterns; ``.gz`` files are decompressed on the fly. Globs are
        ordered naturally (``dump.200.txt`` before ``dump.1000.txt``).
    columns : sequence of str, optional
        Only parse these columns (by header name); missing ones raise
        :class:`DumpError`. ``None`` parses all columns.
    optional : sequence of str
        With ``columns``: also parse these if the dump has them.
    every : int, default 1
        Yield every ``every``-th frame.
    workers : int, optional
        Parse in this many worker processes (frames are still located, checked and
        yielded in order here). ``None``/1 parses in this process.

    Yields
    ------
    Frame
        Frames in file order; atom counts may change from frame to frame.

    Raises
    ------
    DumpError
        Malformed frame (message gives file and line). A truncated last frame of a
        file only warns (``UserWarning``) and is dropped.
    FileNotFoundError
        A name that matches nothing.
    """
    raws = _raw_frames(paths, columns, optional, every)
    if workers is None or workers <= 1:
        for raw in raws:
            yield raw.frame(raw.parse())
        return
    # Parallel parsing: this process locates frames, ``workers`` processes parse them.
    # At most 2 * workers frames are in flight, so memory stays bounded.
    from collections import deque
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(workers) as pool:
        window: deque = deque()
        for raw in raws:
            if isinstance(raw, _BinFrame):  # nothing to parse
                window.append((raw, None))
            else:
                window.append((raw, pool.submit(_parse_task, (raw.block, raw.natoms, raw.ncol, raw.idx))))
            if len(window) >= 2 * workers:
                r, fut = window.popleft()
                yield r.frame(fut and fut.result())
        while window:
            r, fut = window.popleft()
            yield r.frame(fut and fut.result())


def read_frames(paths, columns: Sequence[str] | None = None) -> list[Frame]:
    """All frames as a list (small trajectories only; prefer :func:`iter_frames`)."""
    return list(iter_frames(paths, columns))


# --------------------------------------------------------------------------- writer


def write_dump(
    path_or_file,
    step: int,
    columns: Mapping[str, np.ndarray],
    box,
    *,
    boundary: Sequence[str] = ("ff", "ff", "ff"),
    float_format: str = "%g",
    append: bool = False,
    binary: bool = False,
    compressed: bool = False,
) -> None:
    """Write one frame in LIGGGHTS ``dump custom`` text format, or in its binary layout.

    Parameters
    ----------
    path_or_file : str, os.PathLike or binary/text file object
        Destination; a path ending ``.gz`` is gzip-compressed. With ``append`` the frame
        is added to an existing file (one file holding many frames).
    step : int
        Timestep.
    columns : mapping of str -> array_like
        Per-atom columns in the order to write; integer arrays are written with ``%d``.
    box : array_like, shape (3, 2)
        ``lo, hi`` per dimension.
    boundary : sequence of 3 str
        Boundary flags (``ff``, ``pp``, ...).
    float_format : str, default ``"%g"``
        printf format for floats (LIGGGHTS' default is ``%g``).
    append : bool
        Append instead of overwrite when given a path.
    binary : bool
        Write the layout LIGGGHTS 3.8 writes for a dump file ending ``.bin`` (float64 values,
        no names: given a path, the names go to :data:`COLUMNS_FILE` beside it; a file object
        gets the values only). ``float_format`` is then unused.
    compressed : bool
        With ``binary``: write format version 2 instead, lossless and about a quarter to a third
        of the text's size (:mod:`liggghts_drum.dumpcodec`; LIGGGHTS does not read it). The
        names are in each frame; given a path, :data:`COLUMNS_FILE` is written beside it too.
    """
    if compressed and not binary:
        raise ValueError("compressed=True needs binary=True")
    if binary:
        _write_binary(path_or_file, step, columns, box, boundary, append, compressed)
        return
    names = list(columns)
    arrs = [np.asarray(columns[c]) for c in names]
    n = len(arrs[0]) if arrs else 0
    if any(len(a) != n for a in arrs):
        raise ValueError("all columns must have the same length")
    box = np.asarray(box, dtype=float).reshape(3, 2)
    head = (
        f"ITEM: TIMESTEP\n{int(step)}\nITEM: NUMBER OF ATOMS\n{n}\n"
        f"ITEM: BOX BOUNDS {' '.join(boundary)}\n"
        + "".join(f"{lo:g} {hi:g}\n" for lo, hi in box)
        + f"ITEM: ATOMS {' '.join(names)} \n"
    )
    fmts = []
    for c, a in zip(names, arrs):
        fmts.append("%d" if np.issubdtype(a.dtype, np.integer) or c in INT_COLUMNS else float_format)
    # LIGGGHTS ends each row with a space
    row_fmt = " ".join(fmts) + " "
    cols = [a.astype(np.int64) if f == "%d" else a.astype(float) for f, a in zip(fmts, arrs)]
    body = "\n".join(map(row_fmt.__mod__, zip(*(c.tolist() for c in cols))))
    text = (head + body + ("\n" if n else "")).encode()
    if isinstance(path_or_file, (str, os.PathLike)):
        p = os.fspath(path_or_file)
        mode = "ab" if append else "wb"
        opener = gzip.open if p.endswith(".gz") else open
        with opener(p, mode) as fh:
            fh.write(text)
    elif isinstance(path_or_file, io.TextIOBase):
        path_or_file.write(text.decode())
    else:
        path_or_file.write(text)


# --------------------------------------------------------------------------- binary dumps

#: The file beside binary dumps that names their columns (LIGGGHTS' binary dump names none).
COLUMNS_FILE = "dump.columns"

# LIGGGHTS 3.8 ``dump custom`` to a file ending ``.bin`` (DumpCustom::header_binary, write_binary;
# measured on the Debian binary, docs/liggghts-3.8-notes.md §9), native byte order (x86: little):
#   int64 step, int64 natoms, int32 triclinic, int32 boundary[3][2], float64 xlo xhi ylo yhi zlo zhi,
#   [float64 xy xz yz if triclinic], int32 size_one, int32 nchunks;
#   then per chunk (one per MPI rank that wrote it): int32 n = rows * size_one, float64 values[n],
#   row-major, the columns in the order of the dump command.
_BIN_HEAD = np.dtype(
    [("step", "<i8"), ("natoms", "<i8"), ("triclinic", "<i4"), ("boundary", "<i4", (6,)), ("box", "<f8", (6,))]
)
_BIN_TAIL = np.dtype([("size_one", "<i4"), ("nchunks", "<i4")])
_BIN_HEAD_BYTES = _BIN_HEAD.itemsize + _BIN_TAIL.itemsize  # 100 (124 triclinic)
_BOUNDARY_CODE = {"p": 0, "f": 1, "s": 2, "m": 3}  # Domain::boundary
_BOUNDARY_FLAG = {v: k for k, v in _BOUNDARY_CODE.items()}
_MAX_INT32 = 2**31 - 1
#: Rows a binary frame is read by (x 8 bytes x values a row: ~450 kB for 14 columns, within L2).
_BIN_BLOCK_ROWS = 4096


def dump_format(path: str | os.PathLike) -> str:
    """``"text"``, ``"gzip"`` or ``"binary"``, from the file's first bytes (not its name).

    gzip's magic bytes (or a ``.gz`` name, so a file named so but not compressed is reported
    as such) mean gzip; a text dump starts with ``ITEM:``; a file holding NUL bytes in its
    first 100 bytes is a binary dump of either format version (version 1's header starts with
    two int64, step and atom count: zero bytes for any value below 2^56; version 2's frame header
    holds its version number, 2 as a uint16). Anything else (empty files too) goes to the text reader.
    """
    p = os.fspath(path)
    try:
        with open(p, "rb") as fh:
            head = fh.read(_BIN_HEAD_BYTES)
    except OSError:
        return "text"  # the text reader reports why it cannot be read
    if head[:2] == b"\x1f\x8b" or p.endswith(".gz"):
        return "gzip"
    if head.lstrip().startswith(_ITEM) or b"\0" not in head:
        return "text"
    return "binary"


def _binary_columns(path: str, cache: dict) -> list[str]:
    """The column names of a binary dump, from :data:`COLUMNS_FILE` in its folder."""
    side = os.path.join(os.path.dirname(os.path.abspath(path)), COLUMNS_FILE)
    if side not in cache:
        try:
            with open(side) as fh:
                text = fh.read()
        except FileNotFoundError:
            raise DumpError(
                path,
                0,
                f"a binary dump names no columns: write them in dump order to {side} (one line, e.g. "
                f"'id type x y z vx vy vz omegax omegay omegaz radius mass')",
            ) from None
        except (OSError, UnicodeDecodeError) as exc:
            raise DumpError(side, 0, f"cannot be read ({getattr(exc, 'strerror', None) or exc})") from None
        names = text.replace("ITEM: ATOMS", " ").split()
        if not names or len(set(names)) != len(names):
            raise DumpError(side, 1, f"column names, each once, separated by spaces; found {text[:80]!r}")
        cache[side] = names
    return cache[side]


def write_columns_file(folder: str | os.PathLike, names: Sequence[str]) -> Path:
    """Write (or check) :data:`COLUMNS_FILE` in ``folder``: the binary dumps' column names.

    Raises
    ------
    ValueError
        The folder's file names other columns (dumps of another layout are there).
    """
    side = Path(folder) / COLUMNS_FILE
    line = " ".join(names)
    if side.exists():
        have = side.read_text().replace("ITEM: ATOMS", " ").split()
        if have != list(names):
            raise ValueError(f"{side} names columns {have}, not {list(names)}: binary dumps of another layout")
        return side
    side.parent.mkdir(parents=True, exist_ok=True)
    tmp = side.with_name(side.name + ".tmp")
    tmp.write_text(line + "\n")
    os.replace(tmp, side)
    return side


class _BinFrame:
    """A binary frame, read and checked (the ``_Raw`` protocol: ``parse`` / ``frame``)."""

    def __init__(self, frame: Frame):
        self._frame = frame

    def parse(self):
        return None

    def frame(self, parsed) -> Frame:
        return self._frame


def _bin_frames_in_file(path: str, columns, optional, names_cache: dict) -> Iterator[_BinFrame]:
    """The frames of a binary dump, each in either format version (found by its first bytes):
    LIGGGHTS' layout (version 1, names from :data:`COLUMNS_FILE`) or :mod:`~liggghts_drum.dumpcodec`'s
    compressed frames (version 2, which name their columns)."""
    from . import dumpcodec

    try:
        fh = open(path, "rb", buffering=0)
    except OSError as exc:
        raise DumpError(path, 0, f"cannot be read ({exc.strerror or exc})") from None
    with fh:
        size = os.fstat(fh.fileno()).st_size
        layout = None  # version 1: (names, ncol, want, idx), once a frame needs it
        off = 0
        while True:
            head = fh.read(len(dumpcodec.MAGIC))
            fh.seek(off)
            if not head:
                return
            if dumpcodec.is_compressed(head) or dumpcodec.MAGIC.startswith(head):  # (a cut one: dropped)
                frame, off = dumpcodec.read_frame(fh, path, off, columns, optional, size)
            else:
                if layout is None:
                    layout = _v1_layout(path, columns, optional, names_cache)
                frame, off = _bin_frame(fh, path, off, *layout)
            if frame is None:
                return
            yield _BinFrame(frame)


def _v1_layout(path: str, columns, optional, names_cache: dict) -> tuple:
    """``(names, ncol, want, idx)`` of a version-1 binary dump: its columns and those to read."""
    names = _binary_columns(path, names_cache)
    if columns is None:
        want = names
    else:
        missing = [c for c in columns if c not in names]
        if missing:
            raise DumpError(path, 0, f"dump lacks column(s) {missing}; it has {names} ({COLUMNS_FILE})")
        want = [c for c in names if c in columns or c in optional]
    return names, len(names), want, [names.index(c) for c in want]


def _bin_frame(fh, path, off, names, ncol, want, idx):
    """The frame at byte ``off`` and the next offset; ``(None, off)`` at the end of the file."""

    def cut(step=None):
        what = "header" if step is None else f"step {step}"
        warnings.warn(f"{path} at byte {off}: truncated last frame ({what}) dropped", stacklevel=4)
        return None, off

    def bad(at, why):
        return DumpError(path, 0, why, offset=at)

    head = fh.read(_BIN_HEAD.itemsize)
    if not head:
        return None, off
    if len(head) < _BIN_HEAD.itemsize:
        return cut()
    h = np.frombuffer(head, _BIN_HEAD)[0]
    step, natoms, tri = int(h["step"]), int(h["natoms"]), int(h["triclinic"])
    if tri not in (0, 1) or not (0 <= natoms < 2**40) or step < 0:
        raise bad(
            off,
            f"not a frame header of a LIGGGHTS 3.8 binary dump (step {step}, atoms {natoms}, triclinic {tri}): "
            "corrupt, or another format",
        )
    bnd = [int(b) for b in h["boundary"]]
    if any(b not in _BOUNDARY_FLAG for b in bnd):
        raise bad(off + 20, f"bad boundary codes {bnd} in the header of step {step} (0..3 expected)")
    box = np.asarray(h["box"], dtype=float).reshape(3, 2)
    tilt = None
    if tri:
        raw = fh.read(24)
        if len(raw) < 24:
            return cut(step)
        tilt = np.frombuffer(raw, "<f8").copy()
    tail = fh.read(_BIN_TAIL.itemsize)
    if len(tail) < _BIN_TAIL.itemsize:
        return cut(step)
    t = np.frombuffer(tail, _BIN_TAIL)[0]
    size_one, nchunks = int(t["size_one"]), int(t["nchunks"])
    pos = off + len(head) + (24 if tri else 0) + len(tail)
    if not np.isfinite(box).all() or (tilt is not None and not np.isfinite(tilt).all()):
        raise bad(off + 44, f"box bounds of step {step} are not finite numbers: {box.tolist()}")
    if size_one != ncol:
        raise bad(
            pos - 8,
            f"frame at step {step} has {size_one} values per atom, {COLUMNS_FILE} names {ncol} columns {names}",
        )
    if not 1 <= nchunks <= 1 << 20:
        raise bad(pos - 4, f"bad chunk count {nchunks} in the header of step {step}")
    # each chunk is read in blocks of rows small enough to stay in the CPU cache, and the columns
    # read are copied out of the block into one contiguous array each: one pass over the frame's
    # bytes instead of a pass per column over a frame-sized array (~0.3 ms of ~0.9 a frame)
    out = np.empty((len(idx), natoms), "<f8")
    block = np.empty((max(1, min(natoms, _BIN_BLOCK_ROWS)), size_one), "<f8")
    rows, first_bad = 0, None
    for _ in range(nchunks):
        raw = fh.read(4)
        if len(raw) < 4:
            return cut(step)
        n = int(np.frombuffer(raw, "<i4")[0])
        if n < 0 or n % size_one or rows + n // size_one > natoms:
            raise bad(pos, f"frame at step {step}: a chunk of {n} values, not rows of {size_one} within {natoms} atoms")
        start, chunk_row0, end = pos + 4, rows, rows + n // size_one
        while rows < end:
            k = min(len(block), end - rows)
            blk = block[:k]
            if _read_into(fh, blk) < 8 * k * size_one:
                return cut(step)
            # a sum is finite only if every value is (NaN and inf propagate); overflow just falls
            # through to the exact test. A bad value is reported once the frame is known whole
            # (a truncated last frame is dropped, as before, whatever it holds)
            if first_bad is None and not np.isfinite(blk.sum()):
                bad_rows, bad_cols = np.nonzero(~np.isfinite(blk[:, idx]))  # only the columns read count, as in text
                if len(bad_rows):
                    i, j = int(bad_rows[0]), int(bad_cols[0])
                    first_bad = (
                        start + ((rows + i - chunk_row0) * size_one + idx[j]) * 8,
                        float(blk[i, idx[j]]),
                        want[j],
                    )
            for row, j in zip(out, idx):
                row[rows : rows + k] = blk[:, j]
            rows += k
        pos += 4 + 8 * n
    if rows != natoms:
        raise bad(off, f"frame at step {step} has {rows} atom rows, header says {natoms}")
    if first_bad is not None:
        at, value, name = first_bad
        raise bad(at, f"corrupt atom row in step {step}: not a finite number ({value!r}) in column {name!r}")
    cols = {name: (row.astype(np.int64) if name in INT_COLUMNS else row) for name, row in zip(want, out)}
    boundary = tuple(_BOUNDARY_FLAG[bnd[2 * k]] + _BOUNDARY_FLAG[bnd[2 * k + 1]] for k in range(3))
    frame = Frame(step=step, box=box, boundary=boundary, columns=cols, source=path, line=0, tilt=tilt, offset=off)
    return frame, pos


def _read_into(fh, out: np.ndarray) -> int:
    """Fill ``out`` from ``fh``; the number of bytes read (fewer only at the end of the file)."""
    view = memoryview(out).cast("B")
    got = 0
    while got < len(view):
        k = fh.readinto(view[got:])
        if not k:
            break
        got += k
    return got


def _write_binary(path_or_file, step, columns, box, boundary, append, compressed=False) -> None:
    """:func:`write_dump` with ``binary=True``: one frame as LIGGGHTS 3.8 writes a ``dump
    custom`` file ending ``.bin`` (:func:`_liggghts_frame`), or with ``compressed`` in format
    version 2 (:func:`liggghts_drum.dumpcodec.encode_frame`). Given a path, the column names go to
    :data:`COLUMNS_FILE` beside it (:func:`write_columns_file`)."""
    if compressed:
        from .dumpcodec import encode_frame

        data = encode_frame(step, columns, box, boundary)
    else:
        data = _liggghts_frame(step, columns, box, boundary)
    if isinstance(path_or_file, (str, os.PathLike)):
        p = os.fspath(path_or_file)
        write_columns_file(os.path.dirname(os.path.abspath(p)), list(columns))
        with open(p, "ab" if append else "wb") as fh:
            fh.write(data)
    else:
        path_or_file.write(data)


def _liggghts_frame(step, columns, box, boundary) -> bytes:
    """One frame in the layout above :data:`_BIN_HEAD` (format version 1): one chunk, as a serial
    run writes it; every value float64."""
    names = list(columns)
    n = len(np.asarray(columns[names[0]])) if names else 0
    arr = np.empty((n, len(names)), dtype="<f8")
    for j, c in enumerate(names):
        a = np.asarray(columns[c])
        if len(a) != n:
            raise ValueError("all columns must have the same length")
        arr[:, j] = a
    if n * len(names) > _MAX_INT32:
        raise ValueError(f"{n} atoms x {len(names)} columns exceed one chunk's int32 count")
    codes = [_BOUNDARY_CODE[f[k]] for f in boundary for k in (0, 1)]
    head = np.zeros(1, _BIN_HEAD)
    head["step"], head["natoms"], head["triclinic"] = int(step), n, 0
    head["boundary"] = codes
    head["box"] = np.asarray(box, dtype=float).reshape(6)
    tail = np.array([(len(names), 1)], _BIN_TAIL)
    return b"".join([head.tobytes(), tail.tobytes(), np.int32(n * len(names)).astype("<i4").tobytes(), arr.tobytes()])


# --------------------------------------------------------------------------- clumps


def collapse_bodies(frame: Frame) -> Frame:
    """Merge the rows of each multisphere body (rows sharing ``mol`` > 0) into one.

    Per body: mass-weighted centre (minimum image across periodic boundaries) and
    velocity, mass-weighted angular velocity (all rows of a rigid body carry the body's
    ω, so this is the body ω), the body mass, volume-equivalent radius. Rows with
    ``mol`` <= 0 (spheres) pass through. Without a ``mol`` column the frame is returned
    unchanged.

    LIGGGHTS writes the whole body's mass in ``mass`` on every row of a multisphere body
    (measured, docs/liggghts-3.8-multisphere-notes.md §4; the numpy engine does the same),
    so the rows of a body are weighted by sphere volume, ``radius``³ (uniform density), and
    the body's mass is that of one row, not their sum.

    Returns
    -------
    Frame
        A new frame with one row per particle; ``id`` of a body is its ``mol``.
    """
    if "mol" not in frame.columns:
        return frame
    mol = frame["mol"]
    is_body = mol > 0
    if not is_body.any():
        return frame
    n = len(mol)
    if "radius" in frame:
        m = frame["radius"].astype(float) ** 3
    elif "mass" in frame:
        m = frame["mass"].astype(float)
    else:
        m = np.ones(n)
    # group index: bodies first (by mol), then single spheres
    body_ids, inv = np.unique(mol[is_body], return_inverse=True)
    nb = len(body_ids)
    single = np.flatnonzero(~is_body)
    group = np.empty(n, dtype=np.int64)
    group[is_body] = inv
    group[single] = nb + np.arange(len(single))
    ng = nb + len(single)
    mg = np.bincount(group, weights=m, minlength=ng)
    msafe = np.where(mg > 0, mg, 1.0)

    def wmean(col):
        return np.bincount(group, weights=m * col, minlength=ng) / msafe

    out: dict[str, np.ndarray] = {}
    first = np.full(ng, n, dtype=np.int64)
    np.minimum.at(first, group, np.arange(n))
    for name, col in frame.columns.items():
        if name in ("x", "y", "z"):
            dim = "xyz".index(name)
            ref = col[first][group]
            d = col - ref
            if frame.periodic(dim):
                length = frame.box[dim, 1] - frame.box[dim, 0]
                d = d - length * np.round(d / length)
            out[name] = col[first] + wmean(d)
        elif name == "mass":
            out[name] = col[first]  # every row of a body holds the body's mass
        elif name == "radius":
            out[name] = np.cbrt(np.bincount(group, weights=col**3, minlength=ng))
        elif name == "id":
            ids = col[first].copy()
            ids[:nb] = body_ids
            out[name] = ids
        elif name in INT_COLUMNS:
            out[name] = col[first]
        else:
            out[name] = wmean(col)
    return dataclasses.replace(frame, columns=out)
