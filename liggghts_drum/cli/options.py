"""Option groups several commands share, each with its parser helper and, where a command passes
the group on whole, a frozen dataclass built from the parsed arguments (``X.from_args(args)``)
whose :meth:`keywords` are the library call's keywords.

:class:`SlurmOptions` (``--launcher slurm``: sweep, reproduce), :class:`PoolOptions` (the points at
a time and how a resumable run of many goes: sweep, tradeoff, reproduce, slipmap),
:class:`AccuracyOptions` (``--accuracy``, ``--adequacy-fraction``, ``--allow-inaccurate``: sweep,
slipmap); ``--studies`` (checked, then handed on as the environment variable), ``--vtk``, and the
argument types (a positive integer, a fraction).
"""

from __future__ import annotations

import argparse
import os
from dataclasses import asdict, dataclass
from pathlib import Path


def positive_int(key: str):
    """An argument type: a positive integer, refused naming ``key`` (``--jobs``, ``--np``, ``--every``)."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            v = None
        if v is None or v < 1:
            raise argparse.ArgumentTypeError(f"{key}: {text!r} — a positive integer")
        return v

    return parse


def fraction(text: str) -> float:
    """``--adequacy-fraction``'s type: a fraction in (0, 1]."""
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not 0 < v <= 1:
        raise argparse.ArgumentTypeError(f"--adequacy-fraction: {text} — a fraction in (0, 1]")
    return v


def int_or_text(text: str) -> int | str:
    """An integer option's value, or the text as given when it is none (its checker then refuses it)."""
    try:
        return int(text)
    except ValueError:
        return text


def add_studies(r: argparse.ArgumentParser) -> None:
    """``--studies DIR`` (repeatable): more tradeoff studies as model selection's evidence."""
    r.add_argument(
        "--studies",
        action="append",
        default=[],
        metavar="DIR",
        help="also use the tradeoff studies below DIR as evidence (every tradeoff.json; repeatable; "
        "also the environment variable LIGGGHTS_DRUM_STUDIES, os.pathsep-separated)",
    )


def use_studies(args) -> None:
    """``--studies``: checked now (one-line error, exit 2), then handed on the way the variable is,
    so every process of the command (sweep workers, SLURM tasks) sees the same evidence."""
    from ..selection import STUDIES_ENV, load_study, user_study_files

    dirs = [str(Path(d).resolve()) for d in getattr(args, "studies", None) or []]
    if not dirs:
        return
    for f in user_study_files(dirs):
        load_study(f)
    old = [p for p in os.environ.get(STUDIES_ENV, "").split(os.pathsep) if p]
    os.environ[STUDIES_ENV] = os.pathsep.join(dirs + old)


def add_accuracy(r: argparse.ArgumentParser) -> None:
    """``--accuracy`` and ``--adequacy-fraction``: model = auto in physical units (run and sweep)."""
    add_studies(r)
    r.add_argument(
        "--accuracy",
        default=None,
        metavar="Q=A,...",
        help="model = auto in physical units: the cheapest studied model whose measured |bias| + error "
        "is within a fraction of each, e.g. tvp=0.02,theta_deg=0.5,wall=0.01 (TVP as a fraction of "
        "omega R; keys tvp, theta_deg, wall, spin, fill)",
    )
    r.add_argument(
        "--adequacy-fraction",
        type=fraction,
        default=None,
        metavar="F",
        help="with --accuracy: the fraction of each accuracy the bias bound may use (default 1/3)",
    )


def add_slurm(r: argparse.ArgumentParser) -> None:
    """The ``--launcher slurm`` options of sweep and reproduce (checked by ``sweep.slurm.write_slurm``)."""
    from ..liggghts.mpi import MPI_LAUNCHERS

    r.add_argument("--slurm-time", default="24:00:00", help="sbatch --time of each point (default 24:00:00)")
    r.add_argument("--slurm-partition", default=None, help="sbatch --partition")
    r.add_argument("--slurm-account", default=None, help="sbatch --account")
    r.add_argument(
        "--mpi", choices=list(MPI_LAUNCHERS), default="mpirun", help="how a multi-rank point starts LIGGGHTS in the job"
    )
    r.add_argument(
        "--slurm-setup", default=None, metavar="FILE", help="shell lines (module load ...) run before each point"
    )
    r.add_argument(
        "--requeue",
        action="store_true",
        help="SIGUSR1 --requeue-lead-s before --slurm-time stops the point (restart written) and requeues its task",
    )
    r.add_argument(
        "--requeue-lead-s",
        type=int_or_text,
        default=None,
        metavar="S",
        help="with --requeue: seconds before --slurm-time SLURM sends SIGUSR1 (default 300; more than the 30 s "
        "LIGGGHTS gets to write its restart, less than --slurm-time)",
    )
    r.add_argument(
        "--sbatch",
        action="append",
        default=[],
        metavar="OPTION",
        help="extra '#SBATCH OPTION' line (repeatable), e.g. --sbatch=--mem=4G",
    )


class _Group:
    """An option group passed on whole: its fields are the library call's keywords."""

    def keywords(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class SlurmOptions(_Group):
    """:func:`add_slurm`'s options, named as :func:`liggghts_drum.sweep.slurm.write_slurm`'s keywords."""

    time_limit: str
    partition: str | None
    account: str | None
    extra: tuple[str, ...]
    mpi: str
    setup: str | None
    requeue: bool
    requeue_lead_s: int | str | None

    @classmethod
    def from_args(cls, args) -> SlurmOptions:
        return cls(
            time_limit=args.slurm_time,
            partition=args.slurm_partition,
            account=args.slurm_account,
            extra=tuple(args.sbatch),
            mpi=args.mpi,
            setup=args.slurm_setup,
            requeue=args.requeue,
            requeue_lead_s=args.requeue_lead_s,
        )


@dataclass(frozen=True)
class PoolOptions(_Group):
    """How a command of many resumable runs goes: points at a time, the per-point limit, failed
    points again, the plan only, no progress display."""

    jobs: int | None
    timeout_s: float | None
    retry_failed: bool
    dry_run: bool
    quiet: bool

    @classmethod
    def from_args(cls, args) -> PoolOptions:
        return cls(
            jobs=args.jobs,
            timeout_s=args.timeout_s,
            retry_failed=args.retry_failed,
            dry_run=args.dry_run,
            quiet=args.quiet,
        )


@dataclass(frozen=True)
class AccuracyOptions(_Group):
    """:func:`add_accuracy` and :func:`add_allow_inaccurate`'s options: model = auto in physical units."""

    accuracy: str | None
    fraction: float | None
    allow_inaccurate: bool

    @classmethod
    def from_args(cls, args) -> AccuracyOptions:
        return cls(accuracy=args.accuracy, fraction=args.adequacy_fraction, allow_inaccurate=args.allow_inaccurate)


def add_vtk(r: argparse.ArgumentParser, default: bool) -> None:
    """``--vtk/--no-vtk``: ParaView series of the run(s) (liggghts_drum/paraview.py)."""
    r.add_argument(
        "--vtk",
        action=argparse.BooleanOptionalAction,
        default=default,
        help="write the ParaView series (particles.pvd, drum.pvd) of each finished run into its "
        f"paraview/ folder (default: {'on' if default else 'off'})",
    )


def add_allow_inaccurate(r: argparse.ArgumentParser) -> None:
    """``--allow-inaccurate`` (run and sweep): run a scene the evidence says is wrong, with a warning."""
    r.add_argument(
        "--allow-inaccurate",
        action="store_true",
        help="run a scene whose dt/t_col is where the project's stability and tradeoff studies found the "
        "result wrong (refused otherwise, liggghts_drum/guards.py); run.json and the analysis summary "
        "then carry the warning",
    )
