"""Command line: argument parsing only; each subcommand calls one function.

One module per command, or per group of close commands, each owning its parser
(``add_parser(subparsers)``) and its ``cmd_*`` functions: :mod:`.run` (render, run, vtk),
:mod:`.analyze` (analyze, convert-dumps), :mod:`.sweep`, :mod:`.check`, :mod:`.crosscheck`,
:mod:`.tradeoff` (tradeoff, transfer), :mod:`.reproduce`, :mod:`.slipmap`; :mod:`.options` holds the
option groups several commands share (SLURM, pool, --studies, --accuracy, --vtk, --allow-inaccurate).
This module has :func:`main` (the entry point) and :func:`build_parser`.

Exit status: 0 success; 2 bad input or set-up (one line ``error: …`` on stderr, no traceback;
a scene whose timestep the evidence says is wrong too, unless ``--allow-inaccurate``);
1 a failed simulation (the run folder and the log tail on stderr); 3 a stopped one (``--timeout-s``
or SLURM's requeue signal SIGUSR1: ``stopped at step N of M; resume with: <command>``) or an
interrupted one (SIGTERM, SIGINT, SIGHUP: ``interrupted: …; run again to resume: <command>``).
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys

from ..errors import DrumError, InputError, RequeueStop, RunFailure
from . import analyze, check, crosscheck, reproduce, run, slipmap, sweep, tradeoff
from .options import use_studies

log = logging.getLogger(__name__)

# the commands' modules, in the order ``--help`` lists their commands
COMMANDS = (run, analyze, sweep, check, crosscheck, tradeoff, reproduce, slipmap)


class _Parser(argparse.ArgumentParser):
    """argparse that reports bad arguments as one ``error:`` line with exit status 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"error: {message} (see {self.prog} --help)\n")


def version_text() -> str:
    """``--version``: this package's version and the LIGGGHTS binary a run would use (or why none)."""
    from .. import __version__
    from ..liggghts.launcher import version

    try:
        solver = version()
    except DrumError as exc:  # no binary: still a version answer, and the reason
        solver = f"LIGGGHTS: none ({exc})"
    return f"liggghts_drum {__version__}\n{solver}"


class _Version(argparse.Action):
    """Print :func:`version_text` and exit 0 (argparse's own action takes a fixed string)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(version_text())
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    """The parser of every command (each command's module adds its own, in this order)."""
    p = _Parser(prog="python -m liggghts_drum", description=__doc__.splitlines()[0])
    p.add_argument("--version", action=_Version, help="this package's version and the LIGGGHTS version found")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for module in COMMANDS:
        module.add_parser(sub)
    return p


def _file_system_error(exc: BaseException) -> int | None:
    """The one handler of file-system errors: one line ``error: <path>: <reason>``, no traceback.

    Exit status 2 when it came before any work (a read-only or missing folder, ``-o`` under a
    file, a symlink loop), 1 when it stopped a run: the run's layer recorded the attempt
    (never ``running``) and put its folder on the error (``exc.run_dir``), which is named here as
    resumable. Returns None for anything that is not a file-system error.
    """
    from ..errors import as_os_error, os_error_text

    err = as_os_error(exc)
    if err is None:
        return None
    run_dir = getattr(exc, "run_dir", None)
    if run_dir is None:
        log.error("error: %s", os_error_text(err))
        return 2
    log.error("error: %s (run folder %s left resumable: run the same command again)", os_error_text(err), run_dir)
    return 1


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    from ..console import configure

    configure()  # progress and warnings on stderr; stdout keeps what a command produces
    parser = build_parser()
    # "--gravity -y" would otherwise be read as an option named -y.
    args = parser.parse_args(analyze.join_signed_values(sys.argv[1:] if argv is None else list(argv)))
    # SIGTERM and SIGHUP outside a simulation (the analysis, a ParaView export, a plan) are an
    # interruption like Ctrl-C: the message and the resume line, not a silent exit 143. A simulation
    # installs its own handlers (it records the run interrupted) and puts these back.
    previous = {s: signal.signal(s, _interrupt) for s in (signal.SIGTERM, signal.SIGHUP)} if _main_thread() else {}
    try:
        # Budgets and time limits, of every command: refused before any work (NaN fails too).
        for dest, unit in (("budget_cpu_h", "CPU hours"), ("budget_cpu_s", "CPU seconds"), ("timeout_s", "seconds")):
            limit = getattr(args, dest, None)
            if limit is not None and not 0 < limit < float("inf"):
                raise InputError("--" + dest.replace("_", "-"), limit, f"a positive finite number of {unit}")
        use_studies(args)
        return args.func(args)
    except RunFailure as exc:
        log.error("%s", exc.details())
        return exc.exit_status
    except DrumError as exc:
        log.error("%s", exc.one_line())
        return exc.exit_status
    except BrokenPipeError:
        # Output piped into e.g. `head`, which closed early: not an error of ours.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (OSError, RuntimeError) as exc:  # RuntimeError: pathlib's symlink loop (Python < 3.13)
        status = _file_system_error(exc)
        if status is None:
            raise
        return status
    except RequeueStop:  # the requeue signal outside a simulation (before it, or in the analysis)
        from ..engines import REQUEUE_REASON
        from ..runfolder import this_command

        log.error("stopped outside the simulation; resume with: %s (%s)", this_command(), REQUEUE_REASON)
        return 3
    except KeyboardInterrupt:
        log.error("error: interrupted; run the same command again to resume")
        return 130
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _interrupt(signum, frame):
    raise KeyboardInterrupt(signal.Signals(signum).name)


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()
