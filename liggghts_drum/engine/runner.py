"""Run a scene with the numpy engine in a run folder: dumps, restart files, resume, blow-up checks.

The folder layout is the LIGGGHTS runner's (docs/architecture.md): ``initial.npz`` (shared with the
deck, so both engines start from the same arrays), ``dumps/dump.<step>.txt`` in LIGGGHTS
``dump custom`` text with ``pad 10`` names as the deck writes them, ``restart/state.<step>.npz``.
:func:`run` is the solver loop; :class:`NumpyEngine` is its side of :mod:`liggghts_drum.engines`,
so the run folder's identity, lock and ``run.json`` are :class:`liggghts_drum.runfolder.RunFolder`'s,
as for LIGGGHTS.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..deck import initial as initial_mod
from ..deck.render import WALL_FORCE_COLUMNS
from ..engines import REQUEUE_REASON, Engine, Job, Result
from ..errors import BlowUp, RequeueStop, RunFailure, SetupError
from ..frames import write_dump
from ..layout import DUMP_EXTENSIONS, DUMPS_DIR, RESTART_DIR, STATE_PATTERN, STATE_STEP, dump_name, state_name
from ..runfolder import RunFolder, this_command
from ..scene import Derived, Scene, derive
from . import state as state_mod
from .simulation import Simulation

DUMP_COLUMNS = ("id", "type", "mol", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz", "radius", "mass")
#: Steps between blow-up checks and between progress calls.
CHECK_EVERY = 100
PROGRESS_EVERY = 200
#: Overlap (fraction of the smaller diameter) treated as a blow-up.
MAX_OVERLAP = 0.20


def dump_path(run_dir: Path, step: int, dump_format: str = "text") -> Path:
    """``dumps/dump.<step>.txt`` (or ``.bin``) with the step padded to 10 digits (LIGGGHTS
    ``dump_modify pad 10``)."""
    return Path(run_dir) / DUMPS_DIR / dump_name(step, DUMP_EXTENSIONS[dump_format])


def restart_path(run_dir: Path, step: int) -> Path:
    return Path(run_dir) / RESTART_DIR / state_name(step)


def restart_step(path: Path) -> int:
    """The step of a ``restart/state.<step>.npz`` file."""
    return int(STATE_STEP.search(Path(path).name).group(1))


def newest_restart(run_dir: Path) -> Path | None:
    """The restart file with the highest step, or None."""
    best = None
    for p in (Path(run_dir) / RESTART_DIR).glob(STATE_PATTERN):
        m = STATE_STEP.search(p.name)
        if m and (best is None or int(m.group(1)) > best[0]):
            best = (int(m.group(1)), p)
    return best[1] if best else None


def build(
    scene: Scene, run_dir: Path | None = None, d: Derived | None = None, initial: initial_mod.InitialState | None = None
) -> Simulation:
    """A :class:`Simulation` of ``scene`` at t = 0, from ``run_dir/initial.npz`` when present.

    Without that file the initial state is ``initial`` (the one the engine's set-up check generated,
    :meth:`~liggghts_drum.engines.Engine.check`) or generated here and, given a ``run_dir``, saved there.
    """
    d = d or derive(scene)
    path = Path(run_dir) / "initial.npz" if run_dir is not None else None
    if path is not None and path.exists():
        init = state_mod.load_initial(path)
        if init.n_bodies != d.n_particles:
            raise SetupError(f"{path} holds {init.n_bodies} bodies, the scene asks for {d.n_particles}")
    else:
        init = initial if initial is not None else initial_mod.generate(scene, d)
        if path is not None:
            state_mod.save_initial(path, init)
    bodies, st = state_mod.from_initial(scene, d, init)
    return Simulation(state_mod.model_from_scene(scene, d), bodies, st)


def write_frame(sim: Simulation, path: Path, dump_format: str = "text", *, wall_forces: bool = False) -> None:
    """One ``dump custom`` frame of the particle spheres (never lifters), written atomically,
    as text or in LIGGGHTS' binary layout (:func:`~liggghts_drum.frames.write_dump`).

    ``wall_forces`` adds the drum wall's force on each sphere under LIGGGHTS' names
    (:data:`~liggghts_drum.deck.render.WALL_FORCE_COLUMNS`, scene ``run.wall_forces``).
    """
    m, b, st = sim.model, sim.bodies, sim.state
    xs, vs, ws, _ = sim.spheres()
    xs = xs.copy()
    sim._wrap_z(xs)  # each sphere inside the periodic box, as LIGGGHTS writes it
    s = sim.n_spheres
    r_box = m.drum_radius + 4.0 * float(b.sphere_radius.max())
    half = 0.5 * m.length
    periodic = m.end_caps == "periodic"
    zb = (
        (-half, half)
        if periodic
        else (-half - 4.0 * float(b.sphere_radius.max()), half + 4.0 * float(b.sphere_radius.max()))
    )
    cols = {
        "id": np.arange(1, s + 1),
        "type": np.ones(s, dtype=np.int64),
        "mol": (b.sphere_body + 1) if b.clump else np.zeros(s, dtype=np.int64),
        "x": xs[:, 0],
        "y": xs[:, 1],
        "z": xs[:, 2],
        "vx": vs[:, 0],
        "vy": vs[:, 1],
        "vz": vs[:, 2],
        "omegax": ws[:, 0],
        "omegay": ws[:, 1],
        "omegaz": ws[:, 2],
        # As LIGGGHTS writes multisphere dumps: the whole body's mass on each of its rows.
        "radius": b.sphere_radius,
        "mass": b.mass[b.sphere_body],
    }
    if wall_forces:
        cols.update(zip(WALL_FORCE_COLUMNS, sim.wall_force().T, strict=True))
    tmp = path.with_name(path.name + ".tmp")
    box, boundary = [(-r_box, r_box), (-r_box, r_box), zb], ("ff", "ff", "pp" if periodic else "ff")
    write_dump(tmp, st.step, cols, box, boundary=boundary, binary=dump_format == "bin")  # bin: + dump.columns
    os.replace(tmp, path)


def check(sim: Simulation, run_dir: Path, ke_limit: float) -> None:
    """Raise :class:`RunFailure` on NaN, escaped particles, deep overlaps or runaway energy."""
    m, st = sim.model, sim.state
    step = st.step
    if not (np.isfinite(st.x).all() and np.isfinite(st.v).all() and np.isfinite(st.angmom).all()):
        raise RunFailure(f"non-finite positions or velocities at step {step}", run_dir)
    xs = sim.spheres()[0]
    rmax = float(sim.bodies.sphere_radius.max())
    r_wall = m.vertex_radius if m.wall == "mesh" else m.drum_radius
    rho = np.hypot(xs[:, 0], xs[:, 1])
    if m.wall != "none" and rho.max() > r_wall + 2 * rmax:
        k = int(rho.argmax())
        raise RunFailure(
            f"sphere {k + 1} left the drum at step {step} (r = {rho[k]:.4g} m > R = {r_wall:.4g} m)", run_dir
        )
    if m.end_caps == "flat" and np.abs(xs[:, 2]).max() > 0.5 * m.length + 2 * rmax:
        raise RunFailure(f"a sphere went through an end cap at step {step}", run_dir)
    if sim.max_overlap_ratio > MAX_OVERLAP:
        raise RunFailure(
            f"overlap of {100 * sim.max_overlap_ratio:.0f} % of a diameter at step {step} "
            f"(limit {100 * MAX_OVERLAP:.0f} %): timestep too large or a blow-up",
            run_dir,
        )
    ke = sim.kinetic_energy()
    if not math.isfinite(ke) or ke > ke_limit:
        raise RunFailure(
            f"kinetic energy {ke:.3g} J above {ke_limit:.3g} J at step {step}: energy is not bounded (blow-up)", run_dir
        )


def run(
    scene: Scene,
    run_dir: Path,
    *,
    progress: Callable[[int, int], None] | None = None,
    stop_after_steps: int | None = None,
    timeout_s: float | None = None,
    dump_format: str = "text",
    initial: initial_mod.InitialState | None = None,
) -> dict:
    """Run ``scene`` in ``run_dir``: settle with the drum at rest, then rotate it.

    Resumes from the newest ``restart/state.*.npz`` if there is one (finished dumps are kept).

    Parameters
    ----------
    scene : Scene
    run_dir : Path
    progress : callable, optional
        ``progress(step, total_steps)``, called every few hundred steps.
    stop_after_steps : int, optional
        Stop once the run reaches this (absolute) step, as the LIGGGHTS runner's ``stop_at_step``:
        a restart file is written there and the status is ``"stopped"``; a later call continues.
    timeout_s : float, optional
        Stop after this many seconds of wall time, with a restart file at the step reached: the
        status is ``"timed_out"`` and a later call continues from there.
    dump_format : {"text", "bin"}
        ``dumps/dump.<step>.txt`` (LIGGGHTS ``dump custom`` text) or ``.bin`` (its binary
        layout, column names in ``dumps/dump.columns``); the analysis reads either.
    initial : InitialState, optional
        The initial state of a new folder, already generated (by the engine's set-up check: :func:`build`).

    Returns
    -------
    dict
        ``particle_steps``, ``cpu_s``, ``wall_s``, ``n_particles``, ``steps`` (this call),
        ``final_step``, ``total_steps``, ``neighbour_builds``, ``status`` ("ok", "stopped" or
        "timed_out").

    Raises
    ------
    RunFailure
        On a detected blow-up (NaN, a particle outside the drum, overlap above 20 % of d, runaway
        kinetic energy).
    """
    run_dir = Path(run_dir)
    for sub in (DUMPS_DIR, RESTART_DIR):
        (run_dir / sub).mkdir(parents=True, exist_ok=True)
    d = derive(scene)
    sim = build(scene, run_dir, d, initial)
    digest = scene.digest()
    rpath = newest_restart(run_dir)
    if rpath is not None:
        with np.load(rpath) as data:
            if str(data["scene_digest"]) != digest:
                raise SetupError(
                    f"{rpath} belongs to another scene (digest {data['scene_digest']}, "
                    f"this scene {digest}); use a fresh run folder"
                )
            sim.restore(data)
    st = sim.state
    total = d.total_steps
    end = total if stop_after_steps is None else max(st.step, min(total, int(stop_after_steps)))
    b = sim.bodies
    mass = float(b.mass.sum())
    g = float(np.linalg.norm(sim.gravity))
    ke_limit = 100.0 * mass * (g * 2 * sim.model.drum_radius + (sim.model.omega * sim.model.drum_radius) ** 2)

    def save_restart():
        state_mod.atomic_savez(restart_path(run_dir, st.step), scene_digest=np.array(digest), **sim.snapshot())

    if dump_format not in DUMP_EXTENSIONS:
        raise SetupError(f"dump_format: {dump_format!r} — one of {', '.join(DUMP_EXTENSIONS)}")

    def dump():
        p = dump_path(run_dir, st.step, dump_format)
        if not p.exists():
            write_frame(sim, p, dump_format, wall_forces=scene.run.wall_forces)

    if st.step % d.dump_every_steps == 0:
        dump()
    start = st.step
    t_wall, t_cpu = time.perf_counter(), time.process_time()
    deadline = None if timeout_s is None else t_wall + timeout_s
    timed_out = False
    while st.step < end:
        if deadline is not None and time.perf_counter() > deadline:
            timed_out = True
            break
        sim.check = (st.step + 1) % CHECK_EVERY == 0
        try:
            sim.integrator.step(sim)
        except BlowUp as exc:  # between two checks the state can leave every bound: a failed run
            raise RunFailure(f"{exc} at step {st.step}: timestep too large or a blow-up", run_dir) from None
        if sim.check:
            check(sim, run_dir, ke_limit)
            sim.check = False
        if st.step % d.dump_every_steps == 0:
            dump()
        if st.step % d.restart_every_steps == 0:
            save_restart()
        if progress is not None and (st.step % PROGRESS_EVERY == 0 or st.step == end):
            progress(st.step, total)
    if st.step < total and st.step > start and st.step % d.restart_every_steps:
        save_restart()
    steps = st.step - start
    return {
        "particle_steps": int(b.n * steps),
        "cpu_s": time.process_time() - t_cpu,
        "wall_s": time.perf_counter() - t_wall,
        "n_particles": int(b.n),
        "steps": int(steps),
        "final_step": int(st.step),
        "total_steps": int(total),
        "neighbour_builds": int(sim.nl.builds),
        "status": "ok" if st.step >= total else "timed_out" if timed_out else "stopped",
    }


#: The reason a numpy run stopped at its time limit records (as LIGGGHTS' ``timeout`` finding).
TIMEOUT_REASON = (
    "the run exceeded its time limit of {timeout_s:g} s and was stopped at step {step} (it resumes "
    "from there when run again)"
)


class NumpyEngine(Engine):
    """The independent numpy DEM, in this process: :func:`run` under :mod:`liggghts_drum.engines`.

    It has no profile (no binary, one process). SIGTERM and SIGHUP stop it as SIGINT does, with
    the run recorded ``interrupted``; the requeue signal under
    :func:`~liggghts_drum.engines.requeue_stops` and its time limit stop it as planned (``stopped``).
    """

    name = "numpy"

    def integrator(self, scene: Scene) -> str:
        return scene.engine.integrator

    def prepare(
        self,
        scene: Scene,
        folder: RunFolder,
        *,
        initial: initial_mod.InitialState | None = None,
        stop_at_step: int | None = None,
    ) -> Job:
        """The resume point (the newest ``restart/state.*.npz``); the inputs are made by :func:`run`
        (from ``initial``, the set-up check's state, in a new folder)."""
        restart = newest_restart(folder.path)
        return Job(
            command=["numpy engine", this_command()],
            np=1,
            start_step=restart_step(restart) if restart else 0,
            end_step=stop_at_step,
            private={"initial": initial},
        )

    def execute(self, scene: Scene, folder: RunFolder, job: Job, *, timeout_s: float | None, progress: bool) -> dict:
        """:func:`run`'s return value; ``status``, ``check`` and ``reason`` say why when it did not end.

        Its cost so far goes into ``run.json`` when the folder says a tally is due
        (the folder's open :class:`~liggghts_drum.runfolder.Attempt`: ``tally_due``, ``tally``),
        checked at the progress calls.
        """
        t_wall, t_cpu = time.perf_counter(), time.process_time()
        shown = _progress_for(scene) if progress else None
        n_bodies = derive(scene).n_particles
        attempt = folder.attempt  # the one Engine.run opened (None: run outside an attempt, no tally)

        def tally(step: int, total: int) -> None:  # a killed process records nothing more: its tally stays
            if shown is not None:
                shown(step, total)
            if attempt is not None and attempt.tally_due():
                attempt.tally(
                    wall_s=time.perf_counter() - t_wall,
                    cpu_s=time.process_time() - t_cpu,
                    particle_steps=n_bodies * max(0, step - job.start_step),
                    last_step=step,
                )

        try:
            with _signals_interrupt():
                info = run(
                    scene,
                    folder.path,
                    stop_after_steps=job.end_step,
                    timeout_s=timeout_s,
                    progress=tally,
                    initial=job.private["initial"],
                )
        except (RunFailure, KeyboardInterrupt) as exc:
            failed, requeue = isinstance(exc, RunFailure), isinstance(exc, RequeueStop)
            why = (
                exc.reason
                if failed
                else REQUEUE_REASON
                if requeue
                else f"stopped by {exc.args[0] if exc.args else 'SIGINT'}"
            )
            return {
                "status": "failed" if failed else "interrupted",
                "check": "blow_up" if failed else "requeue" if requeue else "interrupted",  # requeue: stopped
                "reason": why,
                "wall_s": time.perf_counter() - t_wall,
                "cpu_s": time.process_time() - t_cpu,
            }
        if info["status"] == "timed_out":  # recorded as LIGGGHTS records its timeout: interrupted, resumable
            info.update(
                status="interrupted",
                check="timeout",
                reason=TIMEOUT_REASON.format(timeout_s=timeout_s, step=info["final_step"]),
            )
        return info

    def read(self, scene: Scene, folder: RunFolder, job: Job, executed: dict) -> Result:
        """The record of what :meth:`execute` returned (a signal resumes from the newest restart)."""
        info = dict(executed)
        status, check, reason = info.pop("status"), info.pop("check", ""), info.pop("reason", "")
        cost = {k: info.pop(k, 0) for k in ("wall_s", "cpu_s", "particle_steps")}
        if "final_step" in info:
            step = info.pop("final_step")
        elif status == "interrupted":
            restart = newest_restart(folder.path)
            step = restart_step(restart) if restart else 0
        else:
            step = job.start_step
        findings = [{"check": check, "reason": reason, "line": ""}] if reason else []
        return Result(status, step, reason=reason, findings=findings, fields=info, **cost)


@contextlib.contextmanager
def _signals_interrupt():
    """SIGTERM and SIGHUP raise KeyboardInterrupt (as SIGINT does), so an interruption is recorded."""

    def interrupt(signum, frame):
        raise KeyboardInterrupt(signal.Signals(signum).name)

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, interrupt) for s in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _progress_for(scene: Scene) -> Callable[[int, int], None]:
    from ..progress import Progress

    d = derive(scene)
    bar = Progress(d.total_steps, label=scene.name, per_step=d.n_particles)
    return lambda step, total: bar.update(step)
