"""Class: a sweep's point workers and their solvers die with the driver (issue 24 § 3).

``kill -9`` of a ``sweep`` driver used to leave its ``sweep --point`` worker and LIGGGHTS running
(only the solver had a parent-death signal, to the worker). The pool now starts every worker with
``PR_SET_PDEATHSIG`` to the driver: the worker gets SIGTERM, records its point interrupted and stops
its solver; the next sweep resumes the point.
"""

import json
import os
import signal

from faultkit import procs_in, short_small_toml, solvers_in, wait_for


def test_kill_9_of_the_driver_takes_its_worker_and_solver_and_the_sweep_resumes(runs, tmp_path):
    (tmp_path / "scene.toml").write_text(short_small_toml(), encoding="utf-8")
    (tmp_path / "s.toml").write_text('[sweep]\nname = "k9"\nworkspace = "ws"\nbase = "scene.toml"\n')
    ws = tmp_path / "ws"
    driver = runs.start("sweep", tmp_path / "s.toml", "-o", ws, "-q", "--jobs", "1")
    wait_for(lambda: solvers_in(ws), timeout_s=120, what="the point's solver")
    workers = [pid for pid, cmd in procs_in(ws) if "--point" in cmd]
    assert workers
    os.kill(driver.pid, signal.SIGKILL)
    driver.wait()
    wait_for(lambda: not procs_in(ws), timeout_s=30, what="the worker and solver to end with the driver")
    (point,) = [p for p in ws.iterdir() if (p / "point.json").exists()]
    assert json.loads((point / "point.json").read_text())["status"] in ("interrupted", "stopped")
    again = runs.run("sweep", tmp_path / "s.toml", "-o", ws, "-q", "--jobs", "1", timeout=600)
    assert again.returncode == 0, again.stderr[-2000:]
    assert json.loads((point / "point.json").read_text())["status"] == "ok"
