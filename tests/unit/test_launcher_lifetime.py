"""The solver's lifetime (Launcher.run): its own process group, signals forwarded, live log checks.

A stand-in solver (a Python script) replaces LIGGGHTS; tests/faults/ does the same on the real one.
"""

import os
import signal
import sys
import threading
import time
from pathlib import Path

from liggghts_drum.liggghts import checks
from liggghts_drum.liggghts.launcher import Launcher
from liggghts_drum.liggghts.runner import _LogWatcher
from liggghts_drum.progress import Progress

DATA = Path(__file__).resolve().parents[1] / "data"  # tests/data (conftest is ambiguous: tests/faults has one too)

SOLVER = r"""
import signal, sys, time
signal.signal(signal.SIGTERM, lambda *a: (open("got_term", "w").write("x"), sys.exit(7)))
with open("log.liggghts", "w") as log:
    for line in open(sys.argv[1]):
        log.write(line)
        log.flush()
time.sleep(60)
"""


def _nan_only(tmp_path):
    """nan_thermo.log up to its NaN row (the saved log then also loses its atoms)."""
    p = tmp_path / "nan_only.log"
    p.write_text((DATA / "logs" / "nan_thermo.log").read_text().split("ERROR")[0])
    return p


def _solver(tmp_path, log_source):
    (tmp_path / "solver.py").write_text(SOLVER)
    return [sys.executable, str(tmp_path / "solver.py"), str(log_source)]


def test_nan_in_the_growing_log_stops_the_solver_at_once(tmp_path):
    watcher = _LogWatcher(tmp_path / "log.liggghts", Progress(1000, enabled=False))
    t0 = time.monotonic()
    out = Launcher().run(
        _solver(tmp_path, _nan_only(tmp_path)), tmp_path, tmp_path / "stdout.txt", poll=watcher, poll_interval_s=0.1
    )
    assert time.monotonic() - t0 < 20
    assert out.stopped_by is not None and out.stopped_by.check == "nan"
    assert out.code == -signal.SIGKILL and not (tmp_path / "got_term").exists()  # no restart of a broken state


def test_a_sound_log_does_not_stop_the_solver(tmp_path):
    watcher = _LogWatcher(tmp_path / "log.liggghts", Progress(1000, enabled=False))
    out = Launcher().run(
        _solver(tmp_path, DATA / "logs" / "ok_small.log"),
        tmp_path,
        tmp_path / "stdout.txt",
        poll=watcher,
        poll_interval_s=0.1,
        timeout_s=3,
    )
    assert out.stopped_by is None and out.timed_out and (tmp_path / "got_term").exists()


def test_sigterm_to_this_process_is_forwarded_to_the_solver_group(tmp_path):
    seen = {}

    def poll():
        pid = int(open(tmp_path / "pid").read()) if (tmp_path / "pid").exists() else None
        if pid and "pgid" not in seen:
            seen["pgid"] = os.getpgid(pid)
            seen["pid"] = pid

    (tmp_path / "solver.py").write_text("import os\nopen('pid', 'w').write(str(os.getpid()))\n" + SOLVER)
    cmd = [sys.executable, str(tmp_path / "solver.py"), str(DATA / "logs" / "ok_small.log")]
    threading.Timer(2.0, os.kill, (os.getpid(), signal.SIGTERM)).start()
    before = signal.getsignal(signal.SIGTERM)
    out = Launcher().run(cmd, tmp_path, tmp_path / "stdout.txt", poll=poll, poll_interval_s=0.1, timeout_s=30)
    assert out.signal == signal.SIGTERM and not out.timed_out and out.code == 7
    assert (tmp_path / "got_term").exists()
    assert seen["pgid"] == seen["pid"] != os.getpgid(0)  # its own process group
    assert signal.getsignal(signal.SIGTERM) is before  # this process's handler is back


def test_live_checks_find_failures_in_saved_logs(tmp_path):
    assert checks.live_finding((DATA / "logs" / "lost_atoms.log").read_text()).check == "lost_atoms"
    assert checks.live_finding(_nan_only(tmp_path).read_text()).check == "nan"
    assert checks.live_finding((DATA / "logs" / "ok_small.log").read_text()) is None


def test_verdict_puts_a_failure_before_an_interruption(tmp_path):
    nan = _nan_only(tmp_path).read_text()
    st, found = checks.verdict(nan, checks.LogContext(timed_out=True))
    assert st == "failed" and found[0].check == "nan"
    truncated = (DATA / "logs" / "truncated.log").read_text()
    st, found = checks.verdict(truncated, checks.LogContext(extra={"signal": "SIGTERM"}))
    assert st == "interrupted" and "SIGTERM" in found[0].reason
