"""Run a scene on the Debian LIGGGHTS binary in a run folder, with progress, checks and resume.

:class:`LiggghtsEngine` is the LIGGGHTS side of :mod:`liggghts_drum.engines` (prepare: the deck
and the resume point; execute: the launcher, its profile; read: the log checks). The run folder
holds everything (see docs/architecture.md); its contract (identity, lock, status, ``run.json``)
is :class:`liggghts_drum.runfolder.RunFolder`'s. A finished folder is returned as it is; one with
restart files resumes from the newest of them, and dumps the killed run wrote past that point are
moved aside, never overwritten. The solver never outlives this process (see
:meth:`.launcher.Launcher.run`), and the log checks that mean failure stop it while it runs.
"""

from __future__ import annotations

import math
import os
import re
import resource
import shutil
import signal
import time
from pathlib import Path

from .. import layout
from ..deck.initial import InitialState
from ..deck.render import Resume, render
from ..engines import Engine, Job, Result
from ..errors import InputError
from ..progress import Progress
from ..runfolder import FolderBusy, RunFolder
from ..scene import Scene, derive
from . import checks
from .launcher import REQUEUE_SIGNAL, Launcher, Outcome, tree_cpu_s, version


def sphere_count(scene: Scene) -> int:
    """Particle spheres in the deck: one per sphere, two per clump."""
    n = derive(scene).n_particles
    return 2 * n if scene.particles.shape == "clump" else n


def latest_restart(run_dir: Path) -> tuple[Path, int] | None:
    """The newest complete restart file ``restart/restart.<step>.bin`` and its step."""
    found = []
    for p in (run_dir / layout.RESTART_DIR).glob(layout.RESTART_PATTERN):
        m = layout.RESTART_STEP.search(p.name)
        if m and p.stat().st_size > 0:
            found.append((int(m.group(1)), p))
    if not found:
        return None
    found.sort()
    step, path = found[-1]
    # A restart is complete once the log shows the run got past it (or wrote it as its last act,
    # LD_DONE); a file from the step the run died at may be half-written: fall back one file.
    logs = [lg.read_text(errors="replace") for lg in run_dir.glob(layout.LOG_PATTERN)]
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
    for p in sorted(run_dir.glob(layout.FORCED_RESTART_PATTERN)):
        m = layout.FORCED_RESTART_STEP.search(p.name)
        if m and p.stat().st_size > 0:
            step = int(m.group(1))
            shutil.move(str(p), run_dir / layout.RESTART_DIR / layout.restart_name(step))
    return step


def _set_aside_dumps(run_dir: Path, from_step: int) -> int:
    """Move dumps at or after ``from_step`` into ``dumps/superseded-<step>/`` (the resumed run rewrites them)."""
    moved = 0
    target = run_dir / layout.DUMPS_DIR / layout.superseded_dir(from_step)
    # LIGGGHTS' own text dumps (frames.dump_files is the rule for all dumps; the deck writes text)
    for p in sorted(f for pat in layout.TEXT_DUMP_PATTERNS for f in (run_dir / layout.DUMPS_DIR).glob(pat)):
        m = layout.TEXT_DUMP_STEP.search(p.name)
        if m and int(m.group(1)) >= from_step:
            target.mkdir(exist_ok=True)
            shutil.move(str(p), target / p.name)
            moved += 1
    return moved


class _LogWatcher:
    """Reads the growing log as it is written: drives the progress display and the live checks.

    Returns a :class:`~liggghts_drum.liggghts.checks.Finding` (the launcher then stops the solver)
    when a check that means failure (lost atoms, NaN) fires on the new lines.
    """

    def __init__(self, path: Path, progress: Progress, start_step: int = 0):
        self.log, self.progress = checks.LiveLog(path), progress
        self.finding: checks.Finding | None = None
        self.step = start_step  # the last step the log has shown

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
            self.step = step
            self.progress.update(step)
        self.finding = self.finding or checks.live_finding(text)
        return self.finding


class _CostTally:
    """The attempt's cost so far into ``run.json`` when a tally is due (the folder's open
    :class:`~liggghts_drum.runfolder.Attempt`, :meth:`~liggghts_drum.runfolder.Attempt.tally_due`).

    A killed runner records nothing at its end; the last tally (:meth:`~liggghts_drum.runfolder.Attempt.tally`) is then
    the attempt's cost. CPU time is the solver's process tree's (:func:`.launcher.tree_cpu_s`).
    """

    def __init__(self, folder: RunFolder, watcher: _LogWatcher, start_step: int, n_spheres: int):
        self.folder, self.watcher = folder, watcher
        self.start_step, self.n_spheres = start_step, n_spheres
        self.pid: int | None = None
        self.t0 = time.monotonic()

    def started(self, pid: int) -> None:
        self.pid = pid

    def __call__(self) -> checks.Finding | None:
        """The watcher's poll, and a tally when one is due."""
        finding = self.watcher()
        attempt = self.folder.attempt
        if self.pid is not None and attempt is not None and attempt.tally_due():
            attempt.tally(
                wall_s=time.monotonic() - self.t0,
                cpu_s=tree_cpu_s(self.pid),
                particle_steps=self.n_spheres * max(0, self.watcher.step - self.start_step),
                last_step=self.watcher.step,
            )
        return finding


def run_liggghts(
    scene: Scene,
    run_dir: str | Path,
    *,
    np: int | None = None,
    launcher: Launcher | None = None,
    timeout_s: float | None = None,
    progress: bool = True,
    stop_at_step: int | None = None,
) -> dict:
    """Run ``scene`` with LIGGGHTS in ``run_dir`` and return its ``run.json`` record.

    :meth:`liggghts_drum.engines.Engine.run` of :class:`LiggghtsEngine`, with the profile given as
    ``launcher`` (binary, MPI launcher) or built for ``np`` ranks (default: ``scene.engine.np``).
    Clump scenes must use one rank.
    """
    return LiggghtsEngine(launcher or Launcher(np=np or scene.engine.np)).run(
        scene, run_dir, timeout_s=timeout_s, progress=progress, stop_at_step=stop_at_step
    )


#: Seconds a solver found in the folder gets to end (its parent died; it writes a restart and exits)
#: before the run refuses the folder; ``$LIGGGHTS_DRUM_STRAY_GRACE_S`` sets another (a slow file
#: system writing a large restart may need more; the fault tests, whose stray never ends, less).
STRAY_GRACE_S = 20.0
STRAY_GRACE_ENV = "LIGGGHTS_DRUM_STRAY_GRACE_S"


def stray_grace_s() -> float:
    """:data:`STRAY_GRACE_S`, or the seconds ``$LIGGGHTS_DRUM_STRAY_GRACE_S`` gives (InputError if not >= 0)."""
    text = os.environ.get(STRAY_GRACE_ENV, "").strip()
    if not text:
        return STRAY_GRACE_S
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0):
        raise InputError(STRAY_GRACE_ENV, text, "seconds >= 0")
    return value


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


class LiggghtsEngine(Engine):
    """The Debian LIGGGHTS binary: a rendered deck, launched by its profile, judged by its log.

    Parameters
    ----------
    launcher : Launcher, optional
        The profile (binary, MPI ranks, MPI launcher); default: the binary on PATH on
        ``scene.engine.np`` ranks.
    """

    name = "liggghts"

    def __init__(self, launcher: Launcher | None = None):
        self.launcher = launcher

    def profile(self, scene: Scene) -> Launcher:
        return self.launcher or Launcher(np=scene.engine.np)

    def integrator(self, scene: Scene) -> str:
        return "verlet"  # nve/sphere and multisphere: LIGGGHTS integrates with velocity Verlet

    def ranks(self, scene: Scene) -> int:
        return self.profile(scene).np

    def parallel(self, scene: Scene) -> bool:
        return scene.particles.shape == "sphere"  # LIGGGHTS-PUBLIC's multisphere runs on one rank only

    def limits(self, scene: Scene) -> None:
        """Clump scenes on one rank only."""
        np = self.ranks(scene)
        if np != 1 and not self.parallel(scene):
            raise InputError(
                "engine.np", np, "1 for clump scenes (LIGGGHTS-PUBLIC's multisphere runs on one rank only)"
            )

    def write_input(
        self,
        scene: Scene,
        run_dir: str | Path | RunFolder,
        resume: Resume | None = None,
        end_step: int | None = None,
    ) -> dict[str, Path]:
        """The deck's inputs in a run folder, claimed for ``scene`` under its lock (``render``).

        A new folder is set up first (:meth:`claim`: a scene that cannot be set up leaves no
        identity); a folder holding another scene, one another process holds and one whose run has
        finished are refused (InputError, nothing written).

        Returns
        -------
        dict
            Paths by role: ``scene``, then the deck's (:func:`liggghts_drum.deck.render.render`).
        """
        folder = RunFolder.of(run_dir)
        with folder.lock():
            folder.refuse_finished("render")
            return self._inputs(scene, folder, resume, end_step, self.claim(scene, folder))

    @staticmethod
    def _inputs(
        scene: Scene, folder: RunFolder, resume: Resume | None, end_step: int | None, initial: InitialState | None
    ) -> dict[str, Path]:
        """The claimed folder's subfolders and the deck's inputs (its lock held)."""
        folder.make_output_dirs()
        return {"scene": folder.scene_file, **render(scene, folder.path, resume, end_step, initial)}

    def prepare(
        self, scene: Scene, folder: RunFolder, *, initial: InitialState | None = None, stop_at_step: int | None = None
    ) -> Job:
        """Refuse a stray solver, pick the resume point, render the deck; nothing runs."""
        run_dir = folder.path
        orphans = solvers_in(run_dir)
        deadline = time.monotonic() + stray_grace_s()
        while orphans and time.monotonic() < deadline:  # one whose parent just died is writing its restart
            time.sleep(0.5)
            orphans = solvers_in(run_dir)
        if orphans:
            pid, cmd = orphans[0]
            raise FolderBusy(run_dir, f"a solver left by an earlier run, pid {pid} ({cmd}),")
        resume = None
        _adopt_forced_restart(run_dir)  # one a solver wrote when its parent died (PR_SET_PDEATHSIG)
        latest = latest_restart(run_dir) if run_dir.exists() else None
        if latest:
            path, step = latest
            resume = Resume(str(path.relative_to(run_dir)), step)
            _set_aside_dumps(run_dir, step)
        paths = self._inputs(scene, folder, resume, stop_at_step, initial)
        log_name = layout.log_file(None if resume is None else resume.step)
        launcher = self.profile(scene)
        return Job(
            command=launcher.command(paths["deck"].name, log_name),
            np=launcher.np,
            start_step=resume.step if resume else 0,
            end_step=stop_at_step,
            log=log_name,
            version=version(launcher.binary),
            private={"launcher": launcher},
        )

    def execute(
        self, scene: Scene, folder: RunFolder, job: Job, *, timeout_s: float | None, progress: bool
    ) -> tuple[Outcome, dict]:
        """Launch the deck with progress, live log checks and cost tallies; ``(outcome, {wall_s, cpu_s})``."""
        run_dir = folder.path
        bar = Progress(
            derive(scene).total_steps,
            label=scene.name,
            start=job.start_step,
            per_step=sphere_count(scene),
            enabled=progress,
        )
        watcher = _LogWatcher(run_dir / job.log, bar, job.start_step)
        tally = _CostTally(folder, watcher, job.start_step, sphere_count(scene))
        usage0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.monotonic()
        try:
            outcome = job.private["launcher"].run(
                job.command, run_dir, run_dir / "stdout.txt", timeout_s=timeout_s, poll=tally, on_start=tally.started
            )
        finally:
            bar.close()
        usage1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        spent = {
            "wall_s": time.monotonic() - t0,
            "cpu_s": (usage1.ru_utime - usage0.ru_utime) + (usage1.ru_stime - usage0.ru_stime),
        }
        return outcome, spent

    def read(self, scene: Scene, folder: RunFolder, job: Job, executed: tuple[Outcome, dict]) -> Result:
        """The log's verdict (:func:`.checks.verdict`): ok, failed or interrupted, with findings.

        A time limit (check ``timeout``) or the requeue signal (check ``requeue``) is a planned
        stop: :func:`liggghts_drum.runfolder.outcome_status` records it ``stopped``.
        """
        outcome, spent = executed
        run_dir = folder.path
        if outcome.stopped_by is None:
            _adopt_forced_restart(run_dir)  # a solver stopped for a failure wrote no restart worth resuming
        log_path = run_dir / job.log
        log = log_path.read_text(errors="replace") if log_path.exists() else ""
        end_step = checks.last_step(log) or job.start_step
        n_spheres = sphere_count(scene)
        cost = dict(spent, particle_steps=n_spheres * max(0, end_step - job.start_step))
        extra = {"signal": signal.Signals(outcome.signal).name} if outcome.signal else {}
        ctx = checks.LogContext(
            expected_grains=n_spheres,
            expected_steps=job.end_step or derive(scene).total_steps,
            exit_code=outcome.code,
            timed_out=outcome.timed_out,
            extra=extra,
        )
        status, findings = checks.verdict(log, ctx)
        if status == "interrupted" and outcome.signal == REQUEUE_SIGNAL:  # planned: the job's time is up
            findings[0] = checks.Finding(
                "requeue",
                f"stopped by {extra['signal']}, the job's time limit is near "
                "(it resumes from the restart LIGGGHTS wrote when run again)",
            )
        if status != "ok":
            tail = "" if status == "interrupted" else checks.tail(log or _stdout_tail(run_dir))
            return Result(
                status,
                end_step,
                reason=findings[0].reason,
                findings=[f.__dict__ for f in findings],
                log_tail=tail,
                **cost,
            )
        return Result("ok" if job.end_step is None else "stopped", end_step, **cost)


def _stdout_tail(run_dir: Path) -> str:
    p = run_dir / "stdout.txt"
    return checks.tail(p.read_text(errors="replace")) if p.exists() else ""
