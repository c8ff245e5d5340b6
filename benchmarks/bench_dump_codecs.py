"""Candidate encodings of binary dumps side by side: bytes a row and CPU time to read a frame back.

Usage::

    python benchmarks/bench_dump_codecs.py DUMP.txt [DUMP.txt ...] [--frames 40] [--repeats 3]

Each text dump's frames (the last ``--frames``) are encoded column by column in every candidate,
checked to decode to the same float64 values bit for bit, and the decoding of the columns the
analysis reads (``x y z vx vy vz omegaz radius mass``, those the dump has) is timed in CPU seconds
(``time.process_time``, this process after its imports), the candidates interleaved ``--repeats``
times and the median taken. Candidates:

* ``float64``: the values as LIGGGHTS' ``.bin`` holds them (format version 1), then zlib 6,
  zstd 3 or lz4 (the last two if ``zstandard`` / ``lz4`` import) on each column;
* ``float64 shuffled``: the same after a byte transpose (all first bytes, then all second ...);
* ``decimal, k per value``: each value as ``m / 10**k`` with its own ``k`` (one byte each),
  ``m`` as 16 stored low bits and the rest; ``k`` and the high part zlib'd (or zstd'd) where
  that halves them;
* ``decimal, k per column``: :mod:`liggghts_drum.frames.codec` (format version 2, what
  ``convert-dumps`` writes), read through its own reader.

Sizes are the encoded columns (no frame headers) per row and as a fraction of the text's bytes.
"""

from __future__ import annotations

import argparse
import io
import statistics
import sys
import time
import zlib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

READ = ("x", "y", "z", "vx", "vy", "vz", "omegaz", "radius", "mass")


def _codecs() -> dict:
    out = {"zlib6": (lambda b: zlib.compress(b, 6), zlib.decompress)}
    try:
        import zstandard

        out["zstd3"] = (zstandard.ZstdCompressor(level=3).compress, zstandard.ZstdDecompressor().decompress)
    except ImportError:
        pass
    try:
        import lz4.frame

        out["lz4"] = (lz4.frame.compress, lz4.frame.decompress)
    except ImportError:
        pass
    return out


def _float64(cols: dict, comp, shuffle: bool) -> dict:
    enc = {}
    for c, v in cols.items():
        b = np.ascontiguousarray(v, "<f8")
        raw = np.ascontiguousarray(b.view(np.uint8).reshape(-1, 8).T).tobytes() if shuffle else b.tobytes()
        enc[c] = (comp(raw), len(b))
    return enc


def _float64_read(enc: dict, decomp, shuffle: bool) -> dict:
    out = {}
    for c in READ:
        if c in enc:
            data, n = enc[c]
            raw = decomp(data)
            if shuffle:
                out[c] = np.frombuffer(raw, np.uint8).reshape(8, n).T.copy().view("<f8").reshape(n)
            else:
                out[c] = np.frombuffer(raw, "<f8")
    return out


def _per_value_k(cols: dict, comp) -> dict:
    from liggghts_drum.frames.codec import _decimals

    enc = {}
    for c, v in cols.items():
        m, k = _decimals(np.ascontiguousarray(v, "<f8"))
        if (k == 255).any():
            raise ValueError(f"column {c}: a value without a short decimal form")
        lo = (m & 0xFFFF).astype("<u2").tobytes()
        h = m >> 16
        hi = h.astype("<i1" if -128 <= h.min() and h.max() < 128 else "<i4")
        streams = []
        for raw in (k.tobytes(), hi.tobytes()):
            z = comp(raw)
            streams.append((z, True) if len(z) <= len(raw) // 2 else (raw, False))
        enc[c] = (streams, lo, hi.dtype.str)
    return enc


def _per_value_k_read(enc: dict, decomp) -> dict:
    from liggghts_drum.frames.codec import _POW10

    out = {}
    for c in READ:
        if c in enc:
            streams, lo, dt = enc[c]
            kb, hb = (decomp(d) if z else d for d, z in streams)
            v = np.multiply(np.frombuffer(hb, dt), 65536.0)
            v += np.frombuffer(lo, "<u2")
            out[c] = np.divide(v, np.take(_POW10, np.frombuffer(kb, np.uint8)))
    return out


def _size(enc: dict, kind: str) -> int:
    if kind == "float64":
        return sum(len(d) for d, _ in enc.values())
    if kind == "k per value":
        return sum(sum(len(d) for d, _ in s) + len(lo) for s, lo, _ in enc.values())
    return len(enc)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dumps", nargs="+")
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    from liggghts_drum.frames import codec as dumpcodec
    from liggghts_drum.frames import iter_frames

    codecs = _codecs()
    for path in a.dumps:
        frames = list(iter_frames(path))[-a.frames :]
        rows = sum(f.natoms for f in frames)
        text = _text_bytes(path, len(frames))
        print(
            f"\n{path}: {len(frames)} frames, {rows:,} rows, {len(frames[0].names)} columns, "
            f"text {text / rows:.1f} B/row"
        )
        cands = {}
        for name, (comp, decomp) in codecs.items():
            for shuffle in (False, True):
                label = f"float64{' shuffled' if shuffle else ''} + {name}"
                enc = [_float64(f.columns, comp, shuffle) for f in frames]
                size = sum(_size(e, "float64") for e in enc)
                cands[label] = (size, lambda enc=enc, d=decomp, s=shuffle: [_float64_read(e, d, s) for e in enc])
        for name in ("zlib6", "zstd3"):
            if name in codecs:
                comp, decomp = codecs[name]
                enc = [_per_value_k(f.columns, comp) for f in frames]
                size = sum(_size(e, "k per value") for e in enc)
                cands[f"decimal, k per value + {name}"] = (
                    size,
                    lambda enc=enc, d=decomp: [_per_value_k_read(e, d) for e in enc],
                )
        blobs = [dumpcodec.encode_frame(f.step, f.columns, f.box, f.boundary) for f in frames]
        size = sum(len(b) - dumpcodec._HEAD.itemsize for b in blobs)

        def read_v2(blobs=blobs, want=tuple(c for c in READ if c in frames[0])):
            return [dumpcodec.read_frame(io.BytesIO(b), "bench", 0, want, (), len(b))[0] for b in blobs]

        cands["decimal, k per column (format 2) + zlib6"] = (size, read_v2)
        for label, (_, read) in cands.items():  # every candidate gives back the text's values
            for f, g in zip(frames, read(), strict=True):
                for c in (c for c in READ if c in f):
                    assert np.array_equal(np.asarray(g[c], float).view(np.int64), f[c].astype(float).view(np.int64)), (
                        label
                    )
        times: dict = {label: [] for label in cands}
        for rep in range(a.repeats):
            order = list(cands) if rep % 2 == 0 else list(cands)[::-1]
            for label in order:
                c0 = time.process_time()
                cands[label][1]()
                times[label].append(time.process_time() - c0)
        for label, (size, _) in cands.items():
            t = statistics.median(times[label])
            print(
                f"  {label:42s} {size / rows:6.1f} B/row ({size / text:.3f} of text)  read {t / rows * 1e9:6.1f} ns/row"
            )
    return 0


def _text_bytes(path: str, last: int) -> int:
    """Bytes of the last ``last`` frames of a (plain) text dump, as the file holds them."""
    raw = Path(path).read_bytes()
    starts = [i for i in _find_all(raw, b"ITEM: TIMESTEP")]
    return len(raw) - starts[-last]


def _find_all(raw: bytes, what: bytes):
    at = raw.find(what)
    while at >= 0:
        yield at
        at = raw.find(what, at + 1)


if __name__ == "__main__":
    raise SystemExit(main())
