"""Binary dumps: LIGGGHTS 3.8's layout for a dump file named ``*.bin`` (format version 1) and,
frame by frame within the same file, the compressed format version 2 (:mod:`.codec`).

Version 1 holds float64 values and no column names, which come from :data:`COLUMNS_FILE` beside
the dumps (``docs/liggghts-3.8-notes.md`` §9). A truncated last frame is dropped with a warning;
anything else that does not fit raises :class:`~.frame.DumpError` at the byte.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

# The file beside binary dumps that names their columns (LIGGGHTS' binary dump names none).
from ..layout import COLUMNS_FILE
from .codec import MAGIC, encode_frame, is_compressed, read_frame
from .frame import BOUNDARY_CODE, BOUNDARY_FLAG, INT_COLUMNS, DumpError, Frame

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
HEAD_BYTES = _BIN_HEAD.itemsize + _BIN_TAIL.itemsize  # 100 (124 triclinic)
_MAX_INT32 = 2**31 - 1
#: Rows a binary frame is read by (x 8 bytes x values a row: ~450 kB for 14 columns, within L2).
_BIN_BLOCK_ROWS = 4096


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


class BinFrame:
    """A binary frame, read and checked (the ``_Raw`` protocol: ``parse`` / ``frame``)."""

    def __init__(self, frame: Frame):
        self._frame = frame

    def parse(self):
        return None

    def frame(self, parsed) -> Frame:
        return self._frame


def frames_in_file(path: str, columns, optional, names_cache: dict) -> Iterator[BinFrame]:
    """The frames of a binary dump, each in either format version (found by its first bytes):
    LIGGGHTS' layout (version 1, names from :data:`COLUMNS_FILE`) or :mod:`.codec`'s
    compressed frames (version 2, which name their columns)."""
    try:
        fh = open(path, "rb", buffering=0)
    except OSError as exc:
        raise DumpError(path, 0, f"cannot be read ({exc.strerror or exc})") from None
    with fh:
        size = os.fstat(fh.fileno()).st_size
        layout = None  # version 1: (names, ncol, want, idx), once a frame needs it
        off = 0
        while True:
            head = fh.read(len(MAGIC))
            fh.seek(off)
            if not head:
                return
            if is_compressed(head) or MAGIC.startswith(head):  # (a cut one: dropped)
                frame, off = read_frame(fh, path, off, columns, optional, size)
            else:
                if layout is None:
                    layout = _v1_layout(path, columns, optional, names_cache)
                frame, off = _bin_frame(fh, path, off, *layout)
            if frame is None:
                return
            yield BinFrame(frame)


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
    if any(b not in BOUNDARY_FLAG for b in bnd):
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
    boundary = tuple(BOUNDARY_FLAG[bnd[2 * k]] + BOUNDARY_FLAG[bnd[2 * k + 1]] for k in range(3))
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


def write_frame(path_or_file, step, columns, box, boundary, append, compressed=False) -> None:
    """:func:`liggghts_drum.frames.write_dump` with ``binary=True``: one frame as LIGGGHTS 3.8 writes a ``dump
    custom`` file ending ``.bin`` (:func:`_liggghts_frame`), or with ``compressed`` in format
    version 2 (:func:`.codec.encode_frame`). Given a path, the column names go to
    :data:`COLUMNS_FILE` beside it (:func:`write_columns_file`)."""
    if compressed:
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
    codes = [BOUNDARY_CODE[f[k]] for f in boundary for k in (0, 1)]
    head = np.zeros(1, _BIN_HEAD)
    head["step"], head["natoms"], head["triclinic"] = int(step), n, 0
    head["boundary"] = codes
    head["box"] = np.asarray(box, dtype=float).reshape(6)
    tail = np.array([(len(names), 1)], _BIN_TAIL)
    return b"".join([head.tobytes(), tail.tobytes(), np.int32(n * len(names)).astype("<i4").tobytes(), arr.tobytes()])
