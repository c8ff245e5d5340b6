"""CPU and wall of every test, by worker: a pytest plugin, and a report of what it logged.

Usage (any tree; ``benchmarks`` on ``sys.path`` so that pytest finds the plugin)::

    CI_TEST_CPU_LOG=tests.log PYTHONPATH=benchmarks python -m pytest -q -n 2 -p ci_test_cpu
    python benchmarks/ci_test_cpu.py tests.log [--top 10]

Per test (setup + call + teardown, so a module fixture lands on the first test of its file) the
plugin appends one line: the xdist worker, the wall start and end, the worker's own CPU (user +
sys) and the CPU of the children it waited for in that span (LIGGGHTS, ``python -m liggghts_drum``
subprocesses). A child still running when its test ends counts where it is waited for.

The report gives the slowest tests and files by CPU, and each worker's busy time and when it went
idle: a worker that ends long before the other is the critical path's sign.
"""

from __future__ import annotations

import argparse
import collections
import os
import resource
import time

_START: dict[str, tuple[float, float, float]] = {}
_ON = {"log": True}


def pytest_configure(config):
    # The xdist controller hears every worker's test start and end: only the process running a test logs it.
    _ON["log"] = hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None)


def _cpu() -> tuple[float, float]:
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime, c.ru_utime + c.ru_stime


def pytest_runtest_logstart(nodeid, location):
    _START[nodeid] = (time.time(), *_cpu())


def pytest_runtest_logfinish(nodeid, location):
    log = os.environ.get("CI_TEST_CPU_LOG")
    if not log or not _ON["log"] or nodeid not in _START:
        return
    t0, own0, kids0 = _START.pop(nodeid)
    own, kids = _cpu()
    worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
    with open(log, "a") as f:
        f.write(f"{worker}\t{t0:.3f}\t{time.time():.3f}\t{own - own0:.3f}\t{kids - kids0:.3f}\t{nodeid}\n")


def read(path: str) -> list[tuple[str, float, float, float, float, str]]:
    rows = []
    for ln in open(path):
        w, t0, t1, own, kids, nodeid = ln.rstrip("\n").split("\t", 5)
        rows.append((w, float(t0), float(t1), float(own), float(kids), nodeid))
    return rows


def report(path: str, top: int = 10) -> str:
    rows = read(path)
    if any(r[0] != "main" for r in rows):  # a log from before the controller kept quiet: the workers' lines
        rows = [r for r in rows if r[0] != "main"]
    t_start, t_end = min(r[1] for r in rows), max(r[2] for r in rows)
    cpu = sum(r[3] + r[4] for r in rows)
    out = [
        f"- {len(rows)} tests; first start to last end {t_end - t_start:.0f} s; CPU in tests "
        f"{cpu:.0f} s (workers {sum(r[3] for r in rows):.0f} s, their children {sum(r[4] for r in rows):.0f} s)",
    ]
    by_worker = collections.defaultdict(list)
    for r in rows:
        by_worker[r[0]].append(r)
    for w in sorted(by_worker):
        rs = by_worker[w]
        busy = sum(r[2] - r[1] for r in rs)
        out.append(
            f"- worker {w}: {len(rs)} tests, busy {busy:.0f} s, CPU {sum(r[3] + r[4] for r in rs):.0f} s, "
            f"idle from {max(r[2] for r in rs) - t_start:.0f} s"
        )
    out += ["", "| CPU s | of which children | wall s | test |", "|---:|---:|---:|---|"]
    for r in sorted(rows, key=lambda r: -(r[3] + r[4]))[:top]:
        out.append(f"| {r[3] + r[4]:.1f} | {r[4]:.1f} | {r[2] - r[1]:.1f} | `{r[5]}` |")
    files: dict[str, list[float]] = collections.defaultdict(lambda: [0.0, 0.0, 0.0])
    for r in rows:
        f = files[r[5].split("::")[0]]
        f[0] += r[3] + r[4]
        f[1] += r[4]
        f[2] += r[2] - r[1]
    out += ["", "| CPU s | of which children | wall s | file |", "|---:|---:|---:|---|"]
    for name, (c, k, wall) in sorted(files.items(), key=lambda kv: -kv[1][0])[:top]:
        out.append(f"| {c:.1f} | {k:.1f} | {wall:.1f} | `{name}` |")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log")
    ap.add_argument("--top", type=int, default=10)
    args = ap.parse_args()
    print(report(args.log, args.top))


if __name__ == "__main__":
    main()
