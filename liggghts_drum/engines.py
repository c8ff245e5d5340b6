"""One interface to the DEM engines, in the spirit of ASE's ``GenericFileIOCalculator``.

An :class:`Engine` runs a scene in a run folder in three steps, one method each, after a check:

``check``
    refuse a scene the engine cannot run or set up, before the folder is claimed: its limits, and
    for a new folder the set-up check (the initial state is generated, once: the inputs start from
    it); a folder that holds the scene already is not set up again.
``prepare``
    write the inputs into the folder and find where the run starts (a resume point); runs nothing.
``execute``
    run the solver until it ends, a live check stops it, a signal arrives or its time limit passes.
``read``
    turn what the solver left (its log, its return value) into a :class:`Result`.

:meth:`Engine.run` strings them together under the folder's lock, claiming the folder between the
check and ``prepare``. The folder contract (identity, status, one ``run.json`` schema, attempts)
is :class:`~liggghts_drum.runfolder.RunFolder`'s, so every engine writes the same record and ends
the same way: ``ok`` or ``stopped`` is returned, ``interrupted`` raised as
:class:`~liggghts_drum.errors.RunInterrupted` (exit 3, resumable), ``failed`` as
:class:`~liggghts_drum.errors.RunFailure` (exit 1). How a binary is started (its path, MPI ranks)
is an engine's *profile*, kept apart from it (LIGGGHTS:
:class:`liggghts_drum.liggghts.launcher.Launcher`).

Engines are found by name (:func:`engine_for`, :func:`get`, :func:`names`): no caller switches on
``scene.engine.name``.

The requeue signal (:data:`REQUEUE_SIGNAL`, SIGUSR1, SLURM's warning that the job's time is up)
is a planned stop wherever it arrives. During a solver run the launcher forwards it (LIGGGHTS writes
a restart); outside one, :func:`requeue_stops` (installed by ``run`` and ``sweep --point``, the
one home of the handler) raises :class:`~liggghts_drum.errors.RequeueStop`, and :meth:`Engine.run`
holds it from its start until the attempt is recorded, so a signal that comes before the solver
starts ends the attempt ``stopped`` (exit 3, resumable) rather than killing the process unrecorded.
"""

from __future__ import annotations

import contextlib
import importlib
import signal
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .deck import initial as initial_mod
from .deck.initial import InitialState
from .errors import RequeueStop, RunFailure, RunInterrupted, RunStopped, os_error_text
from .guards import accuracy_warnings
from .runfolder import DUMPS_DIR, RESTART_DIR, RunFolder, outcome_status, this_command, where_stopped
from .scene import Scene, derive

#: Engine name -> (module, class); imported on first use, so ``import liggghts_drum`` stays light.
_REGISTRY = {
    "liggghts": ("liggghts_drum.liggghts.runner", "LiggghtsEngine"),
    "numpy": ("liggghts_drum.engine.runner", "NumpyEngine"),
}

#: The signal a SLURM job gets ahead of its time limit (``--signal=B:USR1@S``): a planned stop.
REQUEUE_SIGNAL = signal.SIGUSR1
#: Why an attempt the requeue signal stopped outside the solver ended (check ``requeue``).
REQUEUE_REASON = "stopped by SIGUSR1, the job's time limit is near (it resumes from its newest restart when run again)"


class _Hold:
    """The requeue handler's state: held while > 0 (:func:`_requeue_held`), a signal that came meanwhile."""

    depth = 0
    pending = False


def _on_requeue(signum, frame) -> None:
    if _Hold.depth:
        _Hold.pending = True  # raised when the hold is released, once the attempt is recorded
        return
    raise RequeueStop(signal.Signals(signum).name)


@contextlib.contextmanager
def requeue_stops() -> Iterator[None]:
    """While inside: the requeue signal (SIGUSR1) stops this process as planned, wherever it comes.

    Outside a solver run it raises :class:`~liggghts_drum.errors.RequeueStop` (inside one the
    launcher forwards it to the solver); :meth:`Engine.run` holds it from its start until the
    attempt is recorded and then records the attempt ``stopped``. Without this handler SIGUSR1
    kills the process (its default action) and nothing is recorded. A no-op off the main thread.

    Examples
    --------
    >>> import os
    >>> with requeue_stops():
    ...     try:
    ...         os.kill(os.getpid(), REQUEUE_SIGNAL)
    ...     except KeyboardInterrupt as exc:
    ...         print(type(exc).__name__, exc.args[0])
    RequeueStop SIGUSR1
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(REQUEUE_SIGNAL, _on_requeue)
    try:
        yield
    finally:
        signal.signal(REQUEUE_SIGNAL, old)


@contextlib.contextmanager
def _requeue_held() -> Iterator[Callable[[], None]]:
    """Hold the requeue signal (:func:`requeue_stops`) until the returned ``release()`` is called.

    ``release()`` raises :class:`~liggghts_drum.errors.RequeueStop` if the signal came while held;
    leaving the block releases it too (raising only when no other exception is on its way).
    """
    _Hold.depth += 1
    held = True

    def release() -> None:
        nonlocal held
        if held:
            held = False
            _Hold.depth -= 1
            if _Hold.pending and not _Hold.depth:
                _Hold.pending = False
                raise RequeueStop(REQUEUE_SIGNAL.name)

    try:
        yield release
    except BaseException:
        if held:
            held = False
            _Hold.depth -= 1
        raise
    release()


@dataclass
class Job:
    """What :meth:`Engine.prepare` set up for one attempt.

    Attributes
    ----------
    command : list of str
        The command as ``run.json`` records it.
    np : int
        Processes (MPI ranks) the attempt uses.
    start_step : int
        The step it starts from (0, or the resume point).
    end_step : int or None
        Testing aid: stop at this step (status ``stopped``).
    log : str or None
        The log file it writes, relative to the folder.
    version : str or None
        The solver's version string (``run.json``'s ``liggghts_version``).
    private : dict
        Whatever else the engine's ``execute`` and ``read`` need.
    """

    command: list[str]
    np: int = 1
    start_step: int = 0
    end_step: int | None = None
    log: str | None = None
    version: str | None = None
    private: dict = field(default_factory=dict)


@dataclass
class Result:
    """The verdict :meth:`Engine.read` gives: status, where the run got to, what it cost, why.

    ``status`` is ``ok``, ``stopped``, ``failed`` or ``interrupted``; ``findings`` are dicts
    ``{check, reason, line}``; ``fields`` are engine-specific additions to ``run.json``.
    """

    status: str
    last_step: int
    wall_s: float = 0.0
    cpu_s: float = 0.0
    particle_steps: int = 0
    reason: str = ""
    findings: list = field(default_factory=list)
    log_tail: str = ""
    fields: dict = field(default_factory=dict)


class Engine:
    """Base class of the engines: subclasses implement the three steps and describe themselves."""

    #: The ``engine.name`` a scene selects this engine by.
    name = "engine"

    # ---- what the engine is ------------------------------------------------------------------------
    def integrator(self, scene: Scene) -> str:
        """The time integrator a run of ``scene`` uses (``verlet`` | ``ab3``), for the accuracy limits."""
        raise NotImplementedError

    def ranks(self, scene: Scene) -> int:
        """Cores a run of ``scene`` occupies (a sweep plans its jobs with it)."""
        return 1

    def parallel(self, scene: Scene) -> bool:
        """True when ``scene`` may run on more than one MPI rank."""
        return False

    def check(self, scene: Scene, folder: RunFolder | None = None) -> InitialState | None:
        """Refuse, before the folder is claimed, a scene this engine cannot run or set up (InputError).

        This engine's limits (:meth:`limits`), then the set-up check (:meth:`set_up`) for a new
        folder (:meth:`~liggghts_drum.runfolder.RunFolder.new`; none given: a new one). A folder
        that holds the scene already is not set up again: a resume starts from its restart files.

        Returns
        -------
        InitialState or None
            The initial state the set-up check generated, which the new folder's inputs start from
            (:meth:`prepare`'s ``initial``); None when the folder is not new.
        """
        self.limits(scene)
        return self.set_up(scene) if folder is None or folder.new() else None

    def limits(self, scene: Scene) -> None:
        """Refuse a scene outside what this engine can run (InputError); none by default."""

    def set_up(self, scene: Scene) -> InitialState:
        """The set-up check: generate the scene's initial state (both engines start from it).

        Raises
        ------
        InputError
            The scene cannot be set up (``particles.count``: more bodies than the drum holds).
        """
        return initial_mod.generate(scene, derive(scene))

    def claim(self, scene: Scene, folder: RunFolder) -> InitialState | None:
        """Make ``scene`` the folder's identity outside a run, a new folder once it is set up.

        For what writes into a folder before it runs (the deck's inputs, a sweep's points, a model
        selection's evidence): the set-up check (:meth:`set_up`) for a new folder, then
        :meth:`~liggghts_drum.runfolder.RunFolder.claim`. Returns the initial state the check
        generated (None: the folder held the scene already).
        """
        initial = self.set_up(scene) if folder.new() else None
        folder.claim(scene)
        return initial

    def warnings(self, scene: Scene) -> list[str]:
        """Where ``scene`` lies outside what the evidence shows right (:mod:`liggghts_drum.guards`)."""
        return accuracy_warnings(scene, self.integrator(scene))

    # ---- the three steps -----------------------------------------------------------------------
    def prepare(
        self,
        scene: Scene,
        folder: RunFolder,
        *,
        initial: InitialState | None = None,
        stop_at_step: int | None = None,
    ) -> Job:
        """Write the inputs into the claimed ``folder`` (its lock held) and find the resume point.

        ``initial``: the new folder's initial state, from :meth:`check` (None: generated when the
        run starts from step 0, not at all when it resumes).
        """
        raise NotImplementedError

    def execute(self, scene: Scene, folder: RunFolder, job: Job, *, timeout_s: float | None, progress: bool) -> Any:
        raise NotImplementedError

    def read(self, scene: Scene, folder: RunFolder, job: Job, executed: Any) -> Result:
        raise NotImplementedError

    # ---- the template --------------------------------------------------------------------------
    def run(
        self,
        scene: Scene,
        run_dir: str | Path | RunFolder,
        *,
        timeout_s: float | None = None,
        progress: bool = True,
        stop_at_step: int | None = None,
    ) -> dict:
        """Run ``scene`` in ``run_dir`` and return its ``run.json`` record.

        A finished folder is returned as it is; one with a resume point resumes from it. The
        folder's lock is held throughout.

        Parameters
        ----------
        scene : Scene
        run_dir : path or RunFolder
            A new or empty folder, or one holding this scene; the caller's RunFolder when it holds
            the lock already (one RunFolder per path along a run).
        timeout_s : float, optional
            Stop after this many seconds; the run is ``stopped`` and resumes when run again.
        progress : bool
            Show a progress display on stderr.
        stop_at_step : int, optional
            Testing aid: end the run at this step, as an interruption would (status ``stopped``).

        Raises
        ------
        InputError, SetupError
            Before launch (:class:`~liggghts_drum.runfolder.FolderBusy` when another process runs it).
        RunStopped
            Stopped by its time limit or the requeue signal (SIGUSR1, also before the solver starts
            when :func:`requeue_stops` is installed); recorded ``stopped``.
        RunInterrupted
            Stopped by another signal; recorded ``interrupted``.
        RunFailure
            Launched and failed; recorded ``failed``.
        """
        folder = RunFolder.of(run_dir)
        with _requeue_held() as release, folder.lock():
            initial = self.check(scene, folder)  # before the claim: a rejected scene leaves no identity
            record = folder.claim(scene)
            if folder.finished():
                return record
            job = self.prepare(scene, folder, initial=initial, stop_at_step=stop_at_step)
            attempt = folder.begin(
                scene,
                engine=self.name,
                np=job.np,
                command=job.command,
                resumed_from_step=job.start_step,
                log=job.log,
                liggghts_version=job.version,
                warnings=self.warnings(scene),
            )
            record = attempt.record
            result, ended = None, False
            try:
                release()  # a requeue signal held since the start stops the attempt here, recorded
                result = self.read(
                    scene, folder, job, self.execute(scene, folder, job, timeout_s=timeout_s, progress=progress)
                )
                if result.status in ("ok", "failed"):  # LIGGGHTS on a full disk: "ok", or a log cut short
                    lost_output(folder, record, empty_files=result.status == "ok")
            except OSError as exc:  # the file system under the run (disk full, gone read-only): resumable
                if exc.filename is None:  # a write to an open file names none: the run folder is where
                    exc.filename = str(folder.path)
                cost = {} if result is None else {k: getattr(result, k) for k in ("wall_s", "cpu_s", "particle_steps")}
                exc.run_dir = folder.path  # the command line's handler: exit 1, the folder named
                ended = True
                try:
                    attempt.end("interrupted", reason=f"{os_error_text(exc)} (free the cause and run again)", **cost)
                except OSError as again:  # not even in place: it says running, and unlocked reads interrupted
                    again.run_dir = folder.path
                    raise again from exc
                raise
            except RequeueStop:  # before the solver started or after it ended: a planned stop
                findings = [{"check": "requeue", "reason": REQUEUE_REASON, "line": ""}]
                record = attempt.end("stopped", reason=REQUEUE_REASON, findings=findings, last_step=job.start_step)
                ended = True
                raise RunStopped(
                    REQUEUE_REASON, folder.path, job.command, resume=this_command(), where=where_stopped(record)
                ) from None
            finally:
                if result is None and not ended:  # execute or read raised: the solver is stopped, the attempt is over
                    attempt.end("interrupted", reason="the runner stopped before the solver ended")
            status = outcome_status(result.status, result.findings)  # a planned stop: stopped
            try:
                record = attempt.end(
                    status,
                    reason=result.reason,
                    findings=result.findings,
                    last_step=result.last_step,
                    wall_s=result.wall_s,
                    cpu_s=result.cpu_s,
                    particle_steps=result.particle_steps,
                    **result.fields,
                )
            except (
                OSError
            ) as exc:  # not even in place (RunFolder.write): it says running, and unlocked reads interrupted
                exc.run_dir = folder.path
                raise
            if status != result.status:
                raise RunStopped(
                    result.reason, folder.path, job.command, resume=this_command(), where=where_stopped(record)
                )
            if result.status == "interrupted":
                raise RunInterrupted(result.reason, folder.path, job.command, resume=this_command())
            if result.status == "failed":
                raise RunFailure(result.reason, folder.path, job.command, result.log_tail)
            rate = record["particle_steps"] / record["wall_s"] / job.np if record["wall_s"] > 0 else None
            return folder.update(record, particle_steps_per_s_per_rank=rate)


#: Output directories of a run folder whose files an attempt writes (both engines).
_OUTPUT_DIRS = (DUMPS_DIR, RESTART_DIR)


def lost_output(folder: RunFolder, record: dict, *, empty_files: bool = True) -> None:
    """Raise ``OSError(ENOSPC)`` when the attempt ``record`` opened lost output to a full disk.

    LIGGGHTS does not check its writes: on a full file system it goes on and leaves empty dump
    and restart files, and ends as if all were well (or fails for a log cut short). So an
    attempt is judged by what it left: no free space left on the run folder's file system, or
    (``empty_files``, for an attempt that says it ended well) an empty dump or restart file
    written since the attempt started, means its output is incomplete. The attempt is then
    recorded ``interrupted`` (:meth:`Engine.run`): it resumes from the newest complete restart
    (the runner's rule) once there is room.
    """
    import errno
    import os
    from datetime import datetime

    since = datetime.fromisoformat(record["attempts"][-1]["started"]).timestamp() - 1.0
    empty = [
        p
        for d in (_OUTPUT_DIRS if empty_files else ())
        if (folder.path / d).is_dir()
        for p in (folder.path / d).iterdir()
        if p.is_file() and p.stat().st_size == 0 and p.stat().st_mtime >= since
    ]
    st = os.statvfs(folder.path)
    free = st.f_bfree if os.geteuid() == 0 else st.f_bavail  # root writes into the reserved blocks too
    if empty or free == 0:
        why = f"{len(empty)} empty output file(s), e.g. {empty[0].name}" if empty else "no space left"
        raise OSError(
            errno.ENOSPC, f"{os.strerror(errno.ENOSPC)} ({why}; output of this attempt lost)", str(folder.path)
        )


def names() -> tuple[str, ...]:
    """The engine names a scene may select."""
    return tuple(_REGISTRY)


def get(name: str, **profile) -> Engine:
    """The engine called ``name``; ``profile`` (e.g. ``launcher=``) goes to its constructor."""
    module, cls = _REGISTRY[name]
    return getattr(importlib.import_module(module), cls)(**profile)


def engine_for(scene: Scene, **profile) -> Engine:
    """The engine ``scene.engine.name`` selects."""
    return get(scene.engine.name, **profile)
