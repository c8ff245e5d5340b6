"""Where the test suite's CPU goes: every Python process it starts, by kind, and the solvers below them.

Usage (on a fresh clone whose ``.venv`` exists, e.g. after ``./setup.sh``)::

    python benchmarks/ci_cpu_accounting.py run CLONE [--log FILE] [-- PYTEST ARGS]
    python benchmarks/ci_cpu_accounting.py report FILE

``run`` puts a start-up hook (a ``.pth`` file) into the clone's venv, runs ``pytest -q -n 2`` there
and takes the hook out again. At exit, every Python process of that venv appends one line to the log:
its pid, its parent's pid, its own CPU (user + sys) and that of the children it waited for, and its
argv. ``report`` sums them by kind (a pytest-xdist worker, ``python -m liggghts_drum <command>``, a
sweep's ``--point`` worker, ...). A process's non-Python CPU (LIGGGHTS, mpirun) is the CPU of its
children minus that of its Python children that logged. A process killed by a signal logs nothing,
but its CPU still reaches its parent's children's count, so the total adds up to the suite's.
"""

from __future__ import annotations

import argparse
import collections
import re
import subprocess
import sys
from pathlib import Path

HOOK_MODULE = "zz_ci_cpu_hook"
HOOK = """import atexit, os, resource, sys


def _log():
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    argv = " ".join(sys.argv).replace("\\n", " ")[:300]
    with open({log!r}, "a") as f:
        own, kids = s.ru_utime + s.ru_stime, c.ru_utime + c.ru_stime
        f.write("%d %d %.3f %.3f %s\\n" % (os.getpid(), os.getppid(), own, kids, argv))


atexit.register(_log)
"""
LINE = re.compile(r"^(\d+) (\d+) ([\d.]+) ([\d.]+) ?(.*)$")


def kind(argv: str) -> str:
    first = argv.split(" ")[0]
    if argv == "-c":  # pytest-xdist's workers run as ``python -c <code read from stdin>``
        return "pytest-xdist worker (tests in process)"
    if first.endswith("pytest/__main__.py"):
        return "pytest"
    m = re.search(r"liggghts_drum(?:/__main__\.py)? (\S+)(?: (--point))?", argv) or re.search(
        r"liggghts-drum (\S+)(?: (--point))?", argv
    )
    if m:
        return f"liggghts_drum {m.group(1)}" + (" --point" if m.group(2) else "")
    return "python -c (a test's script)" if first == "-c" else Path(first).name or "python"


def report(log: Path) -> str:
    rows = []
    for ln in log.read_text().splitlines():
        if m := LINE.match(ln):
            rows.append((int(m[1]), int(m[2]), float(m[3]), float(m[4]), m[5]))
    children = collections.defaultdict(float)
    for _pid, ppid, own, kids, _ in rows:
        children[ppid] += own + kids
    own_by, ext_by, n_by = collections.Counter(), collections.Counter(), collections.Counter()
    for pid, _, own, kids, argv in rows:
        k = kind(argv)
        own_by[k] += own
        ext_by[k] += max(0.0, kids - children[pid])
        n_by[k] += 1
    total = sum(own_by.values()) + sum(ext_by.values())
    out = [
        f"Python processes logged: {len(rows)}; CPU {total:.0f} s in all: Python {sum(own_by.values()):.0f} s, "
        f"solvers and other non-Python children {sum(ext_by.values()):.0f} s",
        "",
        "| kind | processes | Python CPU s | per process s | non-Python children CPU s | share |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for k in sorted(own_by, key=lambda k: -(own_by[k] + ext_by[k])):
        share = (own_by[k] + ext_by[k]) / total if total else 0.0
        out.append(f"| {k} | {n_by[k]} | {own_by[k]:.1f} | {own_by[k] / n_by[k]:.2f} | {ext_by[k]:.1f} | {share:.0%} |")
    return "\n".join(out)


def run(clone: Path, log: Path, pytest_args: list[str]) -> int:
    py = clone / ".venv" / "bin" / "python"
    site = Path(
        subprocess.run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], capture_output=True,
                       text=True, check=True).stdout.strip()
    )  # fmt: skip
    hook, pth = site / f"{HOOK_MODULE}.py", site / f"{HOOK_MODULE}.pth"
    log.unlink(missing_ok=True)
    hook.write_text(HOOK.format(log=str(log.resolve())))
    pth.write_text(f"import {HOOK_MODULE}\n")
    try:
        code = subprocess.call([py, "-m", "pytest", "-q", "-n", "2", *pytest_args], cwd=clone)
    finally:
        hook.unlink(missing_ok=True)
        pth.unlink(missing_ok=True)
    print(report(log))
    return code


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("clone", type=Path)
    r.add_argument("--log", type=Path, default=Path("ci_cpu.log"))
    r.add_argument("pytest_args", nargs="*")
    s = sub.add_parser("report")
    s.add_argument("log", type=Path)
    a = p.parse_args(argv)
    if a.cmd == "report":
        print(report(a.log))
        return 0
    return run(a.clone, a.log, a.pytest_args)


if __name__ == "__main__":
    sys.exit(main())
