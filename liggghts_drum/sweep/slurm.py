"""``--launcher slurm``: an sbatch job array (one task per unfinished point) and a collect job.

Each array task runs the same command as the local pool, ``python -m liggghts_drum sweep --point
WS/<digest>``, inside an allocation of ``np`` tasks; LIGGGHTS then starts with ``mpirun -np N``,
which inside a SLURM allocation places the ranks on the allocated cores across nodes. The collect
job (``afterany`` the array) writes ``summary.csv`` and the figures. Nothing is submitted:
``WS/slurm/submit.sh`` does that.

Every value that goes into a script is either a shell word quoted with :func:`shlex.quote` or,
in an ``#SBATCH`` line (which bash never quotes or expands, and sbatch splits on whitespace),
checked against the characters SLURM accepts there: a sweep name, partition, account, time limit,
extra option or workspace path that could end the line or start another is refused
(:class:`~liggghts_drum.errors.InputError`, exit status 2) before any file is written.
"""

from __future__ import annotations

import math
import re
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path

from ..errors import InputError
from ..io import atomic_write_text
from ..runfolder import RunFolder
from .workspace import Workspace


def _q(p) -> str:
    return shlex.quote(str(p))


# What an #SBATCH line may carry (ASCII only: \d and \w would admit other scripts' digits).
_WORD = r"[A-Za-z0-9._+-]+"
_WORD_ALLOWED = "letters, digits and . _ + -"
_JOB_NAME = re.compile(_WORD, re.ASCII)
_PARTITION = re.compile(rf"{_WORD}(,{_WORD})*", re.ASCII)  # sbatch takes a list of partitions
#: SLURM's --time formats: M, M:S, H:M:S, D-H, D-H:M, D-H:M:S, or no limit.
_TIME = re.compile(r"\d+(:\d{1,2}){0,2}|\d+-\d{1,2}(:\d{1,2}){0,2}|INFINITE|UNLIMITED", re.ASCII)
_TIME_ALLOWED = "a SLURM time limit: M, M:S, H:M:S, D-H, D-H:M or D-H:M:S in digits, INFINITE or UNLIMITED"
#: One sbatch option: starts with '-', printable ASCII (spaces allowed, e.g. "-N 2"), no line breaks.
_OPTION = re.compile(r"-[\x21-\x7e][\x20-\x7e]*", re.ASCII)
_OPTION_ALLOWED = "one sbatch option per --sbatch: '-' then printable ASCII, no line breaks or tabs, e.g. --mem=4G"
#: Characters a path in an #SBATCH line cannot hold: sbatch splits on whitespace and reads quotes,
#: backslashes, '#' and '%' (its file-name patterns) itself.
_PATH_BAD = set("'\"\\%#")


def _checked(key: str, value, pattern: re.Pattern, allowed: str) -> str:
    """``value`` when ``pattern`` matches all of it; else an InputError naming key, value and allowed."""
    if not isinstance(value, str) or not pattern.fullmatch(value):
        raise InputError(key, value, allowed)
    return value


def _sbatch_path(key: str, path: Path) -> str:
    """``path`` as it can stand in an #SBATCH line."""
    text = str(path)
    if any(c.isspace() or not c.isprintable() or c in _PATH_BAD for c in text):
        raise InputError(
            key,
            text,
            "a path without whitespace, control characters, quotes, '\\', '#' or '%' "
            "(it goes into an #SBATCH --output line); choose another workspace",
        )
    return text


def _sbatch_head(
    name: str, time_limit: str, partition: str | None, account: str | None, extra: Sequence[str]
) -> list[str]:
    """The checked ``#SBATCH`` lines both scripts share (``--time`` first)."""
    _checked("sweep.name", name, _JOB_NAME, f"a name of {_WORD_ALLOWED} (it is the SLURM job name)")
    head = [f"#SBATCH --time={_checked('--slurm-time', time_limit, _TIME, _TIME_ALLOWED)}"]
    if partition:
        partition = _checked(
            "--slurm-partition", partition, _PARTITION, f"partition names of {_WORD_ALLOWED}, comma-separated"
        )
        head.append(f"#SBATCH --partition={partition}")
    if account:
        account = _checked("--slurm-account", account, _JOB_NAME, f"an account name of {_WORD_ALLOWED}")
        head.append(f"#SBATCH --account={account}")
    head += [f"#SBATCH {_checked('--sbatch', opt, _OPTION, _OPTION_ALLOWED)}" for opt in extra]
    return head


def write_slurm(
    ws: Workspace,
    digests: Sequence[str],
    *,
    name: str,
    jobs: int | None = None,
    time_limit: str = "24:00:00",
    partition: str | None = None,
    account: str | None = None,
    extra: Sequence[str] = (),
    timeout_s: float | None = None,
    python: str | None = None,
) -> dict[str, Path]:
    """Write ``WS/slurm/{points.txt, array.sbatch, collect.sbatch, submit.sh}``; returns their paths."""
    if not digests:
        raise InputError("--launcher", "slurm", "a sweep with unfinished points (every point is done)")
    head = _sbatch_head(name, time_limit, partition, account, extra)
    if jobs is not None and not (isinstance(jobs, int) and jobs > 0):
        raise InputError("--jobs", jobs, "a positive integer")
    if timeout_s is not None and not (
        isinstance(timeout_s, (int, float)) and math.isfinite(timeout_s) and timeout_s > 0
    ):
        raise InputError("--timeout-s", timeout_s, "a positive number of seconds")
    for d in digests:  # one line each of points.txt, read back by the tasks
        _checked("point", d, _JOB_NAME, f"a point digest ({_WORD_ALLOWED})")
    python = python or sys.executable
    if not python.isprintable():  # quoted, but a line break would still split the script's lines
        raise InputError("python", python, "an interpreter path without line breaks or control characters")
    folder = ws.root / "slurm"
    logs = _sbatch_path("workspace", folder / "logs")
    (folder / "logs").mkdir(parents=True, exist_ok=True)
    nps = [RunFolder(ws.point_dir(d)).saved_scene().engine.np for d in digests]
    ntasks = max(nps)
    atomic_write_text(folder / "points.txt", "".join(f"{d}\n" for d in digests))
    throttle = f"%{jobs}" if jobs else ""
    timeout = f" --timeout-s {float(timeout_s)!r}" if timeout_s is not None else ""
    array = "\n".join(
        [
            "#!/usr/bin/env bash",
            f"#SBATCH --job-name=ld-{name}",
            f"#SBATCH --array=0-{len(digests) - 1}{throttle}",
            f"#SBATCH --ntasks={ntasks}",
            "#SBATCH --cpus-per-task=1",
            f"#SBATCH --output={logs}/%A_%a.out",
            *head,
            f"# liggghts_drum sweep '{name}': one array task per unfinished point ({len(digests)}),",
            f"# each with {ntasks} MPI rank(s) for LIGGGHTS (mpirun inside the allocation, across nodes).",
            "set -euo pipefail",
            f"WS={_q(ws.root)}",
            f"PY={_q(python)}",
            'POINT=$(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" "$WS/slurm/points.txt")',
            'if [ -z "$POINT" ]; then echo "no point for task $SLURM_ARRAY_TASK_ID" >&2; exit 2; fi',
            'cd "$WS/$POINT"',
            f'exec "$PY" -m liggghts_drum sweep --point "$WS/$POINT"{timeout} >> "$WS/$POINT/sweep.log" 2>&1',
            "",
        ]
    )
    collect = "\n".join(
        [
            "#!/usr/bin/env bash",
            f"#SBATCH --job-name=ld-{name}-collect",
            "#SBATCH --ntasks=1",
            f"#SBATCH --output={logs}/collect_%j.out",
            "#SBATCH --time=01:00:00",
            *head[1:],
            "# Summary and figures of the sweep, after every array task has ended (afterany).",
            "set -euo pipefail",
            f"exec {_q(python)} -m liggghts_drum sweep --collect {_q(ws.root)}",
            "",
        ]
    )
    submit = "\n".join(
        [
            "#!/usr/bin/env bash",
            "# Submit the point array, then the collect step once every task has ended.",
            "set -euo pipefail",
            f"cd {_q(folder)}",
            "jid=$(sbatch --parsable array.sbatch)",
            "jid=${jid%%;*}",
            'sbatch --dependency="afterany:${jid}" collect.sbatch',
            'echo "submitted array job ${jid} and its collect step"',
            "",
        ]
    )
    paths = {
        "points": folder / "points.txt",
        "array": folder / "array.sbatch",
        "collect": folder / "collect.sbatch",
        "submit": folder / "submit.sh",
    }
    for key, text in (("array", array), ("collect", collect), ("submit", submit)):
        atomic_write_text(paths[key], text)
        paths[key].chmod(0o755)
    return paths
