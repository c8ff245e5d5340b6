"""Shared pieces of the cross-check: result records, tiny LIGGGHTS decks, numpy-engine set-up.

A *record* is one compared quantity of one case: the LIGGGHTS value, the numpy-engine value, the
closed form (None where there is none), the tolerance, where that tolerance comes from, and the
verdict. Tiny decks are rendered from ``templates/crosscheck_*.j2`` with the drum deck's Jinja
environment (``StrictUndefined``) and contact tables, and run on the real binary.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .. import layout
from ..deck.render import TYPES, _env, _fmt, contact_tables
from ..errors import BlowUp, RunFailure
from ..frames import read_frames
from ..liggghts.checks import tail
from ..liggghts.launcher import Launcher
from ..scene import Scene, derive, from_dict

PASS, FAIL, INFO = "pass", "FAIL", "info"
#: Verdict of a FAIL that is a documented limit of the method (:data:`KNOWN_LIMITS`), not a regression.
KNOWN = "known limit"


@dataclass(frozen=True)
class KnownLimit:
    """A FAIL the cross-check expects: where (case prefix, quantity), how far, why, and the doc section.

    It applies only while the engine values stay within ``worst`` (absolute): a limit that grows is
    a regression again.
    """

    case_prefix: str
    quantity: str
    worst: float
    reason: str
    doc: str

    def covers(self, r: Record) -> bool:
        vals = [v for v in (r.liggghts, r.numpy) if v is not None]
        return (
            r.verdict == FAIL
            and r.case.startswith(self.case_prefix)
            and r.quantity == self.quantity
            and bool(vals)
            and all(math.isfinite(v) and abs(v) <= self.worst for v in vals)
        )


#: The documented known limits, the one list (each explained in docs/crosscheck.md).
KNOWN_LIMITS = (
    KnownLimit(
        "stability e, eta = 0.98, ",
        "rel. error of e at dt/t_col = 0.0333",
        1.0,
        "near critical damping the no-attraction cap ends the contact long before t_col, so the "
        "scene's dt = t_col/30 resolves it with a few steps (measured 0.48 Verlet, 0.81 AB3, against "
        "the first-order bound 0.205); a scene with eta_n above ~0.9 needs a smaller run.dt_fraction",
        "docs/crosscheck.md#known-limits",
    ),
)


def known_limit(r: Record, limits: tuple[KnownLimit, ...] = KNOWN_LIMITS) -> KnownLimit | None:
    """The documented limit that covers the judged record ``r`` (None: not a known limit)."""
    return next((k for k in limits if k.covers(r)), None)


def mark_known(records: list[Record], limits: tuple[KnownLimit, ...] = KNOWN_LIMITS) -> list[Record]:
    """Judged records with each FAIL covered by a known limit re-labelled :data:`KNOWN`, its reason in ``detail``."""
    for r in records:
        k = known_limit(r, limits)
        if k is not None:
            r.verdict = KNOWN
            r.detail = f"known limit ({k.doc}): {k.reason}" + (f"; {r.detail}" if r.detail else "")
    return records


def regressions(records: list[Record]) -> list[Record]:
    """The records that make ``crosscheck`` exit 1: FAILs that no known limit covers.

    pass, info, ``unstable`` (a stability-scan run detected as failed: what the scan is for,
    :mod:`.stability`) and known limits are not.
    """
    return [r for r in records if r.verdict == FAIL]


def exit_status(records: list[Record]) -> int:
    """0 when every record is pass, info, unstable or a documented known limit; 1 on a regression."""
    return 1 if regressions(records) else 0


@dataclass
class Record:
    """One compared quantity. ``verdict`` is computed by :meth:`judge` unless given."""

    level: int
    case: str
    quantity: str
    liggghts: float | None
    numpy: float | None
    closed_form: float | None
    tolerance: float | None
    tolerance_basis: str = ""
    verdict: str = ""
    relative: bool = True
    detail: str = ""
    extra: dict = field(default_factory=dict)

    def judge(self) -> Record:
        """Pass when every engine value is within the tolerance of the reference.

        ``None`` means "not run for this engine"; NaN means the run failed (always a FAIL). The
        reference is the closed form when there is one, else the two engines are compared with
        each other. ``relative`` tolerances scale with the reference's magnitude. A record without
        a tolerance is informational.
        """
        if self.verdict:
            return self
        vals = [v for v in (self.liggghts, self.numpy) if v is not None]
        if any(not math.isfinite(v) for v in vals) or not vals:
            self.verdict = FAIL
        elif self.tolerance is None:
            self.verdict = INFO
        else:
            if self.closed_form is not None:
                ref, diffs = self.closed_form, [abs(v - self.closed_form) for v in vals]
            elif len(vals) == 2:
                ref, diffs = self.numpy, [abs(self.liggghts - self.numpy)]
            else:
                self.verdict = INFO
                return self
            scale = abs(ref) if self.relative else 1.0
            self.verdict = PASS if max(diffs) <= self.tolerance * scale else FAIL
        return self

    def to_dict(self) -> dict:
        """Plain JSON: a failed engine's value (NaN) becomes null and is named in ``failed``."""
        out = asdict(self)
        out["failed"] = [k for k in ("liggghts", "numpy") if isinstance(out[k], float) and not math.isfinite(out[k])]
        for k in ("liggghts", "numpy", "closed_form", "tolerance"):
            if isinstance(out[k], float) and not math.isfinite(out[k]):
                out[k] = None
        out["extra"] = _finite(out["extra"])
        return out


def _finite(obj):
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


# --- scenes for the small cases ---------------------------------------------------------------------


def case_scene(
    name: str,
    *,
    diameter_m: float = 0.004,
    density: float = 2500.0,
    kn_npm: float = 2000.0,
    kt_npm: float = 1000.0,
    eta_n: float = 0.22,
    eta_t: float = 0.20,
    mu_p: float = 0.7,
    mu_wall: float | None = None,
    dt_fraction: float = 1.0 / 30.0,
    drum_diameter_m: float = 0.06,
    rpm: float = 10.0,
    gravity_mps2: float = 9.81,
    shape: str = "sphere",
) -> Scene:
    """A monodisperse scene whose derived pair values (k, gamma, t_col, dt) define a small case.

    ``kn_npm``/``kt_npm`` are the paper's per-particle stiffnesses (pair value = half).
    """
    return from_dict(
        {
            "name": name,
            "drum": {
                "diameter_m": drum_diameter_m,
                "length_m": 0.02,
                "rpm": rpm,
                "wall": "primitive",
                **({} if mu_wall is None else {"mu_wall": mu_wall}),
            },
            "particles": {
                "count": 1,
                "diameter_m": diameter_m,
                "d_min_ratio": 1.0,
                "d_max_ratio": 1.0,
                "density_kgpm3": density,
                "shape": shape,
            },
            "contact": {"kn_npm": kn_npm, "kt_npm": kt_npm, "eta_n": eta_n, "eta_t": eta_t, "mu_p": mu_p},
            "run": {
                "dt_fraction": dt_fraction,
                "gravity_mps2": gravity_mps2,
                "settle_s": 0.0,
                "revolutions": 0.01,
                "dump_interval_s": 1.0,
            },
        }
    )


# --- tiny LIGGGHTS decks ----------------------------------------------------------------------------


def write_sphere_data(path: Path, diameters, density: float, x, v, w=None, box: float = 0.1) -> Path:
    """``read_data`` file of single spheres at full precision (``%.17g``), with velocities."""
    x, v = np.atleast_2d(x), np.atleast_2d(v)
    w = np.zeros_like(v) if w is None else np.atleast_2d(w)
    lines = [
        "LIGGGHTS data file (liggghts_drum crosscheck)",
        "",
        f"{len(x)} atoms",
        f"{len(TYPES)} atom types",
        "",
        f"{-box!r} {box!r} xlo xhi",
        f"{-box!r} {box!r} ylo yhi",
        f"{-box!r} {box!r} zlo zhi",
        "",
        "Atoms",
        "",
    ]
    for i, (dia, p) in enumerate(zip(diameters, x)):
        lines.append(f"{i + 1} {TYPES['grain']} {dia:.17g} {density:.17g} {p[0]:.17g} {p[1]:.17g} {p[2]:.17g}")
    lines += ["", "Velocities", ""]
    for i, (vi, wi) in enumerate(zip(v, w)):
        lines.append(f"{i + 1} " + " ".join(f"{c:.17g}" for c in (*vi, *wi)))
    path.write_text("\n".join(lines) + "\n")
    return path


def deck_context(scene: Scene, **extra) -> dict:
    """Values every cross-check template needs (contact tables from the drum deck's helper)."""
    d = derive(scene)
    return {
        "fmt": _fmt,
        "n_types": len(TYPES),
        "types": TYPES,
        "tables": contact_tables(scene, d),
        "dt": d.dt_s,
        "skin": 0.5 * d.d_p_m,
        **extra,
    }


def run_tiny(run_dir: Path, template: str, context: dict, *, timeout_s: float = 120.0) -> dict:
    """Render ``template`` into ``run_dir/in.crosscheck``, run LIGGGHTS there, read its dump.

    Returns ``{"frames": [...], "wall_s": ..., "log": ...}``. Raises :class:`RunFailure` on a
    non-zero exit, an ``ERROR`` line, a missing ``LD_DONE`` or no dump.
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    ctx = {"dump_file": "dump.txt", "data_file": "data.txt", "thermo_every": 1000, **context}
    (run_dir / "in.crosscheck").write_text(_env().get_template(template).render(**ctx))
    out = launch_deck(run_dir, "in.crosscheck", timeout_s=timeout_s)
    dump = run_dir / ctx["dump_file"]
    if not dump.exists():
        raise RunFailure("LIGGGHTS wrote no dump", run_dir, out["command"], tail(out["log"]))
    return {"frames": read_frames([str(dump)]), **out}


def launch_deck(run_dir: Path, deck: str, *, timeout_s: float = 600.0) -> dict:
    """Run the LIGGGHTS deck ``run_dir/deck``; raise :class:`RunFailure` unless it ends cleanly."""
    launcher = Launcher()
    cmd = launcher.command(deck, layout.LOG_FILE)
    t0 = time.monotonic()
    code, timed_out = launcher.launch(cmd, run_dir, run_dir / "stdout.txt", timeout_s=timeout_s)
    wall = time.monotonic() - t0
    log_path = run_dir / layout.LOG_FILE
    log = log_path.read_text(errors="replace") if log_path.exists() else ""
    out = (run_dir / "stdout.txt").read_text(errors="replace") if (run_dir / "stdout.txt").exists() else ""
    err = next((ln for ln in (log + "\n" + out).splitlines() if ln.startswith("ERROR")), None)
    if timed_out or code != 0 or err or "LD_DONE" not in log:
        reason = err or ("timed out" if timed_out else f"exit code {code}" if code else "LD_DONE missing")
        raise RunFailure(f"LIGGGHTS: {reason}", run_dir, cmd, tail(log or out))
    return {"wall_s": wall, "log": log, "command": cmd}


def frames_to_arrays(frames, n: int) -> dict:
    """Stack per-atom columns of ``frames`` (sorted by id) into (T, n, ...) arrays."""
    out = {"step": np.array([f.step for f in frames])}
    for key in ("x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz", "radius", "mass"):
        rows = []
        for f in frames:
            order = np.argsort(f["id"])
            col = np.asarray(f[key], float)[order]
            if len(col) != n:
                raise RunFailure(f"frame at step {f.step} holds {len(col)} atoms, expected {n} (lost atoms)")
            rows.append(col)
        out[key] = np.array(rows)
    out["pos"] = np.stack([out["x"], out["y"], out["z"]], axis=-1)
    out["vel"] = np.stack([out["vx"], out["vy"], out["vz"]], axis=-1)
    out["omg"] = np.stack([out["omegax"], out["omegay"], out["omegaz"]], axis=-1)
    return out


# --- the numpy engine on a hand-built case ----------------------------------------------------------


def numpy_spheres(scene: Scene, diameters, x, v, w=None, **model_kw):
    """A numpy-engine :class:`~liggghts_drum.engine.Simulation` of free spheres (public API only).

    ``model_kw`` replaces fields of the scene's model (e.g. ``wall="none"``, ``gravity=(0, 0, 0)``).
    """
    from ..engine import Bodies, Simulation, State, model_from_scene

    model = model_from_scene(scene, derive(scene)).replace(**model_kw)
    bodies = Bodies.spheres(np.asarray(diameters, float), scene.particles.density_kgpm3)
    x, v = np.array(x, float, ndmin=2), np.array(v, float, ndmin=2)
    w = np.zeros_like(v) if w is None else np.array(w, float, ndmin=2)
    state = State(0, x, v, bodies.inertia[:, :1] * w, None)
    return Simulation(model, bodies, state)


def record_numpy(sim, steps: int, every: int = 1) -> dict:
    """Advance ``sim`` by ``steps``, keeping per-sphere position, velocity, angular velocity."""
    rec = {"step": [], "pos": [], "vel": [], "omg": []}

    def keep():
        xs, vs, ws, _ = sim.spheres()
        rec["step"].append(sim.state.step)
        rec["pos"].append(np.array(xs))
        rec["vel"].append(np.array(vs))
        rec["omg"].append(np.array(ws))

    keep()
    done = 0
    while done < steps:
        n = min(every, steps - done)
        try:
            sim.advance(n)
        except BlowUp:  # the state left every bound: record it as non-finite, which failure_of reports
            keep()
            for k in ("pos", "vel", "omg"):
                rec[k][-1] = np.full_like(rec[k][-1], np.nan)
            break
        done += n
        keep()
        if not np.isfinite(rec["pos"][-1]).all():
            break
    return {k: np.array(v) for k, v in rec.items()}
