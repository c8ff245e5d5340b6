"""Compressed binary dumps (format version 2): one frame to bytes and back, bit for bit.

Format version 1 is the layout LIGGGHTS 3.8 writes for a dump file named ``*.bin``
(:mod:`liggghts_drum.frames.binary`): 8 bytes a value, as large as the ``%g`` text it came from.
Version 2 is what ``convert-dumps --to bin`` writes: 0.3-0.4 of the text's bytes, and read
nearly as fast as version 1 (``benchmarks/README.md``, *Dump size*). The reader
(:func:`liggghts_drum.frames.iter_frames`) takes either, frame by frame, even within one file.

Why it is small
---------------
A ``%g`` text dump holds numbers of at most six significant digits, but the float64 they are
read into has 52 bits of mantissa whose low bytes look random to any compressor (zlib, zstd and
lz4 on the doubles, byte-shuffled or not, leave 0.65-0.74 of the text of a real LIGGGHTS dump).
So a column is written as integers of one power of ten: every value ``v`` as ``m / 10**k``
*exactly*, with ``m`` an integer (|m| < 2**53) and ``k`` (0..22) the column's, chosen so that the
integers take fewest bytes (1, 2, 4 or 8 each). Both are exact doubles and IEEE division rounds
correctly, so ``m / 10**k`` is the double nearest to that decimal: the one the text reader made
from the same digits. A value that needs a larger ``k`` than the column's (a velocity of 1e-9
among ones of 0.1), or has no such form at all (``-0.0``, inf or NaN, more than 15 digits) is an
exception, kept as its row and its float64. A column for which that takes 8 bytes a value or
more (a LIGGGHTS ``.bin``'s or a ``%.17g`` dump's full doubles) is stored as float64 byte planes
(a double's sign and exponent bytes compress apart from its random mantissa bytes), and a column
of one value as that value. zlib (the standard library's, level 6) compresses a stream only
where that halves it (integers in order, few values): elsewhere inflating would cost more time
than the bytes save. Every frame is decoded again as it is written and compared bit for bit, so
a frame that would not read back exactly is never written.

Layout (little endian), a file being frames one after another::

    frame header, 144 bytes:
      magic       8 bytes  89 4C 44 5A 0D 0A 1A 8A  ("\\x89LDZ\\r\\n\\x1a\\x8a": read as a version-1
                                                   header its step would be negative, so no
                                                   LIGGGHTS frame starts like this)
      version     uint16   2
      flags       uint16   bit 0: triclinic
      ncol        uint32   columns
      step        int64
      natoms      int64
      boundary    int32[6] LIGGGHTS' codes (p 0, f 1, s 2, m 3), lo/hi per dimension
      box         float64[6] xlo xhi ylo yhi zlo zhi
      tilt        float64[3] xy xz yz (0 unless triclinic)
      names_bytes uint32   length of the names
      size        uint64   bytes of the frame after this header
      crc32       uint32   of the 140 bytes before it
    names: the column names, UTF-8, separated by one space
    then one block per column, in that order:
      method      uint8    0 float64 byte planes, 1 decimals, 2 one value for every atom
      k           uint8    method 1: the column's power of ten
      width       uint8    method 1: bytes of each integer, 1, 2, 4 or 8
      reserved    uint8    0
      n_exc       uint32   method 1: values kept as exceptions
      crc32       uint32   of the block's streams
      size        uint64   bytes of the block's streams
      streams, each: codec uint8 (0 stored, 1 zlib), size uint64, bytes
        method 0: 8 streams of natoms bytes: every value's first byte, then every second byte, ...
        method 1: m int{8 width}[natoms] (0 at an exception), then, if n_exc > 0, the exceptions'
                  rows uint32[n_exc] and values float64[n_exc]
        method 2: the one float64 value

Reading a decimal column is one division, ``m / 10.0**k``, and only the blocks of the columns
asked for are read (their checksums are verified). A file cut inside its last frame drops that
frame with a warning, like the other formats; anything else that does not fit the layout (a
checksum, a size, a code, a version this code does not know) raises
:class:`~liggghts_drum.frames.DumpError` at the frame's or block's byte.

Measured side by side before this was chosen (``benchmarks/bench_dump_codecs.py``,
``benchmarks/results/bench_dump_codecs_issue26.txt``; a real LIGGGHTS dump of 3,825 spheres and
13 columns, and the synthetic bench dump): the doubles themselves with zlib, zstd or lz4 per
column, byte-shuffled or not, take 0.65-0.74 of the real dump's text (0.51-0.61 of the
synthetic's); decimals with a power of ten per value 0.30-0.34 with zlib or zstd, but read
50-66 ns a row with zlib, 27-49 with zstd; this layout 0.31-0.38 and 13-27 ns a row. Here zlib
only touches the streams it halves (integers, few distinct values) while the decimals are
stored, so a faster codec would gain little: the standard library's zlib is used.
"""

from __future__ import annotations

import io
import math
import struct
import warnings
import zlib
from collections.abc import Mapping, Sequence

import numpy as np

from .frame import BOUNDARY_CODE, BOUNDARY_FLAG, INT_COLUMNS, DumpError, Frame

__all__ = ["MAGIC", "VERSION", "encode_frame", "is_compressed", "read_frame"]

#: The first bytes of every version-2 frame.
MAGIC = b"\x89LDZ\r\n\x1a\x8a"
#: The format version this module writes (1 is LIGGGHTS' own layout, read by ``frames``).
VERSION = 2

_HEAD = np.dtype(
    [
        ("magic", "S8"),
        ("version", "<u2"),
        ("flags", "<u2"),
        ("ncol", "<u4"),
        ("step", "<i8"),
        ("natoms", "<i8"),
        ("boundary", "<i4", (6,)),
        ("box", "<f8", (6,)),
        ("tilt", "<f8", (3,)),
        ("names_bytes", "<u4"),
        ("size", "<u8"),
        ("crc32", "<u4"),
    ]
)
_BLOCK = np.dtype(
    [
        ("method", "u1"),
        ("k", "u1"),
        ("width", "u1"),
        ("reserved", "u1"),
        ("n_exc", "<u4"),
        ("crc32", "<u4"),
        ("size", "<u8"),
    ]
)
_STREAM = np.dtype([("codec", "u1"), ("size", "<u8")])
# the same layouts, read faster
_HEAD_STRUCT, _BLOCK_STRUCT, _STREAM_STRUCT = (
    struct.Struct("<8sHHIqq6i6d3dIQI"),
    struct.Struct("<BBBBIIQ"),
    struct.Struct("<BQ"),
)
_INT = {1: "<i1", 2: "<i2", 4: "<i4", 8: "<i8"}
_RAW, _DECIMAL, _CONSTANT = 0, 1, 2
_STORED, _ZLIB = 0, 1
_EACH = 255  # k of a value without a short decimal form
_MAX_K = 22  # 10**22 is the largest power of ten that is an exact double
_MAX_DIGITS = 15  # 10**15 < 2**53: m stays an exact double
_EXC_BYTES = 12  # an exception: its row (uint32) and its float64
_LEVEL = 6  # zlib level (measured: 1 is 5 % larger and no faster to read)
_ZLIB_GAIN = 2  # a stream is compressed if that makes it this many times smaller
_PROBE_BYTES = 4096
_NAMES_MAX = 1 << 16
_MAX_ATOMS = 1 << 32  # rows of exceptions are uint32
_POW10 = 10.0 ** np.arange(_MAX_K + 1)  # exact doubles
_POW10_INT = 10 ** np.arange(19, dtype=np.int64)


def is_compressed(head: bytes) -> bool:
    """Whether bytes that start a frame start a version-2 (or later) frame."""
    return head[: len(MAGIC)] == MAGIC


# ----------------------------------------------------------------------------- writing


def _stream(data: bytes) -> bytes:
    """One stream: zlib where that halves it, else stored (decompressing costs more than it saves).

    A stream whose first 4 kB zlib level 1 does not shrink to 0.6 is stored without trying level 6
    on all of it (random low digits: trying took most of a conversion's time)."""
    probe = _PROBE_BYTES if len(data) > 2 * _PROBE_BYTES else 0
    if probe and len(zlib.compress(data[:probe], 1)) > 0.6 * probe:
        packed = data
    else:
        packed = zlib.compress(data, _LEVEL) if data else b""
    if data and len(packed) <= len(data) // _ZLIB_GAIN:
        return np.array([(_ZLIB, len(packed))], _STREAM).tobytes() + packed
    return np.array([(_STORED, len(data))], _STREAM).tobytes() + data


def _decimals(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``m`` (int64) and ``k`` (uint8, 255 where ``v`` has no exact short decimal form)."""
    n = len(v)
    bits = v.view(np.int64)
    m = np.zeros(n, np.int64)
    k = np.full(n, _EACH, np.uint8)
    k[bits == 0] = 0  # +0.0 (not -0.0: its sign would be lost)
    todo = np.flatnonzero((bits != 0) & np.isfinite(v) & (v != 0))
    with np.errstate(over="ignore", invalid="ignore"):
        exp10 = np.floor(np.log10(np.abs(v[todo]))).astype(np.int64)
        for digits in range(1, _MAX_DIGITS + 1):
            if not len(todo):
                break
            kk = np.clip(digits - 1 - exp10, 0, _MAX_K)
            mm = np.rint(v[todo] * _POW10[kk])
            fits = (np.abs(mm) < 2.0**53) & (digits - 1 - exp10 <= _MAX_K)
            mm = np.where(fits, mm, 0.0)
            # the reader divides m * 10**(kc - k) by 10**kc: the same number, so the same double
            back = _from_decimals(mm, kk.astype(np.uint8))
            good = fits & (back.view(np.int64) == bits[todo])
            m[todo[good]] = mm[good].astype(np.int64)
            k[todo[good]] = kk[good]
            todo, exp10 = todo[~good], exp10[~good]
    return m, k


def _from_decimals(m: np.ndarray, k: np.ndarray) -> np.ndarray:
    """``m / 10**k`` as float64 (``m`` exact doubles; one correctly rounded division)."""
    return np.divide(m, np.take(_POW10, k))


def _width(lo: int, hi: int) -> int:
    """Bytes of the narrowest signed integer that holds ``lo`` to ``hi``."""
    for width in (1, 2, 4):
        if -(1 << (8 * width - 1)) <= lo and hi < 1 << (8 * width - 1):
            return width
    return 8


def _fixed_point(m: np.ndarray, k: np.ndarray):
    """The column as integers of one power of ten: ``(kc, width, m', exceptions)``, or None.

    ``v == m' / 10**kc`` for every value with ``k <= kc`` (``m' = m * 10**(kc - k)``, exact
    while ``|m'| < 2**53``); values with a larger ``k`` or without a decimal form are exceptions.
    ``kc`` is the one that takes fewest bytes: ``width`` a value, plus 12 an exception.
    """
    n = len(m)
    ok = k != _EACH
    stats = []  # (k, smallest m, largest m, count) per k, ascending; Python ints: exact
    for kk in np.unique(k[ok]):
        mk = m[k == kk]
        stats.append((int(kk), int(mk.min()), int(mk.max()), len(mk)))
    best, count = None, 0
    for kc, _, _, c in stats:
        count += c
        lo = min(mn * 10 ** (kc - kk) for kk, mn, _, _ in stats if kk <= kc)
        hi = max(mx * 10 ** (kc - kk) for kk, _, mx, _ in stats if kk <= kc)
        if max(-lo, hi) >= 2**53:
            break  # a larger kc only makes m' larger
        cost = _width(lo, hi) * n + _EXC_BYTES * (n - count)
        if best is None or cost < best[0]:
            best = (cost, kc, _width(lo, hi))
    if best is None or best[0] >= 8 * n:
        return None
    _, kc, width = best
    rep = ok & (k <= kc)
    scale = np.where(rep, _POW10_INT[np.clip(kc - k.astype(np.int64), 0, 18)], 0)  # 10**19 > 2**53
    return kc, width, (m * scale).astype(_INT[width]), ~rep


def _planes(v: np.ndarray) -> list[bytes]:
    """The 8 byte planes of float64 values: all first bytes, all second bytes, ..."""
    b = np.ascontiguousarray(v, dtype="<f8").view(np.uint8).reshape(-1, 8)
    return [b[:, j].tobytes() for j in range(8)]


def _encode_column(a: np.ndarray) -> bytes:
    v = np.ascontiguousarray(a, dtype="<f8")  # every value is read back as float64 (as version 1)
    n = len(v)
    bits = v.view(np.int64)
    constant = n and bits[0] == bits.min() == bits.max()
    fixed = None if constant or not n else _fixed_point(*_decimals(v))
    if constant:
        parts = [_stream(v[:1].tobytes())]
        head = (_CONSTANT, 0, 0, 0)
    elif fixed is not None:
        kc, width, mp, exc = fixed
        parts = [_stream(mp.tobytes())]
        n_exc = int(exc.sum())
        if n_exc:
            parts += [_stream(np.flatnonzero(exc).astype("<u4").tobytes()), _stream(v[exc].tobytes())]
        head = (_DECIMAL, kc, width, n_exc)
    else:
        parts = [_stream(plane) for plane in _planes(v)]
        head = (_RAW, 0, 0, 0)
    body = b"".join(parts)
    block = np.array([(head[0], head[1], head[2], 0, head[3], zlib.crc32(body), len(body))], _BLOCK)
    return block.tobytes() + body


def encode_frame(
    step: int,
    columns: Mapping[str, np.ndarray],
    box,
    boundary: Sequence[str] = ("ff", "ff", "ff"),
    tilt=None,
) -> bytes:
    """One frame in format version 2, checked to decode to exactly ``columns``.

    Parameters
    ----------
    step : int
        Timestep.
    columns : mapping of str -> array_like
        Per-atom columns in file order (names without spaces); read back as float64, or as
        int64 for :data:`~liggghts_drum.frames.frame.INT_COLUMNS`, as from a version-1 file.
    box : array_like, shape (3, 2)
        ``lo, hi`` per dimension, m.
    boundary : sequence of 3 str
        Boundary flags (``ff``, ``pp``, ...).
    tilt : array_like of 3, optional
        ``xy xz yz`` of a triclinic box, m.

    Returns
    -------
    bytes

    Raises
    ------
    ValueError
        No columns, columns of different lengths, 2**32 atoms or more, or a name that is empty or
        holds a space.
    """
    names = list(columns)
    arrs = [np.asarray(columns[c]) for c in names]
    if not names:
        raise ValueError("a frame needs at least one column")
    if any(not c or any(ch.isspace() for ch in c) for c in names) or len(set(names)) != len(names):
        raise ValueError(f"column names must be unique and without spaces: {names}")
    n = len(arrs[0])
    if any(a.ndim != 1 or len(a) != n for a in arrs):
        raise ValueError("all columns must have the same length")
    if n >= _MAX_ATOMS:
        raise ValueError(f"{n} atoms: a frame holds fewer than {_MAX_ATOMS}")
    name_bytes = " ".join(names).encode()
    if len(name_bytes) > _NAMES_MAX:
        raise ValueError(f"column names take {len(name_bytes)} bytes, more than {_NAMES_MAX}")
    blocks = [_encode_column(a) for a in arrs]
    payload = name_bytes + b"".join(blocks)
    head = np.zeros(1, _HEAD)
    head["magic"], head["version"], head["flags"] = MAGIC, VERSION, int(tilt is not None)
    head["ncol"], head["step"], head["natoms"] = len(names), int(step), n
    head["boundary"] = [BOUNDARY_CODE[f[j]] for f in boundary for j in (0, 1)]
    head["box"] = np.asarray(box, dtype=float).reshape(6)
    if tilt is not None:
        head["tilt"] = np.asarray(tilt, dtype=float).reshape(3)
    head["names_bytes"], head["size"] = len(name_bytes), len(payload)
    raw = head.tobytes()
    frame = raw[:-4] + np.uint32(zlib.crc32(raw[:-4])).astype("<u4").tobytes() + payload
    _check_round_trip(frame, names, arrs)
    return frame


def _check_round_trip(frame: bytes, names: list, arrs: list) -> None:
    """Decode ``frame`` again and compare every value bit for bit with its float64 (the writer's
    guarantee; integer columns are read as those float64 made integers, as from version 1)."""
    got, _ = read_frame(io.BytesIO(frame), "<encoded frame>", 0, None, (), len(frame), finite=False)
    for c, a in zip(names, arrs):
        want = np.asarray(a, dtype=np.float64)
        want = want.astype(np.int64) if c in INT_COLUMNS else want.view(np.int64)
        if not np.array_equal(
            got[c] if c in INT_COLUMNS else got[c].view(np.int64), want
        ):  # never expected: the encoder checks each value with the reader's arithmetic
            raise RuntimeError(f"column {c!r} of step {got.step} does not read back exactly")


# ----------------------------------------------------------------------------- reading


def _cut(path, off, step=None):
    what = "header" if step is None else f"step {step}"
    warnings.warn(f"{path} at byte {off}: truncated last frame ({what}) dropped", stacklevel=5)
    return None, off


def read_frame(fh, path: str, off: int, columns, optional, file_size: int, *, finite: bool = True):
    """The version-2 frame at byte ``off`` of ``fh`` (positioned there) and the next offset.

    Parameters
    ----------
    fh : binary file
        Positioned at ``off``, at a frame that :func:`is_compressed`.
    path : str
        For messages.
    off : int
        Byte offset of the frame.
    columns : sequence of str or None
        Columns to decode (None: all); one the frame lacks raises :class:`DumpError`.
    optional : sequence of str
        Also decode these if the frame has them.
    file_size : int
        Bytes in the file: a frame that claims more than is there is a cut last frame.
    finite : bool
        Refuse a NaN or inf in a column decoded (as the text and version-1 readers do); the
        writer's own check reads them back.

    Returns
    -------
    (Frame or None, int)
        ``(None, off)`` for a cut last frame (with a ``UserWarning``).
    """

    def bad(at, why):
        return DumpError(path, 0, why, offset=at)

    raw = fh.read(_HEAD.itemsize)
    if len(raw) < _HEAD.itemsize:
        return _cut(path, off)
    h = _HEAD_STRUCT.unpack(raw)
    version = h[1]
    if version != VERSION:
        raise bad(
            off,
            f"compressed binary dump of format version {version}: this liggghts_drum reads versions 1 "
            f"(LIGGGHTS' layout) and {VERSION}; a newer liggghts_drum wrote it",
        )
    if zlib.crc32(raw[:-4]) != h[-1]:
        raise bad(off, "corrupt frame header (its checksum does not match)")
    flags, ncol, step, natoms = h[2:6]
    bnd, box, tilt = h[6:12], h[12:18], h[18:21]
    nb, size = h[21], h[22]
    if not (0 <= natoms < _MAX_ATOMS and step >= 0 and 1 <= ncol and nb <= size and nb <= _NAMES_MAX):
        raise bad(off, f"frame header out of range (step {step}, atoms {natoms}, columns {ncol})")
    if any(b not in BOUNDARY_FLAG for b in bnd):
        raise bad(off + 32, f"bad boundary codes {bnd} in the header of step {step} (0..3 expected)")
    if not all(math.isfinite(x) for x in box + tilt):
        raise bad(off + 56, f"box bounds of step {step} are not finite numbers: {list(box + tilt)}")
    box = np.array(box).reshape(3, 2)
    tilt = np.array(tilt) if flags & 1 else None
    start = off + _HEAD.itemsize
    if start + size > file_size:
        return _cut(path, off, step)
    body = fh.read(size)
    if len(body) < size:
        return _cut(path, off, step)
    try:
        names = body[:nb].decode().split(" ")
    except UnicodeDecodeError:
        names = []
    if len(names) != ncol or len(set(names)) != ncol:
        raise bad(start, f"frame at step {step}: its column names do not fit its {ncol} columns")
    if columns is None:
        want = set(names)
    else:
        missing = [c for c in columns if c not in names]
        if missing:
            raise bad(off, f"dump lacks column(s) {missing}; frame at step {step} has {names}")
        want = set(columns) | set(optional)
    view = memoryview(body)
    cols: dict[str, np.ndarray] = {}
    pos = nb
    for name in names:
        b = _BLOCK_STRUCT.unpack_from(body, pos) if pos + _BLOCK.itemsize <= size else (0,) * 7
        lo, end = pos + _BLOCK.itemsize, pos + _BLOCK.itemsize + b[6]
        if end > size:
            raise bad(start + pos, f"frame at step {step}: column {name!r} runs past the frame's {size} bytes")
        if name in want:
            try:
                if zlib.crc32(view[lo:end]) != b[5]:
                    raise _Bad("its checksum does not match")
                v = _decode_block(b, view[lo:end], natoms, finite)
            except _Bad as exc:
                what = str(exc)
                if what.startswith("not a finite"):
                    raise bad(start + pos, f"corrupt atom row in step {step}: {what} in column {name!r}") from None
                raise bad(start + pos, f"corrupt column {name!r} in step {step} ({what})") from None
            cols[name] = v.astype(np.int64) if name in INT_COLUMNS else v
        pos = end
    if pos != size:
        raise bad(start + pos, f"frame at step {step}: {size - pos} bytes after its last column")
    boundary = tuple(BOUNDARY_FLAG[bnd[2 * j]] + BOUNDARY_FLAG[bnd[2 * j + 1]] for j in range(3))
    frame = Frame(step=step, box=box, boundary=boundary, columns=cols, source=path, line=0, tilt=tilt, offset=off)
    return frame, start + size


class _Bad(Exception):
    """What is wrong with a column block (read_frame names the file, byte, step and column)."""


def _streams(data: memoryview, sizes: list[int]) -> list:
    """The block's streams, decompressed, each checked against the size it must have."""
    out, pos, end = [], 0, len(data)
    for want in sizes:
        if pos + _STREAM.itemsize > end:
            raise _Bad("it ends inside a stream header")
        codec, n = _STREAM_STRUCT.unpack_from(data, pos)
        pos += _STREAM.itemsize
        if pos + n > end:
            raise _Bad("a stream runs past its end")
        raw = data[pos : pos + n]
        if codec == _ZLIB:
            try:
                raw = zlib.decompress(raw, bufsize=want or 1)
            except zlib.error as exc:
                raise _Bad(f"corrupt compressed data: {exc}") from None
        elif codec != _STORED:
            raise _Bad(f"unknown stream codec {codec}")
        if len(raw) != want:
            raise _Bad(f"a stream of {len(raw)} bytes where {want} belong")
        out.append(raw)
        pos += n
    if pos != end:
        raise _Bad("bytes after its last stream")
    return out


def _decode_block(head: tuple, data: memoryview, n: int, finite: bool = True) -> np.ndarray:
    """One column's float64 values from its block (``head``: the block header's fields); with
    ``finite``, a NaN or inf raises :class:`_Bad`."""
    method, kc, width, _, n_exc = head[:5]
    if method == _DECIMAL and width in _INT and kc <= _MAX_K and n_exc <= n:
        parts = _streams(data, [width * n, 4 * n_exc, 8 * n_exc] if n_exc else [width * n])
        m = np.frombuffer(parts[0], _INT[width])
        v = np.divide(m, _POW10[kc]) if kc else m.astype(np.float64)  # finite: |m| < 2**63
        if n_exc:
            at = np.frombuffer(parts[1], "<u4")
            if int(at.max()) >= n:
                raise _Bad(f"an exception at row {int(at.max())} of {n}")
            v[at] = _finite(np.frombuffer(parts[2], "<f8"), finite)
        return v
    if method == _CONSTANT:
        (raw,) = _streams(data, [8])
        return np.full(n, _finite(np.frombuffer(raw, "<f8"), finite)[0])
    if method == _RAW:
        b = np.empty((n, 8), np.uint8)
        for j, plane in enumerate(_streams(data, [n] * 8)):
            b[:, j] = np.frombuffer(plane, np.uint8)
        return _finite(b.view("<f8").reshape(n), finite)
    raise _Bad(f"unknown block (method {method}, k {kc}, width {width}, exceptions {n_exc})")


def _finite(v: np.ndarray, finite: bool = True) -> np.ndarray:
    """``v`` if every value is finite (or ``finite`` is False), else :class:`_Bad` for the first
    that is not."""
    if finite and not np.isfinite(v).all():
        raise _Bad(f"not a finite number ({float(v[~np.isfinite(v)][0])!r})")
    return v
