"""ParaView files of a run: the particles and the turning drum as ``.pvd`` time series of ``.vtp``.

A run's dumps (either engine, text or binary: read through :func:`liggghts_drum.frames.iter_frames`)
become one VTK XML PolyData file per frame, and the drum geometry of the scene (cylinder shell,
lifter lines, end caps) one more per frame, turned to the drum's angle at that frame. Two
``.pvd`` collections give ParaView the times in seconds::

    RUN/paraview/
      particles.pvd      particles/particles_<step>.vtp   one vertex per sphere
      drum.pvd           drum/drum_<step>.vtp             shell and lifters, turned by the drum angle
      caps.pvd           caps/caps_<step>.vtp             flat end caps (absent for a periodic slice)

Particles carry ``id``, ``type``, ``body`` (the clump id, the dump's ``mol``; 0 for spheres), ``radius`` and
``diameter`` (m), ``velocity`` (m/s), ``angular_velocity`` (rad/s) and ``mass`` (kg) where the dump
has it, all in float64 or int64, so the dump's values come back exactly. The drum carries per cell
``part`` (0 shell, 1 lifter) and ``panel`` (facet index round the shell, line index of a lifter, so
the turn is visible even on the smooth primitive wall) and per point the wall's ``velocity``
(Ω ẑ × r, zero while settling). Every file has the field arrays ``TimeValue`` (s) and
``drum_angle_rad``.

Geometry comes from the scene alone (:mod:`liggghts_drum.deck.mesh`): the deck's own STL facets for
the mesh wall, a 360-facet polygon of the circle's area for the primitive smooth cylinder. Each
lifter line (spheres touching along z) is drawn as its envelope, a tube of the lifter radius. The
drum angle at a step is the numpy engine's rule (:meth:`liggghts_drum.engine.state.Model.drum_angle`:
zero while settling, then Ω·(t − t_settle), counter-clockwise seen from +z for rpm > 0), the same
turn LIGGGHTS' ``fix move/mesh`` and ``fix move rotate`` give. The caps are frictionless planes in
both engines; they are drawn turning with the drum, which changes nothing.

The files are written in plain numpy and XML (inline base64 arrays with a ``UInt64`` byte count,
uncompressed: the float64 and int64 values exactly), so no VTK library is needed to write them;
ParaView, VTK and OVITO read them (tests/integration/test_paraview_runs.py, with OVITO where it is
installed). Lifter spheres are particles too, of the deck's lifter type (4), ``body`` -1 and mass 0
(they are moved rigidly), so OVITO, which shows particles only, shows the lifters.
"""

from __future__ import annotations

import base64
import logging
import os
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError
from .frames import Frame, dump_files, iter_frames
from .layout import DUMP_PATTERNS, DUMPS_DIR, PARAVIEW_DIR
from .scene import Scene, derive

log = logging.getLogger(__name__)

PARTICLES, DRUM, CAPS = "particles", "drum", "caps"
#: Facets of the polygon that draws the primitive (smooth) cylinder.
PRIMITIVE_FACETS = 360
#: Sides of the tube that draws a lifter line.
LIFTER_SIDES = 16
#: Cell ``part`` values of the drum file.
PART_SHELL, PART_LIFTER = 0, 1

#: Dump columns written as point arrays: name in the file <- dump column(s).
_VECTORS = {"velocity": ("vx", "vy", "vz"), "angular_velocity": ("omegax", "omegay", "omegaz")}
_SCALARS = {"id": "id", "type": "type", "radius": "radius", "mass": "mass"}

_VTK_TYPES = {
    np.dtype("float64"): "Float64",
    np.dtype("float32"): "Float32",
    np.dtype("int64"): "Int64",
    np.dtype("int32"): "Int32",
    np.dtype("uint8"): "UInt8",
}


# --------------------------------------------------------------------------- the file format


def _little(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a)
    if a.dtype.kind == "i" and a.dtype != np.int32:
        a = a.astype(np.int64)
    return np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<"))


def _add_array(parent: ET.Element, array: np.ndarray, name: str) -> None:
    """One inline DataArray: ``format="binary"``, its UInt64 byte count and the data, base64 together.

    Inline, not appended: OVITO reads only inline arrays (an appended-raw file gave it empty frames,
    "incorrectly encoded content"); header and data in one base64 stream, as VTK reads uncompressed
    inline data (OVITO misread a header encoded on its own). Exact: the bytes of the float64/int64.
    """
    a = _little(array)
    attrs = {"type": _VTK_TYPES[a.dtype.newbyteorder("=")], "Name": name, "format": "binary"}
    attrs["NumberOfComponents"] = str(a.shape[1] if a.ndim == 2 else 1)
    data = a.tobytes()
    ET.SubElement(parent, "DataArray", attrs).text = base64.b64encode(
        np.array([len(data)], dtype="<u8").tobytes() + data
    ).decode("ascii")


def write_polydata(
    path: str | Path,
    points: np.ndarray,
    *,
    point_data: Mapping[str, np.ndarray] | None = None,
    cell_data: Mapping[str, np.ndarray] | None = None,
    verts: bool = False,
    triangles: np.ndarray | None = None,
    field_data: Mapping[str, float] | None = None,
) -> Path:
    """Write one VTK XML PolyData file (``.vtp``): inline base64 arrays, little-endian (:func:`_add_array`).

    Parameters
    ----------
    path : path
        File to write (atomically: a temporary name, then renamed).
    points : (N, 3) array
        Point coordinates (m), written as float64.
    point_data, cell_data : mapping of name -> array
        ``(N,)`` or ``(N, k)`` arrays per point, per cell (cells: the vertices, else the triangles).
    verts : bool
        One vertex cell per point (particles): ParaView's Surface and Point Gaussian show them.
    triangles : (M, 3) int array, optional
        Triangles as indices into ``points``.
    field_data : mapping of name -> float
        One-value field arrays (``TimeValue`` is the one ParaView reads as the time).
    """
    path = Path(path)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n = len(points)
    tris = np.zeros((0, 3), dtype=np.int64) if triangles is None else np.asarray(triangles).reshape(-1, 3)
    root = ET.Element("VTKFile", type="PolyData", version="1.0", byte_order="LittleEndian", header_type="UInt64")
    poly = ET.SubElement(root, "PolyData")
    piece = ET.SubElement(
        poly,
        "Piece",
        NumberOfPoints=str(n),
        NumberOfVerts=str(n if verts else 0),
        NumberOfLines="0",
        NumberOfStrips="0",
        NumberOfPolys=str(len(tris)),
    )
    pd = ET.SubElement(piece, "PointData")
    for name, arr in (point_data or {}).items():
        _add_array(pd, arr, name)
    cd = ET.SubElement(piece, "CellData")
    for name, arr in (cell_data or {}).items():
        _add_array(cd, arr, name)
    _add_array(ET.SubElement(piece, "Points"), points, "Points")  # OVITO names its positions by it
    index = np.int32 if max(n, 3 * len(tris)) < 2**31 - 1 else np.int64
    for tag, conn, size in (("Verts", np.arange(n), 1), ("Polys", tris.ravel(), 3)):
        el = ET.SubElement(piece, tag)
        count = len(conn) // size if (tag == "Polys" or verts) else 0
        _add_array(el, np.asarray(conn[: count * size], dtype=index), "connectivity")
        _add_array(el, np.arange(1, count + 1, dtype=index) * size, "offsets")
    if field_data:  # after the Piece: OVITO does not recognise a PolyData whose first child is FieldData
        fd = ET.SubElement(poly, "FieldData")
        for name, value in field_data.items():
            el = ET.SubElement(fd, "DataArray", type="Float64", Name=name, NumberOfTuples="1", format="ascii")
            el.text = repr(float(value))
    ET.indent(root)  # one element a line: readers that sniff the first lines find the VTKFile tag
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text('<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n", encoding="ascii")
    os.replace(tmp, path)
    return path


def write_collection(path: str | Path, entries: Iterable[tuple[float, str]]) -> Path:
    """Write a ParaView ``.pvd`` collection: ``(time_s, file relative to the .pvd)`` per frame."""
    path = Path(path)
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    for time_s, name in entries:
        ET.SubElement(coll, "DataSet", timestep=repr(float(time_s)), group="", part="0", file=name)
    ET.indent(root)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text('<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n")
    os.replace(tmp, path)
    return path


# --------------------------------------------------------------------------- the drum


@dataclass(frozen=True)
class Surface:
    """Triangles at drum angle 0: ``points`` (N, 3) m, ``triangles`` (M, 3), per-cell arrays."""

    points: np.ndarray
    triangles: np.ndarray
    cell_data: dict[str, np.ndarray]


def _indexed(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shared vertices of a triangle soup ``(M, 3, 3)``: ``points`` and ``(M, 3)`` indices."""
    flat = triangles.reshape(-1, 3)
    pts, inverse = np.unique(np.round(flat, 12), axis=0, return_inverse=True)
    return pts, inverse.reshape(-1, 3)


def _shell(scene: Scene) -> tuple[np.ndarray, np.ndarray, int]:
    """The cylinder as :func:`~liggghts_drum.deck.mesh.cylinder_triangles` builds it, and its facets."""
    from .deck.mesh import cylinder_triangles
    from .deck.render import mesh_axial_segments

    dr = scene.drum
    radius = 0.5 * dr.diameter_m
    if dr.wall == "mesh":  # the very facets the deck's STL has
        facets = dr.facets
        rows = mesh_axial_segments(radius, dr.length_m, facets, derive(scene).curvature_deg)
    else:
        facets, rows = PRIMITIVE_FACETS, 1
    tris = cylinder_triangles(radius, dr.length_m, facets, n_axial=rows)
    panel = np.tile(np.repeat(np.arange(facets), 2), rows)
    return tris, panel, facets


def _tube(centre_xy: np.ndarray, radius_m: float, z0: float, z1: float, sides: int) -> np.ndarray:
    """Open tube along z as triangles ``(2 * sides, 3, 3)``."""
    ang = 2 * np.pi * np.arange(sides + 1) / sides
    ring = np.column_stack([centre_xy[0] + radius_m * np.cos(ang), centre_xy[1] + radius_m * np.sin(ang)])
    out = []
    for k in range(sides):
        a, b = (*ring[k], z0), (*ring[k + 1], z0)
        c, d = (*ring[k + 1], z1), (*ring[k], z1)
        out += [(a, b, c), (a, c, d)]
    return np.asarray(out, dtype=float)


def drum_surface(scene: Scene) -> Surface:
    """The cylinder shell and the lifter lines at drum angle 0 (cells: ``part``, ``panel``)."""
    from .deck.initial import lifter_positions

    tris, panel, _ = _shell(scene)
    parts = [np.full(len(tris), PART_SHELL)]
    panels = [panel]
    d = derive(scene)
    if scene.lifters.enabled:
        lines = lifter_positions(scene, d).reshape(d.n_lifter_lines, d.n_lifter_per_line, 3)
        a = 0.5 * d.lifter_diameter_m
        tubes = [_tube(ln[0, :2], a, ln[:, 2].min() - a, ln[:, 2].max() + a, LIFTER_SIDES) for ln in lines]
        tris = np.concatenate([tris, *tubes])
        parts.append(np.full(2 * LIFTER_SIDES * len(lines), PART_LIFTER))
        panels.append(np.repeat(np.arange(len(lines)), 2 * LIFTER_SIDES))
    pts, idx = _indexed(tris)
    cells = {"part": np.concatenate(parts).astype(np.int32), "panel": np.concatenate(panels).astype(np.int32)}
    return Surface(pts, idx, cells)


def caps_surface(scene: Scene) -> Surface | None:
    """The flat end caps at z = ±L/2, fans on the shell's polygon (None for a periodic slice)."""
    if scene.drum.end_caps == "periodic":
        return None
    tris, _, facets = _shell(scene)
    ring = tris[0::2][:facets, [0, 2], :2]  # each facet's bottom edge (vertex k, vertex k + 1)
    half = 0.5 * scene.drum.length_m
    out, panel = [], []
    for z, flip in ((-half, False), (half, True)):
        for k, (p, q) in enumerate(ring):
            tri = [(0.0, 0.0, z), (*p, z), (*q, z)]
            out.append(tri[::-1] if flip else tri)
            panel.append(k)
    pts, idx = _indexed(np.asarray(out))
    return Surface(pts, idx, {"panel": np.asarray(panel, dtype=np.int32)})


def _model(scene: Scene):
    from .engine.state import model_from_scene

    return model_from_scene(scene, derive(scene))


def drum_angle_rad(scene: Scene, step: int) -> float:
    """The drum's angle at ``step`` (the engines' rule: 0 while settling, then Ω·(t − t_settle))."""
    return _model(scene).drum_angle(step)


def write_surface(path: str | Path, surface: Surface, scene: Scene, step: int, time_s: float) -> Path:
    """``surface`` turned to the drum's angle at ``step``, with the wall velocity Ω ẑ × r per point."""
    from .engine.walls import rotate_z

    model = _model(scene)
    angle = model.drum_angle(step)
    pts = rotate_z(surface.points, angle)
    omega = model.drum_omega(step)
    wall_v = np.column_stack([-omega * pts[:, 1], omega * pts[:, 0], np.zeros(len(pts))])
    return write_polydata(
        path,
        pts,
        point_data={"velocity": wall_v},
        cell_data=surface.cell_data,
        triangles=surface.triangles,
        field_data={"TimeValue": time_s, "drum_angle_rad": angle},
    )


# --------------------------------------------------------------------------- the particles


def particle_arrays(frame: Frame) -> dict[str, np.ndarray]:
    """The point arrays of one dump frame (the columns the dump has; ``diameter`` = 2 radius).

    ``body`` is the dump's ``mol`` (a clump's id), 0 where the dump has none (spheres: LIGGGHTS
    writes no ``mol``, the numpy engine writes 0), so both engines' files have the same arrays.
    """
    out: dict[str, np.ndarray] = {}
    for name, col in _SCALARS.items():
        if col in frame:
            out[name] = frame[col]
    out["body"] = frame["mol"] if "mol" in frame else np.zeros(frame.natoms, dtype=np.int64)
    if "radius" in frame:
        out["diameter"] = 2.0 * frame["radius"]
    for name, cols in _VECTORS.items():
        if all(c in frame for c in cols):
            out[name] = np.column_stack([frame[c] for c in cols])
    return out


#: The deck's atom type of a lifter sphere (``deck.render.TYPES["lifter"]``), and its ``body``.
LIFTER_TYPE, LIFTER_BODY = 4, -1


@dataclass(frozen=True)
class LifterSpheres:
    """The scene's lifter spheres at drum angle 0 (the deck's positions) and their radius."""

    points: np.ndarray
    radius_m: float

    @classmethod
    def of(cls, scene: Scene) -> LifterSpheres | None:
        if not scene.lifters.enabled:
            return None
        from .deck.initial import lifter_positions

        d = derive(scene)
        return cls(np.asarray(lifter_positions(scene, d), dtype=np.float64), 0.5 * d.lifter_diameter_m)

    def arrays(self, frame_arrays: dict[str, np.ndarray], angle_rad: float, omega_radps: float):
        """``(points, arrays)`` of the lifters turned to ``angle_rad``, in the frame's arrays' layout."""
        from .engine.walls import rotate_z

        pts = rotate_z(self.points, angle_rad)
        n = len(pts)
        first = int(np.max(frame_arrays["id"], initial=0)) + 1 if "id" in frame_arrays else 1
        fill = {
            "id": np.arange(first, first + n, dtype=np.int64),
            "type": np.full(n, LIFTER_TYPE, dtype=np.int64),
            "radius": np.full(n, self.radius_m),
            "diameter": np.full(n, 2 * self.radius_m),
            "mass": np.zeros(n),
            "body": np.full(n, LIFTER_BODY, dtype=np.int64),
            "velocity": np.column_stack([-omega_radps * pts[:, 1], omega_radps * pts[:, 0], np.zeros(n)]),
            "angular_velocity": np.tile([0.0, 0.0, omega_radps], (n, 1)),
        }
        return pts, {k: fill[k].astype(v.dtype) for k, v in frame_arrays.items() if k in fill}


def write_particles(
    path: str | Path,
    frame: Frame,
    time_s: float,
    angle_rad: float = 0.0,
    lifters: LifterSpheres | None = None,
    omega_radps: float = 0.0,
) -> Path:
    """One frame's particles as vertices with their arrays (:func:`particle_arrays`), then the lifters.

    Lifter spheres (``lifters``) follow the grains, turned to ``angle_rad`` and moving with the wall
    (``omega_radps``), of type :data:`LIFTER_TYPE`: a viewer that shows particles shows the lifters.
    """
    for c in ("x", "y", "z"):
        if c not in frame:
            raise InputError("dump", frame.where(), f"a dump with columns x y z (has {' '.join(frame.names)})")
    pts = np.column_stack([frame["x"], frame["y"], frame["z"]])
    arrays = particle_arrays(frame)
    if lifters is not None:
        lp, la = lifters.arrays(arrays, angle_rad, omega_radps)
        pts = np.concatenate([pts, lp])
        arrays = {k: np.concatenate([v, la[k]]) for k, v in arrays.items()}
    return write_polydata(
        path,
        pts,
        point_data=arrays,
        verts=True,
        field_data={"TimeValue": time_s, "drum_angle_rad": angle_rad},
    )


# --------------------------------------------------------------------------- a run folder


def run_dumps(run_dir: str | Path) -> list[str]:
    """A run folder's dump files, text or binary, in step order."""
    return dump_files(Path(run_dir) / DUMPS_DIR)


def _fresh(out: Path, source: str) -> bool:
    try:
        return out.stat().st_mtime >= os.stat(source).st_mtime
    except FileNotFoundError:
        return False


def write_run(
    run_dir: str | Path,
    *,
    output: str | Path | None = None,
    every: int = 1,
    scene: Scene | None = None,
) -> dict:
    """Write a run folder's ParaView series (its ``paraview/`` unless ``output``).

    Frames whose ``.vtp`` files are newer than their dump are kept, so converting a run again (a
    resumed run, say) writes only the new frames.

    Parameters
    ----------
    run_dir : path
        A run folder of either engine (``scene.toml`` and ``dumps/``).
    output : path, optional
        Folder for the series (default ``run_dir/paraview``).
    every : int
        Take every ``every``-th frame.
    scene : Scene, optional
        The folder's scene (read from its ``scene.toml`` when not given).

    Returns
    -------
    dict
        ``frames``, ``times_s`` and the ``.pvd`` paths by role (``particles``, ``drum``, ``caps``).

    Raises
    ------
    InputError
        Not a run folder, no dumps, or a malformed dump (exit 2).
    """
    from .runfolder import RunFolder

    run_dir = Path(run_dir)
    if scene is None:
        scene = RunFolder(run_dir, key="RUN_DIR").saved_scene()
        if scene is None:
            raise InputError("RUN_DIR", str(run_dir), "a run folder holding scene.toml")
    if not isinstance(every, int) or every < 1:
        raise InputError("--every", every, "a positive integer")
    dumps = run_dumps(run_dir)
    if not dumps:
        *text, binary = (f"{DUMPS_DIR}/{p}" for p in DUMP_PATTERNS)
        raise InputError("RUN_DIR", str(run_dir), f"a run folder with {', '.join(text)} or {binary}")
    out = Path(output) if output is not None else run_dir / PARAVIEW_DIR
    surfaces = {DRUM: drum_surface(scene), CAPS: caps_surface(scene)}
    roles = [PARTICLES] + [r for r, s in surfaces.items() if s is not None]
    for role in roles:
        (out / role).mkdir(parents=True, exist_ok=True)
    dt, model = derive(scene).dt_s, _model(scene)
    lifters = LifterSpheres.of(scene)
    entries: dict[str, list[tuple[float, str]]] = {r: [] for r in roles}
    written = 0
    for frame in iter_frames(dumps, every=every):
        t = frame.step * dt
        angle = model.drum_angle(frame.step)
        for role in roles:
            name = f"{role}/{role}_{frame.step:010d}.vtp"
            entries[role].append((t, name))
            target = out / name
            if _fresh(target, frame.source):
                continue
            if role == PARTICLES:
                write_particles(target, frame, t, angle, lifters, model.drum_omega(frame.step))
                written += 1
            else:
                write_surface(target, surfaces[role], scene, frame.step, t)
    if not entries[PARTICLES]:
        raise InputError("RUN_DIR", str(run_dir), "dumps with at least one frame")
    series = {role: write_collection(out / f"{role}.pvd", entries[role]) for role in roles}
    times = [t for t, _ in entries[PARTICLES]]
    log.info("paraview: %d frames (%d written) in %s", len(times), written, out)
    return {"frames": len(times), "written": written, "times_s": times, "output": out, **series}


def write_tree(root: str | Path, *, every: int = 1) -> list[dict]:
    """ParaView series for every finished run folder directly under ``root`` (a sweep's workspace)."""
    from .runfolder import RunFolder

    done = []
    root = Path(root)
    for sub in sorted(p for p in root.iterdir() if p.is_dir()) if root.is_dir() else []:
        folder = RunFolder(sub)
        if folder.finished() and run_dumps(sub):
            done.append(write_run(sub, every=every))
    return done


def describe(result: dict) -> str:
    """One line for a :func:`write_run` result: where the series are and how many frames."""
    return f"paraview: {result['output']} ({result['frames']} frames)"
