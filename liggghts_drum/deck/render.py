"""Render a scene's LIGGGHTS inputs into a directory: deck, mesh and initial data.

The deck is a pure function of the frozen :class:`~liggghts_drum.scene.Scene` (plus, when resuming,
the restart file to start from). Templates are rendered by Jinja with ``StrictUndefined`` so a
missing value is an error, never an empty string in the deck. :func:`render` writes into the
directory it is given and nothing else: the run folder (its lock, its identity, its subfolders) is
the caller's, the LIGGGHTS engine's (:meth:`liggghts_drum.liggghts.runner.LiggghtsEngine.write_input`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import jinja2
import numpy as np

from .. import layout, physics
from ..scene import Derived, Scene, derive
from . import initial as initial_mod
from .mesh import cylinder_triangles, write_ascii_stl

TEMPLATE_DIR = Path(__file__).resolve().parent.parent / "templates"

#: Atom and wall types used by every deck.
TYPES = {"grain": 1, "wall": 2, "cap": 3, "lifter": 4}

#: Lifter spheres are moved rigidly; a huge density makes their contacts see the particle's mass
#: alone as the effective mass, as against a wall of infinite mass.
LIFTER_DENSITY_FACTOR = 1.0e6

#: Clumps inserted per ``run 1`` (see templates/clumps.j2).
CLUMP_CHUNK = 1000

DECK = layout.DECK_FILE
MESH = "drum.stl"
DATA = "initial.data"

#: Columns every dump writes (clump decks add ``mol``; see docs/architecture.md).
DUMP_COLUMNS = ["id", "type", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz", "radius", "mass"]


def dump_columns(scene: Scene) -> list[str]:
    """Dump columns; clumps add ``mol``, the body id (``mass`` is then the whole body's mass)."""
    if scene.particles.shape == "clump":
        return DUMP_COLUMNS[:2] + ["mol"] + DUMP_COLUMNS[2:]
    return list(DUMP_COLUMNS)


#: The drum wall's force on each grain (N, dump coordinates), written when the scene sets
#: ``run.wall_forces``: ``fix drum wall/gran ... store_force yes`` keeps it in the per-atom
#: property ``force_drum`` (LIGGGHTS 3.8, docs/liggghts-3.8-notes.md §11); the numpy engine
#: writes the same columns. Only the cylinder (fix ``drum``), never the end caps.
WALL_FORCE_COLUMNS = ("f_force_drum[1]", "f_force_drum[2]", "f_force_drum[3]")


def wall_force_columns(scene: Scene) -> list[str]:
    """The wall-force dump columns of ``scene`` (:data:`WALL_FORCE_COLUMNS`, or none)."""
    return list(WALL_FORCE_COLUMNS) if scene.run.wall_forces else []


def _primes(n: int, start: int = 10007) -> list[int]:
    """``n`` distinct primes from ``start`` up: LIGGGHTS wants every seed a distinct prime > 10000."""
    out, k = [], start
    while len(out) < n:
        if all(k % p for p in range(2, int(k**0.5) + 1)):
            out.append(k)
        k += 2
    return out


def clump_context(scene: Scene, d: Derived, state: initial_mod.InitialState | None) -> dict:
    """Templates (one per size class, exact mass and inertia) and per-clump placements."""
    if scene.particles.shape != "clump":
        return {
            "clump_templates": [],
            "clump_bodies": [],
            "insert_seed": 0,
            "lifter_points": [],
            "clump_chunk": CLUMP_CHUNK,
        }
    _, reps = initial_mod.size_classes(scene.particles.d_min_ratio, scene.particles.d_max_ratio)
    seeds = _primes(2 * len(reps) + 1)
    templates = []
    for k, s in enumerate(reps):
        p = physics.clump_properties(s * d.d_p_m, s * d.d_b_m, scene.particles.density_kgpm3)
        (x1, x2), (ia, it, _) = p["offsets_m"], p["inertia_kgm2"]
        templates.append(
            {
                "k": k + 1,
                "seed": seeds[2 * k],
                "dist_seed": seeds[2 * k + 1],
                "x1": f"{x1:.9e}",
                "x2": f"{x2:.9e}",
                "r1": f"{0.5 * s * d.d_p_m:.9e}",
                "r2": f"{0.5 * s * d.d_b_m:.9e}",
                "mass": f"{p['mass_kg']:.9e}",
                "ixx": f"{ia:.9e}",
                "iyy": f"{it:.9e}",
            }
        )
    bodies = []
    if state is not None:
        quats = initial_mod.axis_quaternion(state.axis)
        h = 1e-9  # the region only has to contain the centre of mass (1e-12 is refused)
        for i, (c, k, q) in enumerate(zip(state.centre_m, state.size_class, quats)):
            bodies.append(
                {
                    "i": i + 1,
                    "k": int(k) + 1,
                    "box": " ".join(f"{c[j] - h:.9e} {c[j] + h:.9e}" for j in range(3)),
                    "q": " ".join(f"{v:.12f}" for v in q),
                }
            )
    lifters = [] if state is None else [" ".join(f"{v:.9e}" for v in p) for p in state.lifter_pos_m]
    return {
        "clump_templates": templates,
        "clump_bodies": bodies,
        "insert_seed": seeds[-1],
        "lifter_points": lifters,
        "clump_chunk": CLUMP_CHUNK,
    }


def _env() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
    )


def _fmt(x: float) -> str:
    """Numbers in the deck: full precision, no spurious digits."""
    return repr(float(x)) if isinstance(x, float) else str(x)


def _matrix(values: dict[tuple[int, int], float], n_types: int) -> str:
    """A symmetric peratomtypepair matrix, row-major, as LIGGGHTS wants it."""
    out = []
    for i in range(1, n_types + 1):
        for j in range(1, n_types + 1):
            out.append(_fmt(values.get((min(i, j), max(i, j)), 0.0)))
    return " ".join(out)


@dataclass(frozen=True)
class Resume:
    """Where a resumed deck starts: the restart file (relative to the run folder) and its step."""

    restart_file: str
    step: int


def contact_tables(scene: Scene, d: Derived) -> dict[str, str]:
    """The ``peratomtypepair`` matrices (kn, kt, gamman, gammat, friction) for the deck.

    Grain-grain pairs use the nominal particle-particle effective mass, everything touching a
    wall (cylinder, end caps, lifters) the particle mass alone (the wall is infinitely heavy).
    Pairs that never meet (wall-wall) get the wall values so the matrix is complete.
    """
    g, w, c, lf = (TYPES[k] for k in ("grain", "wall", "cap", "lifter"))
    pp, pw = (g, g), [(g, w), (g, c), (g, lf), (w, w), (w, c), (w, lf), (c, c), (c, lf), (lf, lf)]
    kn = {pp: d.kn_pair_npm, **{k: d.kn_pair_npm for k in pw}}
    kt = {pp: d.kt_pair_npm, **{k: d.kt_pair_npm for k in pw}}
    gn = {pp: d.gamman_pp, **{k: d.gamman_pw for k in pw}}
    gt = {pp: d.gammat_pp, **{k: d.gammat_pw for k in pw}}
    mu = {pp: scene.contact.mu_p, (g, w): d.mu_wall, (g, lf): d.mu_wall}  # end caps: frictionless
    n = len(TYPES)
    return {
        "kn": _matrix(kn, n),
        "kt": _matrix(kt, n),
        "gamman": _matrix(gn, n),
        "gammat": _matrix(gt, n),
        "friction": _matrix(mu, n),
    }


def primitive_shear(omega_radps: float, radius_m: float, particle_radius_m: float) -> dict:
    """Value of ``shear x V`` that spins a primitive ``zcylinder`` at ``omega_radps``.

    Measured on Debian LIGGGHTS 3.8.0 (docs/liggghts-3.8-notes.md §4; pinned by
    tests/integration/test_liggghts_small.py): V is an angular velocity in rad/s, not the tangential
    speed the docs state, V > 0 turns counter-clockwise seen from +z (the docs say clockwise), and
    the wall velocity is evaluated at the particle's centre, ``V (R - a)``. So
    ``V = omega R / (R - a)`` with the nominal radius ``a`` gives the contact point the wall speed
    ``omega R``; the size spread of eq. (4) leaves an error of at most ``0.05 a / R`` (0.15 % here).
    """
    v = omega_radps * radius_m / (radius_m - particle_radius_m)
    return {
        "primitive_shear": _fmt(v),
        "primitive_shear_note": (
            "an angular velocity in rad/s evaluated at the particle centre (measured, "
            "LIGGGHTS 3.8): omega R / (R - a) for nominal radius a"
        ),
    }


def mesh_axial_segments(radius_m: float, length_m: float, n_facets: int, curvature_deg: float) -> int:
    """Triangle rows along z so that every triangle angle exceeds ``curvature`` (LIGGGHTS refuses less).

    A facet of width ``w`` and row length ``h`` has smallest angle ``atan(w / h)``; keep it at least
    1.5 x the curvature.
    """
    w = 2.0 * physics.polygon_vertex_radius(radius_m, n_facets) * math.sin(math.pi / n_facets)
    h_max = w / math.tan(math.radians(min(1.5 * curvature_deg, 80.0)))
    return max(1, math.ceil(length_m / h_max))


def context(
    scene: Scene,
    resume: Resume | None = None,
    end_step: int | None = None,
    state: initial_mod.InitialState | None = None,
) -> dict:
    """Everything the template needs, as plain values.

    ``end_step`` stops the deck early (default: the scene's last step); used to test resumption.
    ``state`` is the initial state (generated from the scene if needed for clump placement).
    """
    d = derive(scene)
    if state is None and resume is None and scene.particles.shape == "clump":
        state = initial_mod.generate(scene, d)
    end = d.total_steps if end_step is None else min(end_step, d.total_steps)
    first = -(-d.n_particles // CLUMP_CHUNK) if scene.particles.shape == "clump" and resume is None else 0
    dr = scene.drum
    radius = 0.5 * dr.diameter_m
    sign = 1.0 if dr.rpm > 0 else -1.0
    period = 60.0 / abs(dr.rpm)
    # On resume the mesh's angle, fix move's phase and the contact history come from the restart
    # file (measured, docs/liggghts-3.8-notes.md §8): the deck re-declares fixes with the same IDs.
    resume_step = resume.step if resume else 0
    # Clump insertion takes one step per chunk; no run may end before it.
    end_step = max(end, first)
    return {
        "scene": scene,
        "d": d,
        "fmt": _fmt,
        "types": TYPES,
        "n_types": len(TYPES),
        "radius": radius,
        "half_length": 0.5 * dr.length_m,
        "axis_sign": _fmt(sign),
        "period": _fmt(period),
        "omega": _fmt(d.omega_radps),
        **primitive_shear(d.omega_radps, radius, 0.5 * d.d_p_m),
        "periodic": dr.end_caps == "periodic",
        "mesh": dr.wall == "mesh",
        "mesh_file": MESH,
        "data_file": DATA,
        "clumps": scene.particles.shape == "clump",
        "lifters": scene.lifters.enabled,
        "tables": contact_tables(scene, d),
        "dump_columns": " ".join(dump_columns(scene)),
        "wall_force_columns": "".join(" " + c for c in wall_force_columns(scene)),
        "resume": resume,
        "settle_done": resume_step >= d.settle_steps,
        "settle_end": max(min(d.settle_steps, end), first),
        "end_step": end_step,
        # The run folder's names the deck writes (dumps, restarts): the layout's, the template spells none.
        **layout.deck_names(end_step),
        "box": " ".join(_fmt(v) for v in box_bounds(scene, d)),
        "lifter_density": _fmt(scene.particles.density_kgpm3 * LIFTER_DENSITY_FACTOR),
        **clump_context(scene, d, state if resume is None else None),
    }


def render_deck(
    scene: Scene,
    resume: Resume | None = None,
    end_step: int | None = None,
    state: initial_mod.InitialState | None = None,
) -> str:
    """The LIGGGHTS input deck for ``scene`` as text (pure function of its arguments)."""
    return _env().get_template("drum.in.j2").render(**context(scene, resume, end_step, state))


def box_bounds(scene: Scene, d: Derived) -> tuple[float, float, float, float, float, float]:
    """Simulation box: the drum plus a margin; exactly the slice length along a periodic z."""
    dr = scene.drum
    r_box = 0.5 * dr.diameter_m + 2.0 * d.d_max_m
    half = 0.5 * dr.length_m
    zlo, zhi = (-half, half) if dr.end_caps == "periodic" else (-half - 2 * d.d_max_m, half + 2 * d.d_max_m)
    return -r_box, r_box, -r_box, r_box, zlo, zhi


def write_data_file(path: Path, scene: Scene, state: initial_mod.InitialState) -> Path:
    """``read_data`` file (atom_style sphere: ``id type diameter density x y z``) with lifters."""
    d = derive(scene)
    rho = scene.particles.density_kgpm3
    xlo, xhi, ylo, yhi, zlo, zhi = box_bounds(scene, d)
    n_grain, n_lift = len(state.sphere_pos_m), len(state.lifter_pos_m)
    lines = [
        f"LIGGGHTS data file for scene {scene.name} (liggghts_drum)",
        "",
        f"{n_grain + n_lift} atoms",
        f"{len(TYPES)} atom types",
        "",
        f"{xlo!r} {xhi!r} xlo xhi",
        f"{ylo!r} {yhi!r} ylo yhi",
        f"{zlo!r} {zhi!r} zlo zhi",
        "",
        "Atoms",
        "",
    ]
    rows = [
        f"{i + 1} {TYPES['grain']} {dia:.9e} {rho!r} {p[0]:.9e} {p[1]:.9e} {p[2]:.9e}"
        for i, (dia, p) in enumerate(zip(state.sphere_diameter_m, state.sphere_pos_m))
    ]
    rho_l = rho * LIFTER_DENSITY_FACTOR
    rows += [
        f"{n_grain + i + 1} {TYPES['lifter']} {state.lifter_diameter_m!r} {rho_l!r} {p[0]:.9e} {p[1]:.9e} {p[2]:.9e}"
        for i, p in enumerate(state.lifter_pos_m)
    ]
    path.write_text("\n".join(lines + rows) + "\n")
    return path


def render(
    scene: Scene,
    out_dir: str | Path,
    resume: Resume | None = None,
    end_step: int | None = None,
    initial: initial_mod.InitialState | None = None,
) -> dict[str, Path]:
    """Write the deck's inputs for ``scene`` into ``out_dir``: mesh, data, ``initial.npz`` and deck.

    A pure function of its arguments: the folder is the caller's, who holds its lock and has made
    ``scene`` its identity (``scene.toml``, :class:`~liggghts_drum.runfolder.RunFolder`; the LIGGGHTS
    engine: :meth:`~liggghts_drum.liggghts.runner.LiggghtsEngine.write_input`). A resumed deck
    (``resume``) starts from its restart file and writes no initial state; a new one starts from
    ``initial`` (the state the engine's set-up check generated), or from one generated here.

    Returns
    -------
    dict
        Paths by role: ``mesh``/``data``/``initial`` where written, and ``deck``.
    """
    out = Path(out_dir)
    paths = {}
    d = derive(scene)
    if scene.drum.wall == "mesh":
        dr = scene.drum
        rows = mesh_axial_segments(0.5 * dr.diameter_m, dr.length_m, dr.facets, d.curvature_deg)
        tris = cylinder_triangles(0.5 * dr.diameter_m, dr.length_m, dr.facets, n_axial=rows)
        paths["mesh"] = write_ascii_stl(out / MESH, tris)
    state = None
    if resume is None:
        state = initial if initial is not None else initial_mod.generate(scene, d)
        if scene.particles.shape != "clump":
            paths["data"] = write_data_file(out / DATA, scene, state)
        paths["initial"] = out / "initial.npz"
        save_initial(paths["initial"], state)
    deck = out / layout.deck_file(None if resume is None else resume.step)
    deck.write_text(render_deck(scene, resume, end_step, state))
    paths["deck"] = deck
    return paths


def save_initial(path: Path, state: initial_mod.InitialState) -> None:
    """The initial state as arrays, so the numpy engine starts from the very same positions."""
    np.savez(path, **{k: getattr(state, k) for k in state.__dataclass_fields__})
