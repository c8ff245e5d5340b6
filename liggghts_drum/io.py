"""Small file helpers shared by runners and sweeps: atomic writes, run-folder records."""

from __future__ import annotations

import json
import logging
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

log = logging.getLogger(__name__)


def _umask() -> int:
    """The process's umask (reading it means setting it; it is put straight back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` so a reader never sees a half-written file (tmp + rename)."""
    return atomic_write(path, lambda fh: fh.write(text))


def atomic_write(path: str | Path, write: Callable[[IO], object], *, binary: bool = False) -> Path:
    """Call ``write`` on a temporary file beside ``path`` (text, or bytes with ``binary``), then rename
    it over ``path``: a reader sees the old file or the new one, and a failed write leaves the old one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        # mkstemp makes the file 0600; a record in a shared project folder must be as readable as any
        # file the user writes there, so it gets the mode open() would give it (0666 less the umask)
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", encoding="utf-8") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def _default(o: Any):
    if hasattr(o, "item"):
        return o.item()  # numpy scalars
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_json(path: str | Path, data: dict) -> Path:
    """Atomically write ``data`` as indented JSON (numpy scalars and paths allowed)."""
    return atomic_write_text(path, json.dumps(data, indent=2, sort_keys=False, default=_default) + "\n")


def read_json(path: str | Path) -> dict | None:
    """The JSON object in ``path``, or None if it is missing or unreadable.

    The one reader of the package's records (``run.json``, ``point.json``, ``summary.json``, a
    results store's ``record.json``), so the one place that says so when one is broken: a file
    that is there but does not parse as a JSON object (truncated, corrupt, unreadable) is named in
    a warning, once per process and version of the file, and read as missing, so whatever it
    recorded counts as not done. A missing file is silent (it is the usual "not yet").
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as exc:
        _warn_unreadable(path, getattr(exc, "strerror", None) or str(exc))
        return None
    if not isinstance(data, dict):
        _warn_unreadable(path, f"a JSON {type(data).__name__}, not an object")
        return None
    return data


_WARNED: set[tuple] = set()


def _warn_unreadable(path: Path, why: str) -> None:
    try:
        st = path.stat()
        version = (st.st_size, st.st_mtime_ns)
    except OSError:
        version = None
    key = (os.path.abspath(path), version)  # not resolve(): a symlink loop raises there (Python 3.11)
    if key not in _WARNED:
        _WARNED.add(key)
        log.warning("%s: unreadable (%s); read as missing, so what it records counts as not done", path, why)
