"""Launching the LIGGGHTS binary: the command line and the process, nothing else.

As in ASE's calculators, launching is separate from writing the input (``deck``) and from reading
the output (``checks``, ``frames``). A :class:`Launcher` knows the binary and the MPI prefix; it
builds an argument list (never a shell string) and runs it in the run folder.
"""

from __future__ import annotations

import ctypes
import functools
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..engines import REQUEUE_SIGNAL  # the one home of the requeue signal and its handler
from ..errors import SetupError
from .mpi import MPI_ENV, SRUN_MPI_DEFAULT, SRUN_MPI_ENV

INSTALL_HINT = (
    "install it with: sudo apt-get install --no-install-recommends liggghts openmpi-bin "
    "(or run ./setup.sh), or point LIGGGHTS_BIN at the binary"
)


def find_binary(name: str | None = None) -> str:
    """Path of the LIGGGHTS binary (``$LIGGGHTS_BIN``, else ``liggghts`` on PATH).

    Raises
    ------
    SetupError
        When it is missing, with the exact install command.
    """
    name = name or os.environ.get("LIGGGHTS_BIN", "liggghts")
    path = shutil.which(name)
    if path is None:
        raise SetupError(f"liggghts binary not found ({name!r} is not on PATH); {INSTALL_HINT}")
    return path


@dataclass(frozen=True)
class Launcher:
    """How to start LIGGGHTS: binary, MPI ranks and MPI launcher.

    Parameters
    ----------
    binary : str, optional
        LIGGGHTS executable (default: ``$LIGGGHTS_BIN`` or ``liggghts`` on PATH).
    np : int
        MPI ranks; 1 runs the binary directly, without ``mpirun``.
    mpirun : str, optional
        The MPI launcher used when ``np > 1``: ``mpirun`` (default) or ``srun`` (inside a SLURM
        allocation); default ``$LIGGGHTS_DRUM_MPI`` (the SLURM scripts of ``--mpi`` set it), else
        ``mpirun``.
    """

    binary: str | None = None
    np: int = 1
    mpirun: str | None = None

    def command(self, deck: str, log: str) -> list[str]:
        """The argument list that runs ``deck`` writing ``log`` (both relative to the run folder)."""
        exe = find_binary(self.binary)
        cmd = [exe, "-in", deck, "-log", log, "-echo", "none"]
        # Some errors end in MPI_Abort before stdio is flushed; unbuffered output keeps their text.
        stdbuf = shutil.which("stdbuf")
        if stdbuf:
            cmd = [stdbuf, "-o0", "-e0"] + cmd
        if self.np > 1:
            name = self.mpirun or os.environ.get(MPI_ENV) or "mpirun"
            mpi = shutil.which(name)
            if mpi is None:
                raise SetupError(f"{name!r} not found for np = {self.np}; install openmpi-bin or use --np 1")
            if Path(name).name == "srun":  # a job step of the allocation the SLURM task holds
                # Debian's OpenMPI starts under srun only through PMIx: where the cluster's MpiDefault
                # is none, srun without --mpi failed the point (issue 24's real SLURM 22.05 cluster).
                # LIGGGHTS_DRUM_SRUN_MPI names another plugin, or "" for the cluster's default.
                plugin = os.environ.get(SRUN_MPI_ENV, SRUN_MPI_DEFAULT)
                return [mpi, "--ntasks", str(self.np), *([f"--mpi={plugin}"] if plugin else [])] + cmd
            prefix = [mpi, "-np", str(self.np)]
            if hasattr(os, "geteuid") and os.geteuid() == 0:
                prefix.append("--allow-run-as-root")  # OpenMPI refuses root otherwise (CI runs as root)
            cmd = prefix + cmd
        return cmd

    def launch(
        self,
        cmd: list[str],
        cwd: Path,
        stdout_path: Path,
        *,
        timeout_s: float | None = None,
        poll: Callable[[], object] | None = None,
        poll_interval_s: float = 1.0,
    ) -> tuple[int, bool]:
        """Run ``cmd`` in ``cwd``; call ``poll()`` periodically. Returns ``(exit_code, timed_out)``.

        See :meth:`run` for the whole outcome (signals, a stop asked for by ``poll``).
        """
        out = self.run(cmd, cwd, stdout_path, timeout_s=timeout_s, poll=poll, poll_interval_s=poll_interval_s)
        return out.code, out.timed_out

    def run(
        self,
        cmd: list[str],
        cwd: Path,
        stdout_path: Path,
        *,
        timeout_s: float | None = None,
        poll: Callable[[], object] | None = None,
        poll_interval_s: float = 1.0,
        on_start: Callable[[int], object] | None = None,
    ) -> Outcome:
        """Run ``cmd`` in ``cwd`` as a solver that never outlives this process.

        The solver runs in its own process group and gets SIGTERM when this process dies, even by
        SIGKILL (``PR_SET_PDEATHSIG``). SIGTERM, SIGINT, SIGHUP and SIGUSR1 (SLURM's requeue signal,
        :data:`REQUEUE_SIGNAL`) sent to this process are forwarded to the solver's group as SIGTERM
        (LIGGGHTS then writes a restart at the step it stopped), a second one as SIGKILL. The time
        limit stops it the same way, with the same grace. ``poll()`` is called every ``poll_interval_s``; a truthy
        return value (e.g. a log finding that means failure) stops the solver at once (SIGKILL:
        no restart of a broken state) and is returned as :attr:`Outcome.stopped_by`. ``on_start(pid)``
        is called once the solver is started (e.g. to measure its CPU time, :func:`tree_cpu_s`).
        """
        start = time.monotonic()
        parent = os.getpid()
        received: list[int] = []
        with open(stdout_path, "ab") as out:
            proc = subprocess.Popen(
                cmd,
                cwd=cwd,
                stdout=out,
                stderr=subprocess.STDOUT,
                process_group=0,
                preexec_fn=lambda: die_with_parent(parent),
            )
            if on_start:
                on_start(proc.pid)

            def forward(signum, frame):
                received.append(signum)
                if signum == signal.SIGTERM and os.environ.get("SLURM_JOB_ID") and len(received) == 1:
                    # scancel and scontrol requeue send SIGTERM to every process of the job, the
                    # solver's own group too: one more from here was LIGGGHTS' second, and it
                    # force-quit without its stop-step restart (seen on SLURM 22.05). It has its own.
                    return
                _signal_group(proc, signal.SIGTERM if len(received) == 1 else signal.SIGKILL)

            previous = {}
            if threading.current_thread() is threading.main_thread():
                previous = {s: signal.signal(s, forward) for s in FORWARDED}
            try:
                while True:
                    try:
                        code = proc.wait(timeout=poll_interval_s)
                        if poll:
                            poll()
                        return Outcome(code, False, received[0] if received else None, None)
                    except subprocess.TimeoutExpired:
                        pass
                    stop = poll() if poll else None
                    if stop:
                        _signal_group(proc, signal.SIGKILL)
                        return Outcome(proc.wait(), False, received[0] if received else None, stop)
                    if received:  # already forwarded: give the solver time to write its restart
                        return Outcome(_stop(proc, grace_s=SIGNAL_GRACE_S, term=False), False, received[0], None)
                    if timeout_s is not None and time.monotonic() - start > timeout_s:
                        return Outcome(_stop(proc, grace_s=SIGNAL_GRACE_S), True, None, None)
            except BaseException:
                # An error in the progress display or the checks: never leave an orphan solver behind.
                _stop(proc, grace_s=10.0)
                raise
            finally:
                for s, h in previous.items():
                    signal.signal(s, h)


#: Signals forwarded to the solver (as SIGTERM; a second one as SIGKILL).
FORWARDED = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP, REQUEUE_SIGNAL)
#: Seconds the solver gets to write its restart after a forwarded signal.
SIGNAL_GRACE_S = 30.0
PR_SET_PDEATHSIG = 1
_LIBC = ctypes.CDLL(None, use_errno=True) if sys.platform.startswith("linux") else None


@dataclass(frozen=True)
class Outcome:
    """How a solver ended: exit code, time limit hit, the signal forwarded, what ``poll`` stopped it for."""

    code: int
    timed_out: bool
    signal: int | None
    stopped_by: object = None


_CLK_TCK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def tree_cpu_s(pid: int) -> float:
    """CPU seconds (user + system) of process ``pid`` and its descendants so far, from /proc.

    Each process counts its own time and that of the children it has reaped (``cutime``,
    ``cstime``), so an MPI rank that has ended and been waited for by ``mpirun`` still counts.
    0.0 when ``pid`` is gone or /proc cannot be read (not Linux).
    """
    procs: dict[int, tuple[int, int]] = {}  # pid -> (ppid, clock ticks)
    for p in Path("/proc").glob("[0-9]*"):
        try:
            stat = (p / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rfind(")") + 2 :].split()  # the command, in parentheses, may hold spaces
        # fields[0] is stat's field 3 (state): ppid is field 4, utime .. cstime are fields 14-17
        procs[int(p.name)] = (int(fields[1]), sum(int(f) for f in fields[11:15]))
    if pid not in procs:
        return 0.0
    children: dict[int, list[int]] = {}
    for child, (ppid, _) in procs.items():
        children.setdefault(ppid, []).append(child)
    ticks, todo = 0, [pid]
    while todo:
        p = todo.pop()
        ticks += procs[p][1]
        todo.extend(children.get(p, ()))
    return ticks / _CLK_TCK


def die_with_parent(parent: int, sig: int = signal.SIGTERM) -> None:  # pragma: no cover - in the child
    """In the child (a ``preexec_fn``): ``sig`` when ``parent`` dies, even by SIGKILL (survives exec);
    exit if it already has. The solver's rule (SIGTERM), and the sweep pool's for its point workers
    (SIGHUP: the hang-up of their driver, which a worker forwards to its solver even in a SLURM job,
    where it leaves SIGTERM to SLURM)."""
    if _LIBC is not None:
        _LIBC.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
    if os.getppid() != parent:
        os._exit(1)


def _signal_group(proc: subprocess.Popen, sig: int) -> None:
    try:
        os.killpg(proc.pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def _stop(proc: subprocess.Popen, *, grace_s: float, term: bool = True) -> int:
    """SIGTERM the solver's group (unless ``term`` is False), SIGKILL it after ``grace_s``; its exit code."""
    if term:
        _signal_group(proc, signal.SIGTERM)
    try:
        return proc.wait(timeout=grace_s)
    except subprocess.TimeoutExpired:
        _signal_group(proc, signal.SIGKILL)
        return proc.wait()


def version(binary: str | None = None) -> str:
    """The LIGGGHTS version string (from a zero-step run's banner).

    Asked once per binary file and process: the banner is read again only when the file changes
    (every run records it; a process running many decks, the cross-check's 24, launched it each time).
    """
    exe = find_binary(binary)
    try:
        st = os.stat(exe)
    except OSError:
        return "unknown"
    found = _banner_version(exe, st.st_mtime_ns, st.st_size)
    if found == "unknown":  # a failed launch is not remembered: the next run asks again
        _banner_version.cache_clear()
    return found


@functools.lru_cache(maxsize=8)
def _banner_version(exe: str, _mtime_ns: int, _size: int) -> str:
    try:
        out = subprocess.run(
            [exe, "-echo", "none", "-log", "none"], input="", capture_output=True, text=True, timeout=30
        ).stdout
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    for ln in out.splitlines():
        if ln.startswith("LIGGGHTS"):
            return ln.strip()
    return "unknown"
