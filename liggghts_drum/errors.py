"""One small tree of errors.

``DrumError`` is the root. ``InputError`` is bad input found before anything is launched (exit
status 2, one line ``error: <key>: <value> — <allowed>``). ``SetupError`` is an environment problem
found before launch (missing binary, unwritable folder; exit 2). ``RunFailure`` is a simulation that
was launched and failed (exit 1); it carries the run folder, the command and the log tail.
``RunInterrupted`` is a launched simulation stopped by a signal or its time limit (exit 3): it is
recorded as ``interrupted`` and says in one line how to resume. ``RunStopped`` is a planned stop
(its time limit, the SLURM requeue signal): recorded as ``stopped``, exit 3, one line ``stopped at
step N of M; resume with: <command>``. ``RequeueStop`` is not a DrumError: it is the requeue
signal arriving outside a solver (a ``KeyboardInterrupt``, raised where the process is,
:func:`liggghts_drum.engines.requeue_stops`), which :meth:`liggghts_drum.engines.Engine.run` turns
into a ``stopped`` record. A file-system error stays an ``OSError``: the command line prints every
one as ``error: <path>: <reason>`` (:func:`os_error_text`), exit 2, or 1 when it stopped a run
(whose attempt is then recorded ``interrupted`` and whose folder the error carries as ``run_dir``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any


class DrumError(Exception):
    """Root of every error this package raises on purpose."""

    exit_status = 1

    def one_line(self) -> str:
        """The message printed by the command line, without traceback."""
        return f"error: {self}"


class InputError(DrumError, ValueError):
    """A bad value in a scene, sweep or command line, found before launch.

    Parameters
    ----------
    key : str
        Dotted name of the offending key, e.g. ``particles.diameter_m``.
    value : Any
        The value given.
    allowed : str
        What would have been accepted.
    """

    exit_status = 2

    def __init__(self, key: str, value: Any, allowed: str):
        self.key, self.value, self.allowed = key, value, allowed
        super().__init__(f"{key}: {value!r} — {allowed}")


class SetupError(DrumError):
    """The environment cannot run the job (missing binary, bad folder), found before launch."""

    exit_status = 2


class BlowUp(ArithmeticError):
    """An engine's state left every physical bound inside a step (non-finite or far outside the drum).

    Raised where the state is used (the numpy engine's neighbour-list build, which a state at
    1e300 m would otherwise crash with scipy's overflow ``ValueError``); the engine's runner turns
    it into a :class:`RunFailure` that names the step, so a blown-up run is a failed run, never a
    traceback (the stability scans record it as unstable).
    """


class RunFailure(DrumError):
    """A launched simulation failed.

    Parameters
    ----------
    reason : str
        What went wrong, in one line.
    run_dir : Path
        The run folder, kept for inspection.
    command : sequence of str
        The command that was launched.
    log_tail : str
        The last lines of the log.
    """

    exit_status = 1

    def __init__(self, reason: str, run_dir: Path | str | None = None, command: Sequence[str] = (), log_tail: str = ""):
        self.reason = reason
        self.run_dir = Path(run_dir) if run_dir is not None else None
        self.command = list(command)
        self.log_tail = log_tail
        super().__init__(reason)

    def one_line(self) -> str:
        where = f" (run folder {self.run_dir})" if self.run_dir else ""
        return f"error: simulation failed: {self.reason}{where}"

    def details(self) -> str:
        """Multi-line report: command and log tail."""
        lines = [self.one_line()]
        if self.command:
            lines.append("command: " + " ".join(self.command))
        if self.log_tail:
            lines.append("log tail:")
            lines.extend("  " + ln for ln in self.log_tail.rstrip().splitlines())
        return "\n".join(lines)


class RunInterrupted(RunFailure):
    """A launched simulation was stopped (signal or time limit) and can resume (exit 3).

    Parameters
    ----------
    reason, run_dir, command, log_tail
        As :class:`RunFailure`.
    resume : str
        The command that resumes it.
    """

    exit_status = 3

    def __init__(
        self,
        reason: str,
        run_dir: Path | str | None = None,
        command: Sequence[str] = (),
        log_tail: str = "",
        resume: str = "",
    ):
        super().__init__(reason, run_dir, command, log_tail)
        self.resume = resume

    def one_line(self) -> str:
        where = f" (run folder {self.run_dir})" if self.run_dir else ""
        again = f"; run again to resume: {self.resume}" if self.resume else "; run the same command again to resume"
        return f"interrupted: {self.reason}{where}{again}"

    def details(self) -> str:
        """One line: an interruption is not a failure, so no log tail."""
        return self.one_line()


class RunStopped(RunInterrupted):
    """A planned stop (time limit, requeue signal) of a launched simulation; it resumes (exit 3).

    Parameters
    ----------
    reason, run_dir, command, log_tail, resume
        As :class:`RunInterrupted`.
    where : str
        ``stopped at step N of M``.
    """

    def __init__(self, reason: str, run_dir=None, command: Sequence[str] = (), resume: str = "", where: str = ""):
        super().__init__(reason, run_dir, command, "", resume)
        self.where = where or "stopped"

    def one_line(self) -> str:
        folder = f", run folder {self.run_dir}" if self.run_dir else ""
        again = self.resume or "the same command"
        return f"{self.where}; resume with: {again} ({self.reason}{folder})"


def os_error_text(exc: OSError) -> str:
    """``<path>: <reason>`` of a file-system error, the form of its one-line message.

    The command line prints ``error: `` and this for every ``OSError`` that reaches it (exit 2, or
    1 when it stopped a run: the run folder is then named and resumable, ``exc.run_dir``).
    Python 3.11's pathlib reports a symlink loop as a ``RuntimeError``; :func:`as_os_error` turns
    it into the ``OSError`` it is.

    >>> os_error_text(FileNotFoundError(2, "No such file or directory", "a/b"))
    'a/b: No such file or directory'
    """
    import os

    where = " -> ".join(str(f) for f in (exc.filename, exc.filename2) if f is not None)
    reason = exc.strerror or str(exc)
    if isinstance(exc, FileExistsError) and exc.filename and os.path.islink(exc.filename):
        if not os.path.exists(exc.filename):  # mkdir(exist_ok=True) on a link to nowhere
            reason = "a symbolic link that leads nowhere (a loop or a missing target), not a folder"
    return f"{where}: {reason}" if where else reason


def as_os_error(exc: BaseException) -> OSError | None:
    """``exc`` as an ``OSError``: itself, or pathlib's ``RuntimeError("Symlink loop from '…'")`` (Python < 3.13)."""
    if isinstance(exc, OSError):
        return exc
    text = str(exc)
    if isinstance(exc, RuntimeError) and text.startswith("Symlink loop from "):
        import errno
        import os

        return OSError(errno.ELOOP, os.strerror(errno.ELOOP), text.removeprefix("Symlink loop from ").strip("'\""))
    return None


class RequeueStop(KeyboardInterrupt):
    """The requeue signal (SIGUSR1) outside a solver: a planned stop (:func:`liggghts_drum.engines.requeue_stops`).

    A ``KeyboardInterrupt``, so every clean-up that an interruption runs runs for it too; ``args[0]``
    is the signal's name.
    """
