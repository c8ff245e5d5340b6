"""``--launcher slurm``: an sbatch job array (one task per unfinished point) and a collect job.

Each array task runs the same command as the local pool, ``python -m liggghts_drum sweep --point
WS/<digest>``, inside an allocation of ``np`` tasks; LIGGGHTS then starts with ``mpirun -np N``
(``--mpi mpirun``, the default) or ``srun --ntasks N`` (``--mpi srun``), which inside a SLURM
allocation place the ranks on the allocated cores across nodes. ``--slurm-setup FILE`` puts the
file's lines (``module load ...``) in both scripts, run before the point in the task's shell.
``--requeue`` asks SLURM for SIGUSR1 ``--requeue-lead-s`` seconds (default
:data:`REQUEUE_LEAD_S`) before the time limit (``--signal=B:USR1@S``): the task's shell passes
it to the point runner, whose launcher stops LIGGGHTS as on a time limit (it writes a restart
at that step; ``run.json`` says ``stopped``, exit 3), and the shell then requeues the task,
which resumes there. ``--timeout-s`` must leave :func:`analysis_margin_s` of the ``--time`` for
the analysis. The collect job (``afterany`` the array) writes ``summary.csv`` and the figures.
Nothing is submitted: ``WS/slurm/submit.sh`` does that.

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
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from ..errors import InputError
from ..io import atomic_write_text
from ..liggghts.mpi import MPI_ENV, MPI_LAUNCHERS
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


#: Seconds before the time limit SLURM sends SIGUSR1 with ``--requeue``: LIGGGHTS' restart
#: (SIGNAL_GRACE_S = 30 s at most), the record, and SLURM's own slack (it may signal up to 60 s late).
REQUEUE_LEAD_S = 300
#: The longest lead ``#SBATCH --signal`` takes (SLURM's limit, seconds).
REQUEUE_LEAD_MAX_S = 65535


def time_limit_s(text: str) -> float | None:
    """Seconds of a SLURM ``--time`` (M, M:S, H:M:S, D-H, D-H:M, D-H:M:S); None for no limit.

    >>> time_limit_s("1-02:03:04"), time_limit_s("90"), time_limit_s("UNLIMITED")
    (93784.0, 5400.0, None)
    """
    if text in ("INFINITE", "UNLIMITED"):
        return None
    days, _, rest = text.rpartition("-")
    parts = [int(p) for p in rest.split(":")]
    if days:  # D-H, D-H:M, D-H:M:S
        h, m, s = (parts + [0, 0])[:3]
    else:  # M, M:S, H:M:S
        h, m, s = [0] * (3 - len(parts)) + parts if len(parts) == 3 else [0, *(parts + [0])[:2]]
    return float(((int(days or 0) * 24 + h) * 60 + m) * 60 + s)


def analysis_margin_s(time_s: float) -> float:
    """Seconds of a task's time limit kept for the point's analysis after ``--timeout-s``: 10 %, at least 10 min."""
    return max(600.0, 0.1 * time_s)


def _check_lead(lead_s, time_limit: str, requeue: bool) -> int:
    """``--requeue-lead-s``, checked: an integer above the solver's restart grace, below ``--slurm-time``.

    None is :data:`REQUEUE_LEAD_S`. The lead must leave LIGGGHTS its
    :data:`~liggghts_drum.liggghts.launcher.SIGNAL_GRACE_S` to write the restart after the signal,
    and the signal must come inside the job (before its time limit).

    Raises
    ------
    InputError
        ``--requeue-lead-s`` with what is allowed (or without ``--requeue``, where it means nothing).
    """
    from ..liggghts.launcher import SIGNAL_GRACE_S

    key = "--requeue-lead-s"
    if lead_s is None:
        return REQUEUE_LEAD_S
    if not requeue:
        raise InputError(key, lead_s, "only with --requeue (it sets when SIGUSR1 comes)")
    grace = int(SIGNAL_GRACE_S)
    allowed = f"whole seconds, more than the {grace} s LIGGGHTS gets to write its restart"
    if isinstance(lead_s, bool) or not isinstance(lead_s, int) or lead_s <= grace:
        raise InputError(key, lead_s, f"{allowed}, at most {REQUEUE_LEAD_MAX_S} (SLURM's limit)")
    if lead_s > REQUEUE_LEAD_MAX_S:
        raise InputError(key, lead_s, f"at most {REQUEUE_LEAD_MAX_S} s (SLURM's limit for --signal)")
    time_s = time_limit_s(time_limit)
    if time_s is not None and lead_s >= time_s:
        raise InputError(
            key, lead_s, f"less than --slurm-time {time_limit} ({time_s:g} s): the signal comes before the end"
        )
    return lead_s


def _check_timeout(timeout_s: float | None, time_limit: str, requeue: bool, lead_s: int = REQUEUE_LEAD_S) -> None:
    """Refuse a ``--timeout-s`` (or ``--requeue``) the task's time limit cannot hold."""
    time_s = time_limit_s(time_limit)
    if time_s is None:
        return
    if requeue and time_s <= 2 * lead_s:
        raise InputError(
            "--slurm-time",
            time_limit,
            f"more than {2 * lead_s} s with --requeue (SIGUSR1 comes {lead_s} s before the end)",
        )
    if timeout_s is None:
        return
    margin = analysis_margin_s(time_s)
    if timeout_s + margin > time_s:
        raise InputError(
            "--timeout-s",
            timeout_s,
            f"at most {time_s - margin:g} s: --slurm-time {time_limit} is {time_s:g} s, less {margin:g} s "
            "for the analysis (10 %, at least 10 min); lower it or raise --slurm-time",
        )


def read_setup(path: str | Path | None) -> list[str]:
    """The lines of a ``--slurm-setup`` file, checked: shell the task runs as written, before the point.

    Every line must be printable text (CRLF line ends are taken as LF) and not an ``#SBATCH``
    line (sbatch reads those only above the first command: use ``--sbatch``); the whole must pass
    ``bash -n``, so an unclosed quote, ``$(`` or here-document cannot swallow the script's own lines.

    Raises
    ------
    InputError
        ``--slurm-setup`` naming the file (and line) and what is allowed.
    """
    if path is None:
        return []
    key, where = "--slurm-setup", str(path)
    if not where.isprintable():
        raise InputError(key, where, "a file path without line breaks or control characters")
    try:
        text = Path(path).read_bytes().decode("utf-8")  # not read_text: it would make a lone CR a line break
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(key, where, f"a readable UTF-8 text file ({getattr(exc, 'strerror', None) or exc})") from None
    lines = text.replace("\r\n", "\n").split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    for i, ln in enumerate(lines, 1):
        if not ln.replace("\t", " ").isprintable():
            raise InputError(key, f"{where}:{i}", "lines of printable text (no control characters or stray CR)")
        if ln.lstrip().upper().startswith("#SBATCH"):
            raise InputError(key, f"{where}:{i}", "shell lines, not #SBATCH options (give those with --sbatch)")
    r = subprocess.run(["bash", "-n"], input="\n".join(lines) + "\n", capture_output=True, text=True)
    if r.returncode != 0 or r.stderr.strip():  # a here-document left open is only a warning
        first = (r.stderr.strip().splitlines() or ["syntax error"])[0].removeprefix("bash: ")
        raise InputError(key, where, f"lines that pass bash -n on their own ({first})")
    return lines


def _setup_block(lines: Sequence[str], path) -> list[str]:
    """The setup lines as they go into a script: between ``set +u`` and ``set -u`` (module scripts read unset names)."""
    if not lines:
        return []
    return [f"# --slurm-setup {path}", "set +u", *lines, "set -u"]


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


def check_options(
    *,
    name: str,
    jobs: int | None = None,
    time_limit: str = "24:00:00",
    partition: str | None = None,
    account: str | None = None,
    extra: Sequence[str] = (),
    timeout_s: float | None = None,
    mpi: str = "mpirun",
    setup: str | Path | None = None,
    requeue: bool = False,
    requeue_lead_s: int | None = None,
) -> tuple[list[str], int, list[str]]:
    """Check :func:`write_slurm`'s options without writing anything; returns ``(head, lead_s, setup_lines)``.

    The one check of them: :func:`write_slurm` calls it, and a command that writes before it gets
    there (``reproduce`` refreshes the store's evidence and writes its plan) calls it first, so a
    refused option writes nothing.

    Raises
    ------
    InputError
        The first option that cannot be used, in one line.
    """
    head = _sbatch_head(name, time_limit, partition, account, extra)
    if mpi not in MPI_LAUNCHERS:
        raise InputError("--mpi", mpi, " or ".join(MPI_LAUNCHERS))
    if jobs is not None and not (isinstance(jobs, int) and jobs > 0):
        raise InputError("--jobs", jobs, "a positive integer")
    if timeout_s is not None and not (
        isinstance(timeout_s, (int, float)) and math.isfinite(timeout_s) and timeout_s > 0
    ):
        raise InputError("--timeout-s", timeout_s, "a positive number of seconds")
    lead_s = _check_lead(requeue_lead_s, time_limit, requeue)
    _check_timeout(timeout_s, time_limit, requeue, lead_s)
    return head, lead_s, _setup_block(read_setup(setup), setup)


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
    mpi: str = "mpirun",
    setup: str | Path | None = None,
    requeue: bool = False,
    requeue_lead_s: int | None = None,
    prepare: Callable[[], object] | None = None,
) -> dict[str, Path]:
    """Write ``WS/slurm/{points.txt, array.sbatch, collect.sbatch, submit.sh}``; returns their paths.

    ``mpi`` (``mpirun`` | ``srun``) starts a multi-rank point, ``setup`` is a file of shell lines
    run before each point and the collect step, ``requeue`` asks for SIGUSR1 ``requeue_lead_s``
    seconds (default :data:`REQUEUE_LEAD_S`; :func:`_check_lead`) before the time limit and
    requeues the task once its point has stopped (module docstring). ``prepare`` writes the
    workspace's points; it is called once every option has been checked, so a refused option
    writes nothing (no workspace, no point folders).
    """
    if not digests:
        raise InputError("--launcher", "slurm", "a sweep with unfinished points (every point is done)")
    head, lead_s, setup_lines = check_options(
        name=name,
        jobs=jobs,
        time_limit=time_limit,
        partition=partition,
        account=account,
        extra=extra,
        timeout_s=timeout_s,
        mpi=mpi,
        setup=setup,
        requeue=requeue,
        requeue_lead_s=requeue_lead_s,
    )
    for d in digests:  # one line each of points.txt, read back by the tasks
        _checked("point", d, _JOB_NAME, f"a point digest ({_WORD_ALLOWED})")
    python = python or sys.executable
    if not python.isprintable():  # quoted, but a line break would still split the script's lines
        raise InputError("python", python, "an interpreter path without line breaks or control characters")
    folder = ws.root / "slurm"
    logs = _sbatch_path("workspace", folder / "logs")
    if prepare is not None:  # everything checked: the first write
        prepare()
    (folder / "logs").mkdir(parents=True, exist_ok=True)
    nps = [RunFolder(ws.point_dir(d)).saved_scene().engine.np for d in digests]
    ntasks = max(nps)
    atomic_write_text(folder / "points.txt", "".join(f"{d}\n" for d in digests))
    throttle = f"%{jobs}" if jobs else ""
    timeout = f" --timeout-s {float(timeout_s)!r}" if timeout_s is not None else ""
    point = f'"$PY" -m liggghts_drum sweep --point "$WS/$POINT"{timeout} >> "$WS/$POINT/sweep.log" 2>&1'
    if requeue:  # in the background, so the trap runs at once (bash defers traps during a foreground child)
        run_point = [
            f"{point} &",
            "pid=$!",
            "requeue=0",
            "trap 'requeue=1; kill -USR1 \"$pid\" 2>/dev/null || true' USR1",
            "set +e",
            'wait "$pid"; rc=$?',
            'while kill -0 "$pid" 2>/dev/null; do wait "$pid"; rc=$?; done',
            "set -e",
            "# stopped (exit 3) after the signal: requeue this task; it resumes from the restart",
            'if [ "$requeue" = 1 ] && [ "$rc" = 3 ]; then',
            '  scontrol requeue "${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}"',
            "fi",
            'exit "$rc"',
        ]
        requeue_head = ["#SBATCH --requeue", f"#SBATCH --signal=B:USR1@{lead_s}"]
    else:
        run_point, requeue_head = [f"exec {point}"], []
    array = "\n".join(
        [
            "#!/usr/bin/env bash",
            f"#SBATCH --job-name=ld-{name}",
            f"#SBATCH --array=0-{len(digests) - 1}{throttle}",
            f"#SBATCH --ntasks={ntasks}",
            "#SBATCH --cpus-per-task=1",
            f"#SBATCH --output={logs}/%A_%a.out",
            *head,
            *requeue_head,
            f"# liggghts_drum sweep '{name}': one array task per unfinished point ({len(digests)}),",
            f"# each with {ntasks} MPI rank(s) for LIGGGHTS ({mpi} inside the allocation, across nodes).",
            "set -euo pipefail",
            *setup_lines,
            f"export {MPI_ENV}={mpi}",
            f"WS={_q(ws.root)}",
            f"PY={_q(python)}",
            'POINT=$(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" "$WS/slurm/points.txt")',
            'if [ -z "$POINT" ]; then echo "no point for task $SLURM_ARRAY_TASK_ID" >&2; exit 2; fi',
            'cd "$WS/$POINT"',
            *run_point,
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
            *setup_lines,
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
