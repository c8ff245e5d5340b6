"""Launching the LIGGGHTS binary: the command line and the process, nothing else.

As in ASE's calculators, launching is separate from writing the input (``deck``) and from reading
the output (``checks``, ``frames``). A :class:`Launcher` knows the binary and the MPI prefix; it
builds an argument list (never a shell string) and runs it in the run folder.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ..errors import SetupError

INSTALL_HINT = ("install it with: sudo apt-get install --no-install-recommends liggghts openmpi-bin "
                "(or run ./setup.sh), or point LIGGGHTS_BIN at the binary")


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
    mpirun : str
        The MPI launcher used when ``np > 1``.
    """

    binary: str | None = None
    np: int = 1
    mpirun: str = "mpirun"

    def command(self, deck: str, log: str) -> list[str]:
        """The argument list that runs ``deck`` writing ``log`` (both relative to the run folder)."""
        exe = find_binary(self.binary)
        cmd = [exe, "-in", deck, "-log", log, "-echo", "none"]
        # Some errors end in MPI_Abort before stdio is flushed; unbuffered output keeps their text.
        stdbuf = shutil.which("stdbuf")
        if stdbuf:
            cmd = [stdbuf, "-o0", "-e0"] + cmd
        if self.np > 1:
            mpi = shutil.which(self.mpirun)
            if mpi is None:
                raise SetupError(f"{self.mpirun!r} not found for np = {self.np}; install openmpi-bin or use --np 1")
            prefix = [mpi, "-np", str(self.np)]
            if hasattr(os, "geteuid") and os.geteuid() == 0:
                prefix.append("--allow-run-as-root")  # OpenMPI refuses root otherwise (CI runs as root)
            cmd = prefix + cmd
        return cmd

    def launch(self, cmd: list[str], cwd: Path, stdout_path: Path, *, timeout_s: float | None = None,
               poll: Callable[[], None] | None = None, poll_interval_s: float = 1.0) -> tuple[int, bool]:
        """Run ``cmd`` in ``cwd``; call ``poll()`` periodically (progress display).

        Returns
        -------
        (exit_code, timed_out)
        """
        start = time.monotonic()
        with open(stdout_path, "ab") as out:
            proc = subprocess.Popen(cmd, cwd=cwd, stdout=out, stderr=subprocess.STDOUT)
            try:
                while True:
                    try:
                        code = proc.wait(timeout=poll_interval_s)
                        if poll:
                            poll()
                        return code, False
                    except subprocess.TimeoutExpired:
                        if poll:
                            poll()
                        if timeout_s is not None and time.monotonic() - start > timeout_s:
                            proc.terminate()
                            try:
                                proc.wait(timeout=10)
                            except subprocess.TimeoutExpired:
                                proc.kill()
                                proc.wait()
                            return proc.returncode, True
            except BaseException:
                # Ctrl-C or an error in the progress display: never leave an orphan solver behind.
                proc.terminate()
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
                raise


def version(binary: str | None = None) -> str:
    """The LIGGGHTS version string (from a zero-step run's banner)."""
    exe = find_binary(binary)
    try:
        out = subprocess.run([exe, "-echo", "none", "-log", "none"], input="", capture_output=True,
                             text=True, timeout=30).stdout
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    for ln in out.splitlines():
        if ln.startswith("LIGGGHTS"):
            return ln.strip()
    return "unknown"
