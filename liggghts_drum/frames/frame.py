"""A dump frame (:class:`Frame`), the error of a malformed dump (:class:`DumpError`), and the
values every format shares: which columns are integers, LIGGGHTS' boundary codes."""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from ..errors import InputError

#: Columns stored as integers (everything else is float64).
INT_COLUMNS = frozenset({"id", "type", "mol", "proc", "procp1", "ix", "iy", "iz"})

# A boundary flag of Frame.boundary as LIGGGHTS' Domain::boundary code, in both binary versions
BOUNDARY_CODE = {"p": 0, "f": 1, "s": 2, "m": 3}
BOUNDARY_FLAG = {v: k for k, v in BOUNDARY_CODE.items()}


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
