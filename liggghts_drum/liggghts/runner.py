"""Run a scene on the Debian LIGGGHTS binary in a run folder, with progress, checks and resume.

The run folder holds everything (see docs/architecture.md); its contract (identity, lock, status,
``run.json``) is :class:`liggghts_drum.runfolder.RunFolder`'s. A finished folder is returned as it
is; one with restart files resumes from the newest of them, and dumps the killed run wrote past
that point are moved aside, never overwritten. The solver never outlives this process (see
:meth:`.launcher.Launcher.run`), and the log checks that mean failure stop it while it runs.
"""

from __future__ import annotations

import os
import re
import resource
import shutil
import signal
import time
from pathlib import Path

from ..deck.render import Resume, render
from ..errors import InputError, RunFailure, RunInterrupted
from ..progress import Progress
from ..runfolder import FolderBusy, RunFolder, this_command
from ..scene import Scene, derive
from . import checks
from .launcher import Launcher, version

_RESTART_RE = re.compile(r"restart\.(\d+)\.bin$")
_DUMP_RE = re.compile(r"dump\.(\d+)\.txt(\.gz)?$")


def sphere_count(scene: Scene) -> int:
    """Particle spheres in the deck: one per sphere, two per clump."""
    n = derive(scene).n_particles
    return 2 * n if scene.particles.shape == "clump" else n


def latest_restart(run_dir: Path) -> tuple[Path, int] | None:
    """The newest complete restart file ``restart/restart.<step>.bin`` and its step."""
    found = []
    for p in (run_dir / "restart").glob("restart.*.bin"):
        m = _RESTART_RE.search(p.name)
        if m and p.stat().st_size > 0:
            found.append((int(m.group(1)), p))
    if not found:
        return None
    found.sort()
    step, path = found[-1]
    # A restart is complete once the log shows the run got past it (or wrote it as its last act,
    # LD_DONE); a file from the step the run died at may be half-written: fall back one file.
    logs = [lg.read_text(errors="replace") for lg in run_dir.glob("log*.liggghts")]
    past = max((checks.last_step(t) or 0 for t in logs), default=0) > step
    done = any(re.search(rf"^LD_DONE {step}\s*$", t, re.M) for t in logs)
    # On SIGTERM LIGGGHTS writes a complete "forced" restart at the step it stopped (adopted
    # into restart/ by _adopt_forced_restart), and says so in the log.
    done = done or any("Forced restart written" in t and checks.last_step(t) == step for t in logs)
    if not (past or done) and len(found) > 1:
        step, path = found[-2]
    return path, step


def _adopt_forced_restart(run_dir: Path) -> int | None:
    """Move LIGGGHTS' SIGTERM restart (``restart_forced_liggghts_<step>.data``) into ``restart/``.

    An interrupted run then resumes from the step it was stopped at, not the last periodic restart.
    """
    step = None
    for p in sorted(run_dir.glob("restart_forced_liggghts_*.data")):
        m = re.search(r"_(\d+)\.data$", p.name)
        if m and p.stat().st_size > 0:
            step = int(m.group(1))
            shutil.move(str(p), run_dir / "restart" / f"restart.{step}.bin")
    return step


def _set_aside_dumps(run_dir: Path, from_step: int) -> int:
    """Move dumps at or after ``from_step`` into ``dumps/superseded-<step>/`` (the resumed run rewrites them)."""
    moved = 0
    target = run_dir / "dumps" / f"superseded-{from_step}"
    for p in sorted((run_dir / "dumps").glob("dump.*.txt*")):
        m = _DUMP_RE.search(p.name)
        if m and int(m.group(1)) >= from_step:
            target.mkdir(exist_ok=True)
            shutil.move(str(p), target / p.name)
            moved += 1
    return moved


def check_run_folder(scene: Scene, run_dir: Path) -> dict | None:
    """Refuse a folder that holds another scene; return its ``run.json`` if it holds this one.

    See :meth:`liggghts_drum.runfolder.RunFolder.check`.
    """
    return RunFolder(run_dir).check(scene)


class _LogWatcher:
    """Reads the growing log as it is written: drives the progress display and the live checks.

    Returns a :class:`~liggghts_drum.liggghts.checks.Finding` (the launcher then stops the solver)
    when a check that means failure (lost atoms, NaN) fires on the new lines.
    """

    def __init__(self, path: Path, progress: Progress):
        self.log, self.progress = checks.LiveLog(path), progress
        self.finding: checks.Finding | None = None

    def __call__(self) -> checks.Finding | None:
        text = self.log.read()
        if not text:
            return None
        step = None
        for ln in text.splitlines():
            parts = ln.split()
            if len(parts) >= 2 and parts[0].isdigit() and parts[1].isdigit():
                step = int(parts[0])
        if step is not None:
            self.progress.update(step)
        self.finding = self.finding or checks.live_finding(text)
        return self.finding


def run_liggghts(scene: Scene, run_dir: str | Path, *, np: int | None = None, launcher: Launcher | None = None,
                 timeout_s: float | None = None, progress: bool = True, stop_at_step: int | None = None) -> dict:
    """Run ``scene`` with LIGGGHTS in ``run_dir`` and return its ``run.json`` record.

    The folder's lock is held for the whole run (:class:`~liggghts_drum.runfolder.RunFolder`).

    Parameters
    ----------
    scene : Scene
    run_dir : path
        New/empty folder, or one holding this scene (then it resumes or returns at once if done).
    np : int, optional
        MPI ranks (default: ``scene.engine.np``). Clump scenes must use 1.
    launcher : Launcher, optional
        Binary and MPI launcher; built from ``np`` if omitted.
    timeout_s : float, optional
        Stop the run after this many seconds (it can be resumed later).
    progress : bool
        Show a progress display on stderr.
    stop_at_step : int, optional
        Testing aid: end the run early at this step, as an interruption would (no ``ok``).

    Raises
    ------
    InputError, SetupError
        Before launch (:class:`~liggghts_drum.runfolder.FolderBusy` when another process runs it).
    RunInterrupted
        The run was stopped by a signal or its time limit; it resumes when run again.
    RunFailure
        The run was launched and failed; carries the folder, command and log tail.
    """
    run_dir = Path(run_dir).resolve()
    np = np or scene.engine.np
    if scene.particles.shape == "clump" and np != 1:
        raise InputError("engine.np", np, "1 for clump scenes (LIGGGHTS-PUBLIC's multisphere runs on one rank only)")
    folder = RunFolder(run_dir)
    with folder.lock():
        record = folder.claim(scene)
        if folder.finished():
            return record
        return _run(scene, folder, np=np, launcher=launcher or Launcher(np=np), timeout_s=timeout_s,
                    progress=progress, stop_at_step=stop_at_step)


#: Seconds a solver found in the folder gets to end (its parent died; it writes a restart and exits).
STRAY_GRACE_S = 20.0


def solvers_in(run_dir: Path) -> list[tuple[int, str]]:
    """``[(pid, command)]`` of LIGGGHTS or MPI processes working in ``run_dir`` (from /proc).

    A solver an older version of this package left running when its parent died holds no lock;
    it is found by its working directory.
    """
    found = []
    for p in Path("/proc").glob("[0-9]*"):
        try:
            if os.readlink(p / "cwd") != str(run_dir):
                continue
            argv = (p / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        exe = Path(argv[0].decode(errors="replace")).name
        if exe.startswith(("liggghts", "lmp", "mpirun", "mpiexec", "orterun")) and int(p.name) != os.getpid():
            found.append((int(p.name), b" ".join(argv).decode(errors="replace").strip()))
    return found


def _run(scene: Scene, folder: RunFolder, *, np, launcher, timeout_s, progress, stop_at_step) -> dict:
    run_dir = folder.path
    orphans = solvers_in(run_dir)
    deadline = time.monotonic() + STRAY_GRACE_S
    while orphans and time.monotonic() < deadline:  # one whose parent just died is writing its restart
        time.sleep(0.5)
        orphans = solvers_in(run_dir)
    if orphans:
        pid, cmd = orphans[0]
        raise FolderBusy(run_dir, f"a solver left by an earlier run, pid {pid} ({cmd}),")
    d = derive(scene)
    resume = None
    _adopt_forced_restart(run_dir)  # one a solver wrote when its parent died (PR_SET_PDEATHSIG)
    latest = latest_restart(run_dir) if run_dir.exists() else None
    if latest:
        path, step = latest
        resume = Resume(str(path.relative_to(run_dir)), step)
        _set_aside_dumps(run_dir, step)
    paths = render(scene, run_dir, resume, end_step=stop_at_step)
    log_name = "log.liggghts" if resume is None else f"log.resume.{resume.step}.liggghts"
    cmd = launcher.command(paths["deck"].name, log_name)
    n_spheres = sphere_count(scene)
    start_step = resume.step if resume else 0
    record = folder.begin(scene, engine="liggghts", np=np, command=cmd, resumed_from_step=start_step, log=log_name,
                          liggghts_version=version(launcher.binary))
    bar = Progress(d.total_steps, label=scene.name, start=start_step, per_step=n_spheres, enabled=progress)
    watcher = _LogWatcher(run_dir / log_name, bar)
    usage0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    outcome = None
    try:
        outcome = launcher.run(cmd, run_dir, run_dir / "stdout.txt", timeout_s=timeout_s, poll=watcher)
    finally:
        bar.close()
        usage1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        spent = {"wall_s": time.monotonic() - t0,
                 "cpu_s": (usage1.ru_utime - usage0.ru_utime) + (usage1.ru_stime - usage0.ru_stime)}
        if outcome is None:  # the launcher itself raised: the solver is stopped, the attempt is over
            folder.end(record, "interrupted", reason="the runner stopped before the solver ended", **spent)
    if outcome.stopped_by is None:
        _adopt_forced_restart(run_dir)  # a solver stopped for a failure wrote no restart worth resuming
    log_path = run_dir / log_name
    log = log_path.read_text(errors="replace") if log_path.exists() else ""
    end_step = checks.last_step(log) or start_step
    spent["particle_steps"] = n_spheres * max(0, end_step - start_step)
    extra = {"signal": signal.Signals(outcome.signal).name} if outcome.signal else {}
    ctx = checks.LogContext(expected_grains=n_spheres, expected_steps=stop_at_step or d.total_steps,
                            exit_code=outcome.code, timed_out=outcome.timed_out, extra=extra)
    status, findings = checks.verdict(log, ctx)
    if status != "ok":
        folder.end(record, status, reason=findings[0].reason, findings=[f.__dict__ for f in findings],
                   last_step=end_step, **spent)
        if status == "interrupted":
            raise RunInterrupted(findings[0].reason, run_dir, cmd, resume=this_command())
        raise RunFailure(findings[0].reason, run_dir, cmd, checks.tail(log or _stdout_tail(run_dir)))
    record = folder.end(record, "ok" if stop_at_step is None else "stopped", last_step=end_step, **spent)
    rate = record["particle_steps"] / record["wall_s"] / np if record["wall_s"] > 0 else None
    return folder.update(record, particle_steps_per_s_per_rank=rate)


def _stdout_tail(run_dir: Path) -> str:
    p = run_dir / "stdout.txt"
    return checks.tail(p.read_text(errors="replace")) if p.exists() else ""
