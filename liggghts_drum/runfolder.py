"""The run folder contract, in one place (in the spirit of signac's Job).

Every module that runs, renders, adopts or judges a run folder goes through :class:`RunFolder`:

identity
    ``scene.toml`` (:data:`~liggghts_drum.scene.SCENE_FILE`) is written first, by a real TOML writer,
    and read back and compared before it is trusted (:func:`liggghts_drum.scene.write_identity`).
    A folder holding another scene, or files but no scene, is refused; a scene that cannot run
    (e.g. more particles than fit) is refused *before* anything is written: the engine's set-up
    check (:meth:`liggghts_drum.engines.Engine.check`) runs before a new folder is claimed.
lock
    ``.lock`` carries an ``fcntl.flock`` held by whoever runs the folder (``run``, a sweep point, a
    tradeoff variant, ``render`` into a folder) and names its holder (pid, command). The
    lock is re-entrant on its :class:`RunFolder`, and one RunFolder stands for a path along a run:
    it is passed down (:meth:`RunFolder.of`), so a sweep point that holds it calls the workflow
    and the engine with it, and each takes it again. Another process (or another RunFolder of the
    path) is refused at once (:class:`FolderBusy`, exit 2), or waits when asked to
    (the sweep's point runner).
done rule
    *finished*: ``run.json`` says ``ok``; *done*: finished and ``analysis/summary.json`` reads (a
    truncated or corrupt one is named in a warning and the run is analysed again,
    :func:`liggghts_drum.io.read_json`).
status
    ``pending`` (no record) → ``running`` → ``ok`` | ``failed`` | ``interrupted`` | ``stopped``;
    ``failed``, ``interrupted`` and ``stopped`` go back to ``running`` when run again; ``ok`` is
    final. ``stopped`` is a planned stop (:func:`outcome_status`): the run's ``--timeout-s``, the
    SLURM requeue signal (SIGUSR1, :data:`PLANNED_STOPS`) or ``stop_at_step`` (a testing aid);
    ``interrupted`` an unplanned one (SIGTERM, SIGINT, SIGHUP, the runner died). Both resume from
    the restart files; a sweep counts both as resumable, never as failed. A record that says
    ``running`` while nobody holds the lock is read as ``interrupted`` (its runner died).
record
    ``run.json`` (:data:`RUN_JSON`) has one schema for both engines (:meth:`RunFolder.begin`, which
    opens an :class:`Attempt`: the record while one attempt runs, tallied and ended through it):
    ``status, engine, scene, scene_digest, derived, liggghts_version, liggghts_drum_version, command,
    np, host, user, started, finished, attempts, wall_s, cpu_s, particle_steps, last_step,
    total_steps, warnings, particle_steps_per_s_per_rank`` (``warnings``: where the scene lies
    outside what the evidence shows right, :mod:`liggghts_drum.guards`; empty when it does not) and,
    when not ok, ``reason`` and ``findings``; every attempt (one per launch) has ``started,
    finished, host, pid, resumed_from_step, log, outcome, reason, wall_s, cpu_s, particle_steps,
    last_step``.
    The totals are summed over the attempts. Both engines write it through
    :meth:`liggghts_drum.engines.Engine.run`.
cost tally
    While an attempt runs, its runner writes the cost so far into it every :data:`TALLY_EVERY_S`
    (:meth:`Attempt.tally`): ``wall_s``, ``cpu_s`` (of the solver's process tree), ``particle_steps``,
    ``last_step``, with ``cost_so_far: true`` and ``updated`` (when it was written) marking it a
    running tally; the totals include it. When the attempt ends, its measured cost replaces the
    tally and both marks go. An attempt that never ended (its runner was killed, the machine
    died) keeps its last tally, which counts in the totals when the folder is run again: a killed
    attempt's cost is its last tally, an under-count by at most :data:`TALLY_EVERY_S` (of wall
    time, and that times the ranks of CPU time) plus the seconds an orphaned LIGGGHTS takes to write
    its restart and stop. ``particle_steps`` counts the steps computed, so
    the steps a killed attempt made past the restart its successor resumes from count twice (they
    were computed twice).
"""

from __future__ import annotations

import contextlib
import fcntl
import getpass
import json
import logging
import os
import platform
import shlex
import sys
import time
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path

from .errors import InputError
from .io import read_json, write_json

# The run folder's subfolders, spelled by the layout (re-exported: :class:`RunFolder` names them).
from .layout import ANALYSIS_DIR, DUMPS_DIR, PARAVIEW_DIR, RESTART_DIR
from .scene import SCENE_FILE, Scene, derive, load, write_identity

log = logging.getLogger(__name__)

RUN_JSON = "run.json"
LOCK_FILE = ".lock"
#: The analysis's summary, whose reading makes a finished run done (its other files:
#: :mod:`liggghts_drum.analysis.io`, which reads and writes this one too).
SUMMARY_JSON = "summary.json"
SUMMARY = Path(ANALYSIS_DIR) / SUMMARY_JSON

#: Status → the statuses it may go to.
TRANSITIONS = {
    "pending": ("running",),
    "running": ("ok", "failed", "interrupted", "stopped"),
    "failed": ("running",),
    "interrupted": ("running",),
    "stopped": ("running",),
    "ok": (),
}

#: Seconds between the running tallies of an attempt's cost (:meth:`RunFolder.tally`).
TALLY_EVERY_S = 60.0
#: One line a tally while a run is alive, for logs nobody watches live (a SLURM task's); silent
#: unless :func:`heartbeat` turns it on.
HEARTBEAT = logging.getLogger("liggghts_drum.heartbeat")
HEARTBEAT.setLevel(logging.WARNING)


def heartbeat(on: bool = True) -> None:
    """Log a heartbeat line at every cost tally (``sweep --point`` does: its log is a task's)."""
    HEARTBEAT.setLevel(logging.INFO if on else logging.WARNING)


#: An attempt's cost, summed over the attempts into the record's totals.
COST = ("wall_s", "cpu_s", "particle_steps")

#: The checks whose interruption was planned: a run stopped by them is ``stopped``, not ``interrupted``.
PLANNED_STOPS = ("timeout", "requeue")


def outcome_status(status: str, findings: list) -> str:
    """The status an attempt ends with: an ``interrupted`` whose first finding is planned is ``stopped``.

    ``findings`` are dicts ``{check, reason, line}`` (:class:`liggghts_drum.engines.Result`).
    """
    if status == "interrupted" and findings and findings[0].get("check") in PLANNED_STOPS:
        return "stopped"
    return status


def where_stopped(record: dict) -> str:
    """``stopped at step N of M`` from a ``run.json`` record."""
    return f"stopped at step {int(record.get('last_step', 0))} of {int(record.get('total_steps', 0))}"


def _rewrite_in_place(path: Path, text: str) -> bool:
    """Write ``text`` over the existing file ``path`` (no new file), padded to its size; False when that fails.

    Only a text no longer than the file is written (it needs no new blocks), so a full disk cannot
    leave the file half old and half new. The rest of the file is blanked, not cut (JSON allows
    trailing blanks): the record keeps its blocks, so the next one may be longer than this one (a
    running tally written compact, then the attempt's end with its outcome and reason).
    """
    data = text.encode()
    try:
        size = path.stat().st_size
        if len(data) + 1 > size:
            return False
        with open(path, "r+b") as fh:
            fh.write(data + b" " * (size - len(data) - 1) + b"\n")
            fh.flush()
            os.fsync(fh.fileno())
        return True
    except OSError:
        return False


def now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def this_command() -> str:
    """The command line of this process, as a user would type it again."""
    argv = list(sys.argv)
    if argv and argv[0].endswith("__main__.py") and Path(argv[0]).parent.name == "liggghts_drum":
        return shlex.join(["python", "-m", "liggghts_drum"] + argv[1:])
    return shlex.join(argv) if argv else "?"


@contextlib.contextmanager
def flock(path: Path, *, blocking: bool = True) -> Iterator[bool]:
    """Hold an exclusive ``fcntl.flock`` on ``path``; yields False if non-blocking and busy."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


def is_locked(path: Path) -> bool:
    """True when a process (this one included: another descriptor's flock is refused) holds the flock on ``path``."""
    path = Path(path)
    if not path.exists():
        return False
    with flock(path, blocking=False) as got:
        return not got


class FolderBusy(InputError):
    """Another process holds the folder's lock (exit status 2, one line naming folder and holder)."""

    def __init__(self, folder: Path, holder: str):
        self.folder, self.holder = folder, holder
        super().__init__(
            "run folder",
            str(folder),
            f"a folder no other process is running; {holder} is running "
            "it (wait for it to end, or choose another folder)",
        )


class RunFolder:
    """One run folder: identity, lock, status and ``run.json``.

    Parameters
    ----------
    path : path
        The folder (need not exist yet).
    key : str
        The name an :class:`InputError` uses for the folder (``-o`` on the command line).
    """

    def __init__(self, path: str | Path, key: str = "-o"):
        self.path = Path(path).resolve()
        self.key = key
        self.attempt: Attempt | None = None  # the attempt begin() opened and its end() has not closed
        self._fd: int | None = None  # the lock's descriptor while held
        self._depth = 0  # how many lock() blocks of this object hold it

    def __repr__(self) -> str:
        return f"RunFolder({str(self.path)!r})"

    @classmethod
    def of(cls, folder: str | Path | RunFolder, key: str = "-o") -> RunFolder:
        """``folder`` itself when it is a RunFolder (passed down, with its lock), else a new one of the path."""
        return folder if isinstance(folder, RunFolder) else cls(folder, key)

    @property
    def scene_file(self) -> Path:
        return self.path / SCENE_FILE

    @property
    def record_file(self) -> Path:
        return self.path / RUN_JSON

    @property
    def lock_file(self) -> Path:
        return self.path / LOCK_FILE

    @property
    def summary_file(self) -> Path:
        return self.path / SUMMARY

    @property
    def dumps_dir(self) -> Path:
        """``dumps/``: both engines' dump files."""
        return self.path / DUMPS_DIR

    @property
    def restart_dir(self) -> Path:
        """``restart/``: the restart files a run resumes from."""
        return self.path / RESTART_DIR

    @property
    def analysis_dir(self) -> Path:
        """``analysis/``: what :mod:`liggghts_drum.analysis` writes (file names: :mod:`liggghts_drum.analysis.io`)."""
        return self.path / ANALYSIS_DIR

    @property
    def paraview_dir(self) -> Path:
        """``paraview/``: the run's ParaView series (:mod:`liggghts_drum.paraview`)."""
        return self.path / PARAVIEW_DIR

    # ---- identity -------------------------------------------------------------------------------
    def saved_scene(self) -> Scene | None:
        """The scene ``scene.toml`` holds, None when there is none.

        Raises
        ------
        InputError
            When the file is there but is not a valid scene.
        """
        if not self.scene_file.exists():
            return None
        return load(self.scene_file)

    def holds(self, scene: Scene) -> bool:
        """True when the folder's identity is ``scene`` (an unreadable identity is not)."""
        try:
            saved = self.saved_scene()
        except InputError:
            return False
        return saved is not None and saved.digest() == scene.digest()

    def check(self, scene: Scene) -> dict | None:
        """Refuse a folder that holds another scene (or files but no scene); return its record."""
        if self.scene_file.exists():
            try:
                other = self.saved_scene()
            except InputError:
                other = None
            if other is None or other.digest() != scene.digest():
                name = repr(other.name) if other else "that cannot be read"
                raise InputError(
                    self.key,
                    str(self.path),
                    f"an empty folder or one holding this same scene; it "
                    f"holds scene {name} with other parameters (choose another folder)",
                )
            return self.record()
        if self.path.exists() and any(p.name != LOCK_FILE for p in self.path.iterdir()):
            raise InputError(
                self.key, str(self.path), f"an empty or new folder (this one has files but no {SCENE_FILE})"
            )
        return None

    def new(self) -> bool:
        """True when :meth:`claim` would make a scene the folder's identity: it has no ``scene.toml``
        and no file but the lock (or is not there yet).

        What an engine's set-up check is run for, before the claim
        (:meth:`liggghts_drum.engines.Engine.check`): a folder that is not new holds its scene
        already (a resume, or inputs written again), or is refused by the claim (another scene,
        foreign files) or by the lock (``-o`` names a file).
        """
        try:
            if not self.path.exists():
                return True
            return self.path.is_dir() and all(p.name == LOCK_FILE for p in self.path.iterdir())
        except OSError:  # unreadable: the lock or the claim says why
            return False

    def claim(self, scene: Scene) -> dict | None:
        """Make ``scene`` the folder's identity (checked first); return the folder's record, if any.

        A new folder (:meth:`new`) gets ``scene.toml``; its caller has proved the scene can be set
        up first (the engine's set-up check, :meth:`liggghts_drum.engines.Engine.check`), so a
        rejected scene leaves no identity behind.
        """
        record = self.check(scene)
        if not self.scene_file.exists():
            self.path.mkdir(parents=True, exist_ok=True)
            write_identity(self.path, scene)
        return record

    def make_output_dirs(self) -> None:
        """``dumps/`` and ``restart/``, where a solver writes (the deck names them relative to the folder)."""
        for sub in (self.dumps_dir, self.restart_dir):
            sub.mkdir(exist_ok=True)

    def refuse_finished(self, what: str = "render") -> None:
        """Refuse to write inputs into a folder whose run has finished (its identity stays)."""
        if self.finished():
            raise InputError(
                self.key,
                str(self.path),
                f"a folder without a finished run ({what} would replace "
                "the inputs of the run it holds; choose another folder)",
            )

    # ---- lock -----------------------------------------------------------------------------------
    def holder(self) -> str:
        """Who holds the lock, as the lock file names it (``pid N (command)``)."""
        try:
            text = self.lock_file.read_bytes().decode(errors="replace").strip()
        except OSError:
            text = ""
        pid, _, cmd = text.replace("\r", "\\r").replace("\n", "\\n").partition(" ")
        if not pid.isdigit():
            return "another process"
        return f"pid {pid}" + (f" ({cmd})" if cmd else "")

    def locked(self) -> bool:
        """True when a process (this one included) holds the lock."""
        return self.held_here() or is_locked(self.lock_file)

    def held_here(self) -> bool:
        """This object holds the lock."""
        return self._depth > 0

    @contextlib.contextmanager
    def lock(self, *, wait: bool = False) -> Iterator[RunFolder]:
        """Hold the folder's lock; re-entrant on this object (pass it down: :meth:`of`).

        Raises
        ------
        FolderBusy
            When another process (or another RunFolder of this path) holds it and ``wait`` is False.
        """
        key = self.lock_file
        if self._depth:
            self._depth += 1
            try:
                yield self
            finally:
                self._depth -= 1
            return
        created = not self.path.exists()
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            fd = os.open(key, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:  # -o names a file, or a folder that cannot be written
            raise InputError(self.key, str(self.path), f"a folder that can be written ({exc.strerror})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            os.close(fd)
            raise FolderBusy(self.path, self.holder()) from None
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()} {this_command()}\n".encode(), 0)
            self._fd, self._depth = fd, 1
            yield self
        finally:
            self._fd, self._depth = None, 0
            with contextlib.suppress(OSError):
                if created and [p.name for p in self.path.iterdir()] == [LOCK_FILE]:
                    key.unlink()  # a folder this lock created and nothing was written to
                    self.path.rmdir()
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)

    # ---- record and status ----------------------------------------------------------------------
    def record(self) -> dict | None:
        """``run.json``, or None."""
        return read_json(self.record_file)

    def write(self, record: dict) -> dict:
        """Write ``run.json`` (atomically); on a full disk, in place, so it is never left ``running``.

        The atomic write needs room for a second copy; when the file system has none (or refuses
        the new file), the record is written over the old one, compact, which needs no new blocks
        as long as it is no longer than the indented one was (about 60 %: it is). Only when that
        fails too is the error raised.
        """
        try:
            write_json(self.record_file, record)
        except OSError as exc:
            if not _rewrite_in_place(self.record_file, json.dumps(record, separators=(",", ":"), default=str)):
                raise
            log.warning("%s: written in place, compact (%s)", self.record_file, exc.strerror or exc)
        return record

    def status(self) -> str:
        """``pending`` | ``running`` | ``ok`` | ``failed`` | ``interrupted`` | ``stopped``."""
        st = (self.record() or {}).get("status", "pending")
        if st == "running" and not self.locked():
            return "interrupted"  # its runner died without recording an outcome
        return st

    def finished(self) -> bool:
        """``run.json`` says ok."""
        return (self.record() or {}).get("status") == "ok"

    def done(self) -> bool:
        """Finished and analysed: ``run.json`` says ok and ``analysis/summary.json`` reads."""
        return self.finished() and read_json(self.summary_file) is not None

    def state(self) -> tuple[str, str]:
        """``(state, reason)`` as a sweep sees the folder: done | running | failed | interrupted | pending."""
        if self.locked():
            return "running", ""
        if self.done():
            return "done", ""
        run = self.record()
        if run is not None and run.get("status") == "failed":
            return "failed", run.get("reason", "")
        restart = self.restart_dir
        if run is not None or (restart.is_dir() and any(restart.iterdir())):
            return "interrupted", (run or {}).get("reason", "")
        return "pending", ""

    def begin(
        self,
        scene: Scene,
        *,
        engine: str,
        np: int = 1,
        command: list[str] | None = None,
        resumed_from_step: int = 0,
        log: str | None = None,
        liggghts_version: str | None = None,
        warnings: list[str] | None = None,
    ) -> Attempt:
        """Record a new attempt (status ``running``, the common schema, the totals so far) and open it.

        Returns
        -------
        Attempt
            The open attempt (also :attr:`attempt` until it ends): its record, tallied and ended
            through it.
        """
        from . import __version__

        self._must_hold()
        previous = self.record() or {}
        self._transition(previous.get("status", "pending"), "running", stale_ok=True)
        started = now()
        attempt = {
            "started": started,
            "host": platform.node(),
            "pid": os.getpid(),
            "resumed_from_step": int(resumed_from_step),
            "log": log,
        }
        d = derive(scene)
        record = {
            "status": "running",
            "engine": engine,
            "scene": scene.to_dict(),
            "scene_digest": scene.digest(),
            "derived": d.to_dict(),
            "liggghts_version": liggghts_version,
            "liggghts_drum_version": __version__,
            "command": list(command or []),
            "np": int(np),
            "host": platform.node(),
            "user": getpass.getuser(),
            "started": started,
            "attempts": previous.get("attempts", []) + [attempt],
            "wall_s": float(previous.get("wall_s", 0.0)),
            "cpu_s": float(previous.get("cpu_s", 0.0)),
            "particle_steps": int(previous.get("particle_steps", 0)),
            "last_step": int(resumed_from_step),
            "total_steps": d.total_steps,
            "warnings": list(warnings or []),
        }
        if "model_selection" in previous:
            record["model_selection"] = previous["model_selection"]
        self.write(record)
        self.attempt = Attempt(self, record)
        return self.attempt

    def update(self, record: dict, **fields) -> dict:
        """Add fields to the record without changing its status (analysis, model selection)."""
        record.update(fields)
        return self.write(record)

    def _must_hold(self) -> None:
        if not self.held_here():
            raise RuntimeError(f"{self} is written without its lock")

    @staticmethod
    def _transition(old: str, new: str, *, stale_ok: bool = False) -> None:
        _transition(old, new, stale_ok=stale_ok)


def _transition(old: str, new: str, *, stale_ok: bool = False) -> None:
    # A record left "running" by a dead runner (we hold the lock now) starts again.
    if new not in TRANSITIONS.get(old, ()) and not (stale_ok and old == new == "running"):
        raise RuntimeError(f"run status {old!r} cannot become {new!r}")


class Attempt:
    """One attempt at a run folder, from :meth:`RunFolder.begin` to :meth:`end`: its ``run.json`` record.

    The record (:attr:`record`) is this object's; the folder writes it (:meth:`RunFolder.write`,
    under its lock). While the attempt runs, its runner writes the cost so far into it
    (:meth:`tally`, when :meth:`tally_due`); :meth:`end` closes it once.

    Parameters
    ----------
    folder : RunFolder
        The folder the attempt runs in (its lock held).
    record : dict
        ``run.json`` as :meth:`RunFolder.begin` wrote it, the attempt the last of ``attempts``.
    """

    def __init__(self, folder: RunFolder, record: dict):
        self.folder, self.record = folder, record
        self.open = True
        self._tallied_at = time.monotonic()  # of the start or of the last tally due

    def __repr__(self) -> str:
        return f"Attempt({self.folder!r}, {len(self.record['attempts'])}, {'open' if self.open else 'ended'})"

    @property
    def entry(self) -> dict:
        """This attempt's entry in the record's ``attempts``."""
        return self.record["attempts"][-1]

    def tally_due(self) -> bool:
        """Whether :data:`TALLY_EVERY_S` have passed since the start or the last tally due; when
        they have, the clock starts again. The runners ask before measuring a cost to :meth:`tally`."""
        t = time.monotonic()
        if t - self._tallied_at < TALLY_EVERY_S:
            return False
        self._tallied_at = t
        return True

    def tally(self, *, wall_s: float, cpu_s: float, particle_steps: int, last_step: int) -> dict | None:
        """Write the attempt's cost so far into ``run.json`` (the running tally) and the totals.

        Called by the runner while the solver runs, when :meth:`tally_due`; :meth:`end` (in the same
        thread) closes the attempt with the tally in it. A value never goes down (a solver tree that
        is ending may read as less). A failed write is logged, not raised: the run matters more than
        its tally.

        Returns
        -------
        dict or None
            The record, or None when the attempt has ended.
        """
        if not self.open:
            return None
        self.folder._must_hold()
        record, attempt = self.record, self.entry
        for key, value in zip(COST, (float(wall_s), float(cpu_s), int(particle_steps)), strict=True):
            value = max(value, attempt.get(key, 0))
            record[key] += value - attempt.get(key, 0)
            attempt[key] = value
        attempt["last_step"] = record["last_step"] = max(int(last_step), record["last_step"])
        attempt.update(cost_so_far=True, updated=now())
        total = record.get("total_steps") or (record.get("derived") or {}).get("total_steps")
        # a task's log under SLURM (no progress display) says every tally that the run is alive;
        # off unless asked (sweep --point turns it on: heartbeat())
        HEARTBEAT.info(
            "heartbeat: %s step %d%s, %.0f CPU s, %.0f s wall this attempt",
            self.folder.path.name,
            record["last_step"],
            f" of {total} ({100 * record['last_step'] / total:.0f} %)" if total else "",
            attempt["cpu_s"],
            attempt["wall_s"],
        )
        try:
            return self.folder.write(record)
        except OSError as exc:
            log.warning("%s: cost tally not written (%s); the run goes on", self.folder.record_file, exc)
            return record

    def end(
        self,
        status: str,
        *,
        reason: str | None = None,
        findings: list | None = None,
        wall_s: float | None = None,
        cpu_s: float | None = None,
        particle_steps: int | None = None,
        **fields,
    ) -> dict:
        """Close the attempt: add its cost to the totals, set ``status``; returns the record written.

        The cost given replaces the attempt's running tally (:meth:`tally`); a cost not given
        (the runner stopped before the solver ended) is the tally's, or 0 without one.

        Raises
        ------
        RuntimeError
            The attempt has ended already (or ``status`` is not one a running attempt ends with).
        """
        record = self.record
        _transition(record.get("status", "pending"), status)
        attempt = self.entry
        for key, value in zip(COST, (wall_s, cpu_s, particle_steps), strict=True):
            tallied = attempt.get(key, 0)
            value = tallied if value is None else value
            record[key] += value - tallied
            attempt[key] = int(value) if key == "particle_steps" else float(value)
        attempt.pop("cost_so_far", None)
        attempt.pop("updated", None)
        record.update(fields)
        attempt.update(
            finished=now(),
            outcome=status,
            reason=reason or "",
            last_step=int(record.get("last_step", attempt.get("last_step", 0))),
        )
        record["status"] = status
        record["finished"] = attempt["finished"]
        self.open = False
        if self.folder.attempt is self:
            self.folder.attempt = None
        if status == "ok":
            record.pop("reason", None)
            record.pop("findings", None)
        else:
            record["reason"] = reason or status
            record["findings"] = list(findings or [])
        return self.folder.write(record)
