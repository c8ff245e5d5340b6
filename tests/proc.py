"""Run a command for a test and, when it fails, say what failed (issue 24 § 0).

A fixture that runs a command and then reads the files it should have written must not fail with
"no such file" and the cause thrown away: :func:`run` keeps stdout and stderr, and :func:`require`
fails the test with the command, its exit status and the tail of its stderr (and stdout).
"""

from __future__ import annotations

import shlex
import subprocess
from collections.abc import Iterable, Sequence
from pathlib import Path

import pytest

TAIL_CHARS = 3000


def describe(res: subprocess.CompletedProcess) -> str:
    """The command (shell-quoted), its exit status and the tails of its stderr and stdout."""
    cmd = res.args if isinstance(res.args, str) else shlex.join(str(a) for a in res.args)
    out = res.stdout if isinstance(res.stdout, str) else (res.stdout or b"").decode(errors="replace")
    err = res.stderr if isinstance(res.stderr, str) else (res.stderr or b"").decode(errors="replace")
    return (
        f"command: {cmd}\nexit status: {res.returncode}\n"
        f"stderr (last {TAIL_CHARS} chars):\n{err[-TAIL_CHARS:]}\n"
        f"stdout (last {TAIL_CHARS} chars):\n{out[-TAIL_CHARS:]}"
    )


def require(
    res: subprocess.CompletedProcess, *, ok: Iterable[int] = (0,), files: Sequence[Path] = ()
) -> subprocess.CompletedProcess:
    """``res`` if its exit status is in ``ok`` and every file in ``files`` exists, else fail the test saying why."""
    missing = [str(f) for f in files if not Path(f).exists()]
    if res.returncode not in tuple(ok) or missing:
        why = f"missing {', '.join(missing)}\n" if missing else ""
        pytest.fail(f"{why}{describe(res)}", pytrace=False)
    return res


def run(cmd: Sequence, *, ok: Iterable[int] | None = (0,), files: Sequence[Path] = (), timeout: float = 600, **kw):
    """Run ``cmd`` capturing its output (text); with ``ok`` (None: any status) :func:`require` it."""
    res = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=timeout, **kw)
    return res if ok is None else require(res, ok=ok, files=files)
