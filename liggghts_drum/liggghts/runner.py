"""Run a scene on the Debian LIGGGHTS binary in a run folder, with progress, checks and resume.

The run folder holds everything (see docs/architecture.md). ``scene.toml`` is written first and
names the folder's identity: a folder holding a different scene is never overwritten. A folder
whose ``run.json`` says ``ok`` is done; one with restart files resumes from the newest of them,
and dumps the killed run wrote past that point are moved aside, never overwritten.
"""

from __future__ import annotations

import getpass
import platform
import re
import resource
import shutil
import time
from datetime import datetime, timezone
from pathlib import Path

from .. import __version__
from ..deck.render import DECK, Resume, render
from ..errors import InputError, RunFailure
from ..io import read_json, write_json
from ..progress import Progress
from ..scene import Scene, derive, load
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
    """Refuse a folder that holds another scene; return its ``run.json`` if it holds this one."""
    saved = run_dir / "scene.toml"
    if saved.exists():
        try:
            other = load(saved)
        except InputError:
            other = None
        if other is None or other.digest() != scene.digest():
            name = other.name if other else "unreadable"
            raise InputError("-o", str(run_dir), f"an empty folder or one holding this same scene; it holds scene "
                             f"'{name}' with other parameters (choose another folder)")
        return read_json(run_dir / "run.json")
    if run_dir.exists() and any(p.name not in (".", "..") for p in run_dir.iterdir()):
        raise InputError("-o", str(run_dir), "an empty or new folder (this one has files but no scene.toml)")
    return None


class _LogWatcher:
    """Reads the growing log's tail to drive the progress display."""

    def __init__(self, path: Path, progress: Progress):
        self.path, self.progress = path, progress

    def __call__(self) -> None:
        try:
            with open(self.path, "rb") as fh:
                fh.seek(0, 2)
                size = fh.tell()
                fh.seek(max(0, size - 8192))
                text = fh.read().decode(errors="replace")
        except OSError:
            return
        step = None
        for ln in text.splitlines():
            parts = ln.split()
            if len(parts) >= 2 and parts[0].isdigit() and parts[1].isdigit():
                step = int(parts[0])
        if step is not None:
            self.progress.update(step)


def run_liggghts(scene: Scene, run_dir: str | Path, *, np: int | None = None, launcher: Launcher | None = None,
                 timeout_s: float | None = None, progress: bool = True, stop_at_step: int | None = None) -> dict:
    """Run ``scene`` with LIGGGHTS in ``run_dir`` and return its ``run.json`` record.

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
        Before launch.
    RunFailure
        The run was launched and failed; carries the folder, command and log tail.
    """
    run_dir = Path(run_dir).resolve()
    np = np or scene.engine.np
    if scene.particles.shape == "clump" and np != 1:
        raise InputError("engine.np", np, "1 for clump scenes (LIGGGHTS-PUBLIC's multisphere runs on one rank only)")
    record = check_run_folder(scene, run_dir)
    if record and record.get("status") == "ok":
        return record
    launcher = launcher or Launcher(np=np)
    d = derive(scene)
    resume = None
    latest = latest_restart(run_dir) if run_dir.exists() else None
    if latest:
        path, step = latest
        resume = Resume(str(path.relative_to(run_dir)), step)
        _set_aside_dumps(run_dir, step)
    paths = render(scene, run_dir, resume, end_step=stop_at_step)
    log_name = "log.liggghts" if resume is None else f"log.resume.{resume.step}.liggghts"
    cmd = launcher.command(paths["deck"].name, log_name)
    n_spheres = sphere_count(scene)
    previous = record or {}
    record = {
        "status": "running",
        "engine": "liggghts",
        "scene": scene.to_dict(),
        "scene_digest": scene.digest(),
        "derived": d.to_dict(),
        "liggghts_version": version(launcher.binary),
        "liggghts_drum_version": __version__,
        "command": cmd,
        "np": np,
        "host": platform.node(),
        "user": getpass.getuser(),
        "started": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "attempts": previous.get("attempts", []) + [{"resumed_from_step": resume.step if resume else 0,
                                                    "log": log_name}],
        "wall_s": previous.get("wall_s", 0.0),
        "cpu_s": previous.get("cpu_s", 0.0),
        "particle_steps": previous.get("particle_steps", 0),
    }
    write_json(run_dir / "run.json", record)
    start_step = resume.step if resume else 0
    bar = Progress(d.total_steps, label=scene.name, start=start_step, per_step=n_spheres, enabled=progress)
    watcher = _LogWatcher(run_dir / log_name, bar)
    usage0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    try:
        code, timed_out = launcher.launch(cmd, run_dir, run_dir / "stdout.txt", timeout_s=timeout_s, poll=watcher)
    finally:
        bar.close()
        usage1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        record["wall_s"] += time.monotonic() - t0
        record["cpu_s"] += (usage1.ru_utime - usage0.ru_utime) + (usage1.ru_stime - usage0.ru_stime)
    _adopt_forced_restart(run_dir)
    log_path = run_dir / log_name
    log = log_path.read_text(errors="replace") if log_path.exists() else ""
    end_step = checks.last_step(log) or start_step
    record["particle_steps"] += n_spheres * max(0, end_step - start_step)
    record["last_step"] = end_step
    ctx = checks.LogContext(expected_grains=n_spheres, expected_steps=stop_at_step or d.total_steps,
                            exit_code=code, timed_out=timed_out)
    findings = checks.run_checks(log, ctx)
    record["finished"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
    if findings:
        record["status"] = "interrupted" if timed_out else "failed"
        record["reason"] = findings[0].reason
        record["findings"] = [f.__dict__ for f in findings]
        write_json(run_dir / "run.json", record)
        raise RunFailure(findings[0].reason, run_dir, cmd, checks.tail(log or _stdout_tail(run_dir)))
    record["status"] = "ok" if stop_at_step is None else "stopped"
    record["particle_steps_per_s_per_rank"] = (record["particle_steps"] / record["wall_s"] / np
                                               if record["wall_s"] > 0 else None)
    write_json(run_dir / "run.json", record)
    return record


def _stdout_tail(run_dir: Path) -> str:
    p = run_dir / "stdout.txt"
    return checks.tail(p.read_text(errors="replace")) if p.exists() else ""
