"""Running a sweep's points: one point in this process, or a local pool of point subprocesses.

Every point runs as ``python -m liggghts_drum sweep --point WS/<digest>`` (the local pool and the
SLURM array run the same command). That process holds the point's run-folder lock for the whole run, so two
sweeps on one workspace never run a point twice; a killed point leaves its restart files and
resumes when it is run again.
"""

from __future__ import annotations

import logging
import os
import resource
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from ..engines import REQUEUE_REASON, engine_for, requeue_stops
from ..errors import DrumError, InputError, RequeueStop, RunFailure, RunInterrupted, RunStopped, os_error_text
from ..frames import dump_files
from ..io import read_json, write_json
from ..layout import DUMP_STEP, DUMPS_DIR
from ..liggghts.launcher import die_with_parent
from ..progress import _hms
from ..runfolder import RunFolder, heartbeat, this_command
from ..scene import SCENE_FILE, derive
from .workspace import Workspace, settled

log = logging.getLogger(__name__)


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _cpu() -> float:
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


def total_cpu_s(point_attempts: list[dict], run_attempts: list[dict]) -> float:
    """A point's CPU seconds over all its attempts, a killed one's counted from its run's cost tally.

    A point attempt measures its own CPU (simulation and analysis) when it ends; one killed with
    the machine never ends, so its cost is lost — but the run attempts it launched wrote a running
    tally into ``run.json`` (:meth:`~liggghts_drum.runfolder.RunFolder.tally`). A killed point
    attempt therefore counts the ``cpu_s`` of the run attempts started between its start and the
    next point attempt's (ISO timestamps of one clock).

    Examples
    --------
    >>> points = [{"started": "2026-01-01T00:00:00"}, {"started": "2026-01-02T00:00:00", "finished": "x", "cpu_s": 5.0}]
    >>> runs = [{"started": "2026-01-01T00:00:01", "cpu_s": 40.0}, {"started": "2026-01-02T00:00:01", "cpu_s": 4.0}]
    >>> total_cpu_s(points, runs)  # the killed attempt's run tally, then the finished attempt's own measure
    45.0
    """
    total = 0.0
    for i, pa in enumerate(point_attempts):
        if "finished" in pa:
            total += pa.get("cpu_s", 0.0)
            continue
        start = pa.get("started", "")
        end = point_attempts[i + 1].get("started", "") if i + 1 < len(point_attempts) else None
        total += sum(
            ra.get("cpu_s") or 0.0
            for ra in run_attempts
            if ra.get("started", "") >= start and (end is None or ra.get("started", "") < end)
        )
    return total


def _raise_interrupt(signum, frame):  # pragma: no cover - exercised through subprocesses
    raise KeyboardInterrupt(f"signal {signum}")


def run_point(point_dir: str | Path, *, timeout_s: float | None = None) -> int:
    """Run one point folder's ``scene.toml`` under its lock; record the outcome in ``point.json``.

    Returns 0 when the point is done, 1 when it failed (the reason is in ``point.json``), 3 when it
    was stopped (its time limit, the SLURM requeue signal SIGUSR1, which also stops it as planned
    outside the simulation: :func:`liggghts_drum.engines.requeue_stops`) or interrupted: it resumes
    next time; 130 on another signal outside the simulation.
    """
    folder = RunFolder(point_dir, key="--point")
    d = folder.path
    scene = folder.saved_scene()
    if scene is None:
        raise InputError("--point", str(d), f"a sweep point folder holding {SCENE_FILE}")
    heartbeat()  # a point's log is a SLURM task's or the pool's sweep.log: nobody watches it live
    signal.signal(signal.SIGTERM, _raise_interrupt)
    signal.signal(signal.SIGHUP, _raise_interrupt)  # the driver's death (the pool's PDEATHSIG)
    # the requeue signal outside the solver: a planned stop (the launcher forwards it during one)
    with requeue_stops(), folder.lock(wait=True):
        if folder.done():
            return 0
        from ..workflow import run_scene

        record = read_json(d / "point.json") or {}
        attempt = {
            "started": _now(),
            "host": socket.gethostname(),
            "pid": os.getpid(),
            "slurm_job": os.environ.get("SLURM_JOB_ID"),
            # the array task as squeue and sacct name it (7_0); the job id alone is the task's own
            **(
                {"slurm_task": f"{os.environ['SLURM_ARRAY_JOB_ID']}_{os.environ['SLURM_ARRAY_TASK_ID']}"}
                if os.environ.get("SLURM_ARRAY_JOB_ID") and os.environ.get("SLURM_ARRAY_TASK_ID")
                else {}
            ),
        }
        record.update(status="running", reason="", digest=scene.digest(), name=scene.name)
        record.setdefault("attempts", []).append(attempt)
        write_json(d / "point.json", record)
        t0, c0 = time.monotonic(), _cpu()
        status, reason, code = "failed", "", 1
        try:
            run = run_scene(scene, folder, timeout_s=timeout_s, progress=False)
            if folder.done():
                status, code = "ok", 0
            else:
                status, code = "interrupted", 3
                reason = f"run ended with status {run.get('status')!r}"
        except RunInterrupted as exc:
            status = "stopped" if isinstance(exc, RunStopped) else "interrupted"
            code, reason = 3, exc.reason
            log.warning("%s", exc.details())
        except RunFailure as exc:
            status, code, reason = "failed", 1, exc.reason
            log.error("%s", exc.details())
        except DrumError as exc:
            reason = exc.one_line().removeprefix("error: ")
            log.error("%s", exc.one_line())
        except OSError as exc:  # the file system (disk full, read-only), not the point: resumable (exit 3)
            status, code, reason = "interrupted", 3, os_error_text(exc)
            log.error("error: %s (point folder %s left resumable)", reason, d)
        except RequeueStop:  # outside the simulation (before it, or in the analysis)
            status, reason, code = "stopped", REQUEUE_REASON, 3
            log.warning("stopped outside the simulation; resume with: %s (%s)", this_command(), reason)
        except KeyboardInterrupt:
            status, reason, code = "interrupted", "interrupted by a signal", 130
        except Exception as exc:  # a bug must not stop the sweep: record it with the traceback
            reason = f"{type(exc).__name__}: {exc}"
            log.exception("point %s: %s", scene.name, reason)
        finally:
            wall, cpu = time.monotonic() - t0, _cpu() - c0
            attempt.update(finished=_now(), wall_s=wall, cpu_s=cpu, outcome=status, reason=reason)
            record.update(
                status=status,
                reason=reason,
                wall_s_total=sum(a.get("wall_s", 0.0) for a in record["attempts"]),
                cpu_s_total=total_cpu_s(record["attempts"], (folder.record() or {}).get("attempts", [])),
            )
            write_json(d / "point.json", record)
        return code


def point_command(point_dir: Path, timeout_s: float | None = None) -> list[str]:
    """The command that runs one point (shared by the local pool and the SLURM array)."""
    cmd = [sys.executable, "-m", "liggghts_drum", "sweep", "--point", str(point_dir)]
    if timeout_s is not None:
        cmd += ["--timeout-s", repr(float(timeout_s))]
    return cmd


@dataclass
class _Job:
    digest: str
    np: int
    work: float  # particle-steps of the whole run
    total_steps: int
    proc: subprocess.Popen | None = None
    start_step: int = 0
    log: object = None


def _current_step(d: Path) -> int:
    """The newest dump step of run folder ``d`` (0 before the first dump): its dumps by the one rule."""
    steps = [int(m.group(1)) for p in dump_files(d / DUMPS_DIR) if (m := DUMP_STEP.search(Path(p).name))]
    return max(steps, default=0)


@dataclass
class _Display:
    name: str
    total: int
    enabled: bool = True
    stream: object = None
    t0: float = field(default_factory=time.monotonic)
    last: str = ""

    def __post_init__(self):
        self.stream = self.stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def show(self, done: int, running: int, failed: int, queued: int, eta_s: float | None, final=False):
        if not self.enabled:
            return
        eta = _hms(eta_s) if eta_s is not None else "?"
        counts = f"sweep {self.name}: {done}/{self.total} done, {running} running, {failed} failed, {queued} queued"
        msg = f"{counts}, elapsed {_hms(time.monotonic() - self.t0)}, ETA {eta if not final else '0:00'}"
        if self.tty:
            self.stream.write("\r" + msg.ljust(len(self.last)) + ("\n" if final else ""))
            self.stream.flush()
        elif counts != self.last.split(", elapsed")[0]:
            self.stream.write(msg + "\n")
            self.stream.flush()
        self.last = msg


def cores_available() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def plan_jobs(
    jobs: int | None, max_np: int, *, oversubscribe: bool, cores: int | None = None, min_np: int | None = None
) -> int:
    """Points at a time: ``jobs x np <= cores`` unless oversubscribing.

    ``min_np``: the fewest ranks a point takes, when points differ (``reproduce --np auto``): the
    pool then starts a point only when its ranks are free (:func:`run_pool`), so as many points as
    the smallest fit may run at once.
    """
    cores = cores or cores_available()
    if max_np > cores and not oversubscribe:
        raise InputError(
            "--np", max_np, f"at most {cores} MPI ranks on this machine's {cores} cores (or --oversubscribe)"
        )
    least = max_np if min_np is None else min(min_np, max_np)
    fit = max(1, cores // least)
    if jobs is None:
        return fit
    if jobs * least > cores and not oversubscribe:
        raise InputError(
            "--jobs",
            jobs,
            f"at most {fit} points at a time with {least} rank(s) each on {cores} cores (or --oversubscribe)",
        )
    return jobs


def _next_job(queue: list, ws: Workspace, outcome: dict, retry_failed: bool):
    """Take the next job off ``queue`` as the folders stand now (another driver may have moved on).

    A point another process finished (or failed) since the plan is recorded and skipped (None);
    one another process has started since is put back last while a point nobody runs is queued,
    so two drivers of one workspace do not both wait on the same point's lock.
    """
    job = queue.pop(0)
    st, why = ws.status(job.digest)
    if settled(st, retry_failed):
        outcome[job.digest] = (st, why)
        return None
    if st == "running" and any(ws.status(j.digest)[0] != "running" for j in queue):
        queue.append(job)
        return None
    return job


def run_pool(
    ws: Workspace,
    digests: Sequence[str],
    *,
    jobs: int,
    cores: int,
    timeout_s: float | None = None,
    retry_failed: bool = False,
    progress: bool = True,
    name: str = "sweep",
    command: Callable[[Path, float | None], list[str]] = point_command,
    poll_s: float = 0.5,
) -> dict[str, tuple[str, str]]:
    """Run the unfinished points ``digests`` of ``ws``, ``jobs`` at a time; returns ``{digest: (status, reason)}``.

    Finished points are skipped, interrupted ones resume, failed ones are skipped unless
    ``retry_failed``; a point another process is running is queued last (its runner waits for the lock).
    """
    queue, later, outcome = [], [], {}
    for dg in digests:
        st, why = ws.status(dg)
        if settled(st, retry_failed):
            outcome[dg] = (st, why)
            continue
        scene = RunFolder(ws.point_dir(dg)).saved_scene()
        der = derive(scene)
        job = _Job(dg, engine_for(scene).ranks(scene), float(der.total_steps) * der.n_particles, der.total_steps)
        (later if st == "running" else queue).append(job)
    queue += later
    n_total = len(digests)
    display = _Display(name, n_total, enabled=progress)
    running: list[_Job] = []
    done_work, t0 = 0.0, time.monotonic()
    old_term = signal.signal(signal.SIGTERM, _raise_interrupt)

    def counts():
        values = list(outcome.values())
        return (sum(s == "done" for s, _ in values), sum(s == "failed" for s, _ in values))

    driver = os.getpid()
    try:
        while queue or running:
            used = sum(j.np for j in running)
            while queue and len(running) < jobs and (not running or used + queue[0].np <= cores):
                job = _next_job(queue, ws, outcome, retry_failed)
                if job is None:
                    continue
                d = ws.point_dir(job.digest)
                job.start_step = _current_step(d)
                job.log = open(d / "sweep.log", "ab")
                job.proc = subprocess.Popen(
                    command(d, timeout_s),
                    stdout=job.log,
                    stderr=subprocess.STDOUT,
                    cwd=d,
                    env=dict(os.environ, PYTHONUNBUFFERED="1"),
                    # a worker dies with its driver, even a kill -9'd one: it gets SIGHUP, records the
                    # point interrupted (resumable) and stops its solver, which dies with it in turn
                    preexec_fn=lambda: die_with_parent(driver, signal.SIGHUP),
                )
                running.append(job)
                used += job.np
            for job in list(running):
                if job.proc.poll() is None:
                    continue
                job.log.close()
                running.remove(job)
                st, why = ws.status(job.digest)
                if st == "done":
                    done_work += job.work * max(0.0, 1 - job.start_step / max(1, job.total_steps))
                elif st != "failed":
                    code = job.proc.returncode
                    if code in (3, 130):
                        st = "interrupted"
                    else:  # the runner died before recording an outcome
                        st = "failed"
                        why = why or (
                            f"point runner exited with status {code} (see {ws.point_dir(job.digest) / 'sweep.log'})"
                        )
                outcome[job.digest] = (st, why)
            partial = sum(
                j.work * max(0, _current_step(ws.point_dir(j.digest)) - j.start_step) / max(1, j.total_steps)
                for j in running
            )
            left = sum(j.work for j in queue) + sum(
                j.work * (1 - _current_step(ws.point_dir(j.digest)) / max(1, j.total_steps)) for j in running
            )
            rate = (done_work + partial) / max(1e-9, time.monotonic() - t0)
            n_done, n_failed = counts()
            display.show(n_done, len(running), n_failed, len(queue), left / rate if rate > 0 else None)
            if running:
                time.sleep(poll_s)
    except KeyboardInterrupt:
        for job in running:
            if job.proc.poll() is None:
                job.proc.terminate()
        deadline = time.monotonic() + 30
        for job in running:
            try:
                job.proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                job.proc.kill()
                job.proc.wait()
            job.log.close()
        raise
    finally:
        signal.signal(signal.SIGTERM, old_term)
    n_done, n_failed = counts()
    display.show(n_done, 0, n_failed, 0, 0.0, final=True)
    return outcome
