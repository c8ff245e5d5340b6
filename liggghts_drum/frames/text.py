"""LIGGGHTS ``dump custom`` text, plain or gzipped: the streaming reader and the writer.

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
* Locating a frame (:func:`frames_in_file`, yielding a ``_Raw``) is apart from parsing its rows
  (``_Raw.parse``), so :func:`liggghts_drum.frames.iter_frames` can parse in worker processes.
"""

from __future__ import annotations

import dataclasses
import gzip
import io
import math
import os
import warnings
import zlib
from collections.abc import Iterator, Mapping, Sequence

import numpy as np

from .frame import INT_COLUMNS, DumpError, Frame

_CHUNK = 4 << 20  # bytes per read (measured: 4 MB beats 16 and 64 MB); big frames grow the buffer
ITEM = b"ITEM:"
#: Blocks of at most this many values are parsed by numpy's C ``loadtxt``, larger ones by pandas'
#: C reader: pandas costs ~0.6 ms a call whatever the size, numpy's per-value cost is the higher one
#: (benchmarks/bench_parse_small.py: numpy 12x faster at 30 rows of 14 columns, 2x at 1,000, 1.25x
#: at 3,000 (42,000 values); pandas 1.35x faster at 30,000).
SMALL_BLOCK_VALUES = 40_000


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
        while len(self.buf) - self.pos < len(ITEM) and self._fill():
            pass
        rest = self.buf[self.pos : self.pos + len(ITEM)]
        if rest == ITEM:
            return True
        if self.eof and not self.buf[self.pos :].strip():
            return True
        return False

    def block_until_item(self, size_hint: int) -> tuple[bytes, bool]:
        """Bytes from here up to (not including) the next line starting ``ITEM:``.

        Returns ``(block, at_eof)``; ``at_eof`` is True when no further item follows.
        """
        while len(self.buf) - self.pos < len(ITEM) and self._fill():
            pass
        if self.buf.startswith(ITEM, self.pos):  # empty block (zero atoms)
            return b"", False
        search_from = self.pos
        while True:
            # the next frame begins with "\nITEM:" (the block ends with a newline)
            hit = self.buf.find(b"\n" + ITEM, max(search_from - 1, self.pos))
            if hit >= 0:
                block = self.buf[self.pos : hit + 1]
                self.pos = hit + 1
                return block, False
            search_from = len(self.buf) - len(ITEM)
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
    if nrows * ncol <= SMALL_BLOCK_VALUES:
        return _parse_small(block, nrows, ncol, usecols, single=spaces in (nrows * ncol, nrows * (ncol - 1)))
    # pandas only here: a process that reads no large frame (a run without analysis, a small scene)
    # never pays its import (~0.4 s)
    import pandas as pd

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


def _parse_small(block: bytes, nrows: int, ncol: int, usecols: list[int], single: bool) -> list[np.ndarray] | None:
    """:func:`_parse_block` for a small block: every field parsed and counted by ``np.loadtxt``.

    The checks are the large path's: ``nrows`` rows of ``ncol`` fields, finite values in the columns
    used for the single-space layout (pandas' fast path) and in every column for any other layout.
    """
    try:
        # comments=None: a '#' in a row is a corrupt row, as for pandas, not the start of a comment
        arr = np.loadtxt(io.BytesIO(block), dtype=np.float64, comments=None, ndmin=2)
    except ValueError:
        return None
    if arr.shape != (nrows, ncol):
        return None
    cols = [np.ascontiguousarray(arr[:, j]) for j in usecols]
    if not (all(np.isfinite(c).all() for c in cols) if single else np.isfinite(arr).all()):
        return None
    return cols


def frames_in_file(path: str, columns: Sequence[str] | None, optional: Sequence[str]) -> Iterator[_Raw]:
    """The frames of one text dump, located and checked but not yet parsed."""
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
            if not item.startswith(ITEM):
                raise DumpError(path, ln, f"expected an ITEM line, found {item[:60]!r}")
            key = item[len(ITEM) :].strip().decode(errors="replace")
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
            if item >= 0 or block.startswith(ITEM):  # frames follow: a wrong count, not a cut file
                rows = 0 if item < 0 else block.count(b"\n", 0, item) + 1
                raise DumpError(path, data_line, f"frame at step {step} has {rows} atom rows, header says {natoms}")
            warnings.warn(f"{path}:{start_line}: truncated last frame (step {step}) dropped", stacklevel=3)
            return
        if not at_eof and not rd.at_item_or_eof():
            item = block.find(b"\nITEM:")
            if item >= 0 or block.startswith(ITEM):  # the next header was taken as rows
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


def parse_task(args) -> list[np.ndarray] | None:
    """``_Raw.parse`` in a worker process (the block's bytes, not the frame, are sent)."""
    block, natoms, ncol, idx = args
    return _parse_block(block, natoms, ncol, idx)


def write_frame(
    path_or_file,
    step: int,
    columns: Mapping[str, np.ndarray],
    box,
    boundary: Sequence[str],
    float_format: str,
    append: bool,
) -> None:
    """One frame as LIGGGHTS ``dump custom`` text (:func:`liggghts_drum.frames.write_dump`)."""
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
