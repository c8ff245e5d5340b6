"""A run folder's layout: its subfolders and the names the solvers write in them, spelled here once.

In the spirit of signac's Job, a folder's names have one owner. :class:`liggghts_drum.runfolder.RunFolder`
names a run's subfolders through this module (and re-exports them for its callers); the deck renders
the names below into the LIGGGHTS input (:func:`deck_names`: the template spells none); the numpy
engine writes the same names; :mod:`liggghts_drum.frames` finds the dumps by them. It sits on the
lowest floor because all of those (the deck on floor 2, frames on 3, the run folder and both
engines on 4) name the same files.

Steps in the names: LIGGGHTS replaces the ``*`` of a dump's name by the step, padded to
:data:`DUMP_PAD` digits (``dump_modify pad``), and of a restart's name by the bare step.
"""

from __future__ import annotations

import re

#: The run folder's subfolders.
DUMPS_DIR = "dumps"
RESTART_DIR = "restart"
ANALYSIS_DIR = "analysis"
PARAVIEW_DIR = "paraview"

#: Digits of a dump's step (LIGGGHTS ``dump_modify pad``; the numpy engine pads the same).
DUMP_PAD = 10
#: A dump's format -> its file extension (LIGGGHTS picks its binary layout by the name ``*.bin``).
DUMP_EXTENSIONS = {"text": "txt", "bin": "bin"}
#: The names of a folder's dump files, both engines: text (LIGGGHTS' own, the first the deck's;
#: optionally gzipped) or binary.
TEXT_DUMP_PATTERNS = ("dump.*.txt", "dump.*.txt.gz")
DUMP_PATTERNS = (*TEXT_DUMP_PATTERNS, "dump.*.bin")
#: The binary dumps' column names, beside them (``dump.*`` matches it too; it is not a dump).
COLUMNS_FILE = "dump.columns"
#: The state LIGGGHTS holds before the first step (a dump custom text file beside the deck; compare
#: with ``initial.npz``), written by a deck that does not resume.
PLACED_DUMP = "initial_placed.txt"
#: The step in a dump's name, any format; and in a LIGGGHTS text dump's (optionally gzipped).
DUMP_STEP = re.compile(r"dump\.(\d+)\.")
TEXT_DUMP_STEP = re.compile(r"dump\.(\d+)\.txt(\.gz)?$")
#: Where a resumed LIGGGHTS run sets aside the dumps it will write again: ``dumps/superseded-<step>/``.
SUPERSEDED = "superseded-{step}"

#: LIGGGHTS' restart files in ``restart/``, and the step in their names.
RESTART_PATTERN = "restart.*.bin"
RESTART_STEP = re.compile(r"restart\.(\d+)\.bin$")
#: The restart LIGGGHTS writes into the run folder itself when stopped by SIGTERM (moved into ``restart/``).
FORCED_RESTART_PATTERN = "restart_forced_liggghts_*.data"
FORCED_RESTART_STEP = re.compile(r"_(\d+)\.data$")
#: The numpy engine's restart files in ``restart/``, and the step in their names.
STATE_PATTERN = "state.*.npz"
STATE_STEP = re.compile(r"state\.(\d+)\.npz$")


#: The LIGGGHTS input the deck writes for a first run, and for a run resumed from a restart at a step.
DECK_FILE = "in.liggghts"
RESUME_DECK = "in.resume.{step}.liggghts"
#: LIGGGHTS' log of a first run and of a resumed one (``-log``), and the pattern of all of them.
LOG_FILE = "log.liggghts"
RESUME_LOG = "log.resume.{step}.liggghts"
LOG_PATTERN = "log*.liggghts"


def deck_file(resume_step: int | None = None) -> str:
    """The deck's file name: the first run's, or the one resuming from the restart at ``resume_step``."""
    return DECK_FILE if resume_step is None else RESUME_DECK.format(step=resume_step)


def log_file(resume_step: int | None = None) -> str:
    """LIGGGHTS' log file name for the deck of :func:`deck_file` with the same ``resume_step``."""
    return LOG_FILE if resume_step is None else RESUME_LOG.format(step=resume_step)


def dump_name(step: int, ext: str = "txt") -> str:
    """A dump's file name at ``step`` (``ext``: a value of :data:`DUMP_EXTENSIONS`), as LIGGGHTS names it."""
    return f"dump.{step:0{DUMP_PAD}d}.{ext}"


def restart_name(step: int) -> str:
    """LIGGGHTS' restart file name at ``step`` (the deck's ``restart`` and ``write_restart``)."""
    return RESTART_PATTERN.replace("*", str(step))


def state_name(step: int) -> str:
    """The numpy engine's restart file name at ``step``."""
    return STATE_PATTERN.replace("*", f"{step:0{DUMP_PAD}d}")


def superseded_dir(step: int) -> str:
    """The subfolder of ``dumps/`` a run resumed from ``step`` moves the dumps it rewrites into."""
    return SUPERSEDED.format(step=step)


def deck_names(end_step: int) -> dict[str, str | int]:
    """The names the LIGGGHTS deck writes, relative to the run folder (render variables of the template).

    ``placed_file`` (:data:`PLACED_DUMP`), ``dump_file`` (text dumps), ``vtk_file`` (``run.vtk``),
    ``mesh_dump_file`` (``run.dump_mesh``), ``restart_files`` (the periodic restarts),
    ``final_restart`` (the one at ``end_step``) and ``dump_pad`` (the step's digits in a dump's name).
    """
    return {
        "placed_file": PLACED_DUMP,
        "dump_file": f"{DUMPS_DIR}/{DUMP_PATTERNS[0]}",
        "vtk_file": f"{DUMPS_DIR}/grains.*.vtk",
        "mesh_dump_file": f"{DUMPS_DIR}/drum.*.stl",
        "restart_files": f"{RESTART_DIR}/{RESTART_PATTERN}",
        "final_restart": f"{RESTART_DIR}/{restart_name(end_step)}",
        "dump_pad": DUMP_PAD,
    }
