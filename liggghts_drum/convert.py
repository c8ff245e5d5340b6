"""``convert-dumps``: rewrite dump files in another format (text, compressed binary, LIGGGHTS binary).

Old runs wrote text ``dump custom`` files. ``--to bin`` (the default) writes binary dump format
version 2 (:mod:`liggghts_drum.frames.codec`): lossless, a quarter to a third of the text's bytes,
and read several times faster than text, so converting once gives old runs the new analysis
speed on less disk. ``--to liggghts-bin`` writes format version 1 instead, the layout LIGGGHTS
3.8 itself writes for a name ending ``.bin`` (:func:`~.frames.write_dump` with ``binary=True``:
8 bytes a value, as large as the text). Either binary holds exactly the float64 values the text
reader produced, so ``analyze`` gives the same results from each (tests/unit/test_dump_binary.py);
the analysis reads both versions. Binary → text writes ``%.17g``, which reads back to the same
float64 values.

Each input file becomes one output file of the same frames in ``-o DIR``, named like the
input with ``.txt``/``.gz`` replaced by ``.bin`` (or ``.bin`` by ``.txt``); binary outputs get
the column names in ``DIR/dump.columns`` (version 2 frames also name them themselves). A
truncated last frame is dropped with a warning, as the analysis does; a corrupt frame stops with
``error: FILE:LINE: …`` (exit status 2) and leaves no partial output file.
"""

from __future__ import annotations

import logging
import os
import time
from pathlib import Path

from .errors import InputError
from .frames import dump_format, expand_paths, iter_frames, write_dump

__all__ = ["ANALYSIS_COLUMNS", "TARGETS", "convert_dumps"]

log = logging.getLogger(__name__)

#: ``--columns analysis``: what :mod:`liggghts_drum.analysis` reads (omega of the axis only).
ANALYSIS_COLUMNS = ("id", "mol", "x", "y", "z", "vx", "vy", "vz", "omega{axis}", "radius", "mass")
#: ``--to``: binary format version 2 (compressed), version 1 (LIGGGHTS' layout), ``%.17g`` text.
TARGETS = ("bin", "liggghts-bin", "text")


def _out_name(path: str, to: str) -> str:
    name = os.path.basename(path)
    for ext in (".gz", ".txt", ".bin"):
        if name.endswith(ext):
            name = name[: -len(ext)]
    return name + (".txt" if to == "text" else ".bin")


def convert_dumps(paths, out_dir, *, to: str = "bin", columns: str = "all", axis: str = "z", force: bool = False):
    """Convert dump files; returns a dict of counts and sizes.

    Parameters
    ----------
    paths : str, path or list
        Dump files or globs (either format, found by content).
    out_dir : str or path
        Folder for the converted files (created).
    to : {"bin", "liggghts-bin", "text"}
        Binary format version 2 (compressed, lossless), version 1 (LIGGGHTS' own layout), or
        ``%.17g`` text.
    columns : {"all", "analysis"}
        ``analysis`` keeps only :data:`ANALYSIS_COLUMNS` that the dump has (smaller files).
    axis : {"x", "y", "z"}
        The drum axis, for ``columns="analysis"``.
    force : bool
        Overwrite existing output files.

    Raises
    ------
    InputError
        Bad option, no such file, an output that exists (without ``force``) or that would
        overwrite its input; :class:`~.frames.DumpError` for a corrupt input.
    """
    if to not in TARGETS:
        raise InputError("--to", to, "bin (compressed), liggghts-bin (LIGGGHTS' layout) or text")
    if columns not in ("all", "analysis"):
        raise InputError("--columns", columns, "all or analysis")
    if axis not in ("x", "y", "z"):
        raise InputError("--axis", axis, "x, y or z")
    try:
        files = expand_paths(paths)
    except FileNotFoundError as exc:
        raise InputError("dump", paths, f"existing dump files or globs ({exc})") from None
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("-o", str(out), "a folder for the converted dumps (this is a file)")
    targets = [out / _out_name(f, to) for f in files]
    if len(set(targets)) != len(targets):
        raise InputError("dump", files, "files with different names (two would convert to the same output)")
    for f, t in zip(files, targets):
        if t.exists() and t.resolve() == Path(f).resolve():
            raise InputError("-o", str(out), f"another folder than the input's ({f} would be overwritten)")
        if t.exists() and not force:
            raise InputError("-o", str(out), f"a folder without {t.name} (exists; --force overwrites)")
    keep = None
    if columns == "analysis":
        keep = [c.format(axis=axis) for c in ANALYSIS_COLUMNS]
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    n_frames = n_rows = bytes_in = bytes_out = 0
    for f, target in zip(files, targets):
        tmp = target.with_name(target.name + ".part")
        try:
            with open(tmp, "wb") as fh:
                for fr in iter_frames(f):
                    cols = fr.columns if keep is None else {k: v for k, v in fr.columns.items() if k in keep}
                    if to != "text":
                        write_dump(fh, fr.step, cols, fr.box, boundary=fr.boundary, binary=True, compressed=to == "bin")
                        names = list(cols)
                    else:
                        write_dump(fh, fr.step, cols, fr.box, boundary=fr.boundary, float_format="%.17g")
                    n_frames += 1
                    n_rows += fr.natoms
            if to != "text" and n_frames:
                from .frames.binary import write_columns_file

                try:
                    write_columns_file(out, names)
                except ValueError as exc:
                    raise InputError("-o", str(out), f"a folder for dumps of one layout ({exc})") from None
            os.replace(tmp, target)
        finally:
            tmp.unlink(missing_ok=True)
        bytes_in += os.path.getsize(f)
        bytes_out += os.path.getsize(target)
        log.debug("%s -> %s (%s)", f, target, dump_format(f))
    dt = time.perf_counter() - t0
    result = {
        "files": len(files),
        "frames": n_frames,
        "rows": n_rows,
        "bytes_in": bytes_in,
        "bytes_out": bytes_out,
        "seconds": dt,
        "out_dir": str(out),
    }
    log.info(
        "converted %d file(s), %d frames, %d rows: %.3g MB -> %.3g MB (x%.2f) in %.1f s",
        len(files),
        n_frames,
        n_rows,
        bytes_in / 1e6,
        bytes_out / 1e6,
        bytes_out / max(bytes_in, 1),
        dt,
    )
    return result
