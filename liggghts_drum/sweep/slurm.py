"""``--launcher slurm``: an sbatch job array (one task per unfinished point) and a collect job.

Each array task runs the same command as the local pool, ``python -m liggghts_drum sweep --point
WS/<digest>``, inside an allocation of ``np`` tasks; LIGGGHTS then starts with ``mpirun -np N``,
which inside a SLURM allocation places the ranks on the allocated cores across nodes. The collect
job (``afterany`` the array) writes ``summary.csv`` and the figures. Nothing is submitted:
``WS/slurm/submit.sh`` does that.
"""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import Sequence

from ..errors import InputError
from ..io import atomic_write_text
from ..runfolder import RunFolder
from .workspace import Workspace


def _q(p) -> str:
    return shlex.quote(str(p))


def write_slurm(ws: Workspace, digests: Sequence[str], *, name: str, jobs: int | None = None,
                time_limit: str = "24:00:00", partition: str | None = None, account: str | None = None,
                extra: Sequence[str] = (), timeout_s: float | None = None,
                python: str | None = None) -> dict[str, Path]:
    """Write ``WS/slurm/{points.txt, array.sbatch, collect.sbatch, submit.sh}``; returns their paths."""
    if not digests:
        raise InputError("--launcher", "slurm", "a sweep with unfinished points (every point is done)")
    for opt in extra:
        if "\n" in opt:
            raise InputError("--sbatch", opt, "one sbatch option per --sbatch, without newlines")
    python = python or sys.executable
    folder = ws.root / "slurm"
    (folder / "logs").mkdir(parents=True, exist_ok=True)
    nps = [RunFolder(ws.point_dir(d)).saved_scene().engine.np for d in digests]
    ntasks = max(nps)
    atomic_write_text(folder / "points.txt", "".join(f"{d}\n" for d in digests))
    throttle = f"%{jobs}" if jobs else ""
    head = [f"#SBATCH --time={time_limit}"]
    if partition:
        head.append(f"#SBATCH --partition={partition}")
    if account:
        head.append(f"#SBATCH --account={account}")
    head += [f"#SBATCH {opt}" for opt in extra]
    timeout = f" --timeout-s {float(timeout_s)!r}" if timeout_s is not None else ""
    array = "\n".join([
        "#!/usr/bin/env bash",
        f"#SBATCH --job-name=ld-{name}",
        f"#SBATCH --array=0-{len(digests) - 1}{throttle}",
        f"#SBATCH --ntasks={ntasks}",
        "#SBATCH --cpus-per-task=1",
        f"#SBATCH --output={folder / 'logs'}/%A_%a.out",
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
    ])
    collect = "\n".join([
        "#!/usr/bin/env bash",
        f"#SBATCH --job-name=ld-{name}-collect",
        "#SBATCH --ntasks=1",
        f"#SBATCH --output={folder / 'logs'}/collect_%j.out",
        "#SBATCH --time=01:00:00",
        *head[1:],
        "# Summary and figures of the sweep, after every array task has ended (afterany).",
        "set -euo pipefail",
        f"exec {_q(python)} -m liggghts_drum sweep --collect {_q(ws.root)}",
        "",
    ])
    submit = "\n".join([
        "#!/usr/bin/env bash",
        "# Submit the point array, then the collect step once every task has ended.",
        "set -euo pipefail",
        f"cd {_q(folder)}",
        "jid=$(sbatch --parsable array.sbatch)",
        'jid=${jid%%;*}',
        'sbatch --dependency="afterany:${jid}" collect.sbatch',
        'echo "submitted array job ${jid} and its collect step"',
        "",
    ])
    paths = {"points": folder / "points.txt", "array": folder / "array.sbatch",
             "collect": folder / "collect.sbatch", "submit": folder / "submit.sh"}
    for key, text in (("array", array), ("collect", collect), ("submit", submit)):
        atomic_write_text(paths[key], text)
        paths[key].chmod(0o755)
    return paths
