"""Which files are a folder's dumps, in which order (step order, whatever the shell did), and in
which format (told by their first bytes, not their names)."""

from __future__ import annotations

import glob as _glob
import os
import re
from collections.abc import Iterable
from pathlib import Path

from ..layout import COLUMNS_FILE, DUMP_PATTERNS
from .binary import HEAD_BYTES
from .text import ITEM

_NUM = re.compile(r"(\d+)")


def _natural_key(path: str):
    # dump.200.txt must come before dump.1000.txt
    return [int(t) if t.isdigit() else t for t in _NUM.split(path)]


def dump_files(folder: str | os.PathLike) -> list[str]:
    """The dump files directly in ``folder`` (:data:`liggghts_drum.layout.DUMP_PATTERNS`), in step order.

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
            head = fh.read(HEAD_BYTES)
    except OSError:
        return "text"  # the text reader reports why it cannot be read
    if head[:2] == b"\x1f\x8b" or p.endswith(".gz"):
        return "gzip"
    if head.lstrip().startswith(ITEM) or b"\0" not in head:
        return "text"
    return "binary"
