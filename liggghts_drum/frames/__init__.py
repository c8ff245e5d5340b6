"""Streaming reader and writer for LIGGGHTS ``dump custom`` files: text, gzipped text, binary.

Both engines (LIGGGHTS and the numpy DEM) write these formats, so everything downstream
(:mod:`liggghts_drum.analysis`) reads trajectories only through :func:`iter_frames`, which
tells the formats apart by a file's first bytes (:func:`dump_format`), not its name.

This module is the package's face: :class:`Frame`, :class:`DumpError`, :func:`iter_frames`,
:func:`read_frames`, :func:`write_dump` and the rules for a folder's dumps (:func:`dump_files`,
:func:`expand_paths`, :func:`dump_format`). The rest lives where it is done:

* :mod:`.frame`: the :class:`Frame` record, :class:`DumpError`, the integer columns;
* :mod:`.files`: which files are the dumps, in step order, and their format;
* :mod:`.text`: the ``dump custom`` text reader (chunked, one ``pandas`` call a frame) and writer;
* :mod:`.binary`: LIGGGHTS 3.8's binary layout (format version 1; names in
  :data:`~.binary.COLUMNS_FILE`), read frame by frame with version 2;
* :mod:`.codec`: format version 2, the compressed lossless frames ``convert-dumps`` writes
  (about a quarter to a third of the text's size);
* :mod:`.bodies`: :func:`~.bodies.collapse_bodies`, a multisphere body's rows as one particle.

A truncated *last* frame (the writer was killed) is dropped with a warning; any other
inconsistency, and a file that cannot be read or decompressed to its end, raises
:class:`DumpError` (an :class:`~liggghts_drum.errors.InputError`: exit status 2) naming the
file and the line.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence

import numpy as np

from .binary import BinFrame
from .binary import frames_in_file as _binary_frames
from .binary import write_frame as _write_binary
from .files import dump_files, dump_format, expand_paths
from .frame import DumpError, Frame
from .text import frames_in_file as _text_frames
from .text import parse_task as _parse_task
from .text import write_frame as _write_text

__all__ = [
    "DumpError",
    "Frame",
    "dump_files",
    "dump_format",
    "expand_paths",
    "iter_frames",
    "read_frames",
    "write_dump",
]


def _raw_frames(paths, columns, optional, every) -> Iterator:
    k = 0
    names_cache: dict = {}  # binary dumps: column names per folder
    for path in expand_paths(paths):
        if dump_format(path) == "binary":
            frames = _binary_frames(path, columns, optional, names_cache)
        else:
            frames = _text_frames(path, columns, optional)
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
            if isinstance(raw, BinFrame):  # nothing to parse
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
        no names: given a path, the names go to :data:`~.binary.COLUMNS_FILE` beside it; a file object
        gets the values only). ``float_format`` is then unused.
    compressed : bool
        With ``binary``: write format version 2 instead, lossless and about a quarter to a third
        of the text's size (:mod:`.codec`; LIGGGHTS does not read it). The
        names are in each frame; given a path, :data:`~.binary.COLUMNS_FILE` is written beside it too.
    """
    if compressed and not binary:
        raise ValueError("compressed=True needs binary=True")
    if binary:
        _write_binary(path_or_file, step, columns, box, boundary, append, compressed)
    else:
        _write_text(path_or_file, step, columns, box, boundary, float_format, append)
