"""The initial state, generated in Python so it always holds exactly the requested particles.

LIGGGHTS' own insertion (``insert/pack``) was seen to insert fewer particles than asked, silently.
Here positions come from a jittered lattice filled from the bottom of the drum, sizes from eq. (4)
and clump orientations uniformly at random; the LIGGGHTS deck reads them with ``read_data`` and the
numpy engine starts from the very same arrays. Too many particles for the drum is an
:class:`~liggghts_drum.errors.InputError` before anything is launched.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import physics
from ..errors import InputError
from ..scene import Derived, Scene, derive

#: Lattice spacing as a multiple of the largest body's bounding diameter: room to avoid overlaps.
LATTICE_GAP = 1.04

#: Clump sizes are drawn from eq. (4) and rounded to this many classes: LIGGGHTS needs one
#: multisphere template per size (docs/liggghts-3.8-multisphere-notes.md §2).
CLUMP_SIZE_CLASSES = 10


def size_classes(d_min_ratio: float, d_max_ratio: float, k: int = CLUMP_SIZE_CLASSES) -> tuple[np.ndarray, np.ndarray]:
    """Bin edges of ``k`` equal-width classes of eq. (4) and each class's representative scale.

    The representative keeps the class's mean mass: ``s_k^3 = E[s^3 | class]``.
    """
    edges = np.linspace(d_min_ratio, d_max_ratio, k + 1)
    if d_min_ratio == d_max_ratio:
        return edges, np.full(k, d_min_ratio)
    reps = np.array([physics.size_moment(3, a, b) ** (1.0 / 3.0) for a, b in zip(edges[:-1], edges[1:])])
    return edges, reps


@dataclass(frozen=True)
class InitialState:
    """Bodies (spheres or clumps) and lifter spheres at t = 0.

    Attributes
    ----------
    centre_m : (N, 3) body centres of mass
    scale : (N,) size factor from eq. (4), diameter = scale * nominal
    axis : (N, 3) unit clump axis (big sphere → small sphere); +x for spheres
    sphere_pos_m, sphere_diameter_m, sphere_body : per component sphere (N or 2N rows);
        body ids are 1-based
    lifter_pos_m : (M, 3) lifter sphere centres, lifter_diameter_m their diameter
    size_class : (N,) clump size class (see :func:`size_classes`)
    """

    centre_m: np.ndarray
    scale: np.ndarray
    axis: np.ndarray
    sphere_pos_m: np.ndarray
    sphere_diameter_m: np.ndarray
    sphere_body: np.ndarray
    lifter_pos_m: np.ndarray
    lifter_diameter_m: float
    size_class: np.ndarray  # clumps: index into size_classes(); zeros for spheres

    @property
    def n_bodies(self) -> int:
        return len(self.centre_m)


def lifter_positions(scene: Scene, derived: Derived | None = None) -> np.ndarray:
    """Centres of the lifter spheres: lines along z at radius D/2, evenly spaced in angle."""
    d = derived or derive(scene)
    if not scene.lifters.enabled:
        return np.zeros((0, 3))
    radius = 0.5 * scene.drum.diameter_m
    length = scene.drum.length_m
    phi = 2 * math.pi * np.arange(d.n_lifter_lines) / d.n_lifter_lines
    z = -0.5 * length + (np.arange(d.n_lifter_per_line) + 0.5) * length / d.n_lifter_per_line
    pp, zz = np.meshgrid(phi, z, indexing="ij")
    return np.column_stack([radius * np.cos(pp.ravel()), radius * np.sin(pp.ravel()), zz.ravel()])


def _fcc(a: float, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Face-centred cubic points with nearest-neighbour distance ``a`` filling the box [lo, hi]."""
    c = a * math.sqrt(2.0)
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]) * c
    n = np.ceil((hi - lo) / c).astype(int) + 1
    cells = np.stack(np.meshgrid(*[np.arange(k) for k in n], indexing="ij"), -1).reshape(-1, 3) * c
    pts = (cells[:, None, :] + basis[None, :, :]).reshape(-1, 3) + lo
    return pts[np.all((pts >= lo - 1e-12) & (pts <= hi + 1e-12), axis=1)]


def _hex_columns(a: float, a_z: float, rmax: float, zlo: float, zhi: float) -> np.ndarray:
    """Columns along z on a hexagonal xy lattice of spacing ``a``, ``a_z`` apart along z."""
    ny = int(math.floor(2 * rmax / (a * math.sqrt(3) / 2))) + 1
    nx = int(math.floor(2 * rmax / a)) + 2
    j, i = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    x = -rmax + (i + 0.5 * (j % 2)) * a
    y = -rmax + j * a * math.sqrt(3) / 2
    xy = np.column_stack([x.ravel(), y.ravel()])
    zs = np.arange(zlo, zhi + 1e-12, a_z)
    return np.column_stack([np.repeat(xy, len(zs), axis=0), np.tile(zs, len(xy))])


def _lattice(scene: Scene, d: Derived, bound_d: float, length_d: float | None = None) -> np.ndarray:
    """FCC lattice sites inside the drum, lowest first, for bodies of bounding diameter ``bound_d``.

    With ``length_d`` the lattice is stretched along z for bodies of that length aligned with z.
    """
    radius = 0.5 * scene.drum.diameter_m
    if scene.lifters.enabled:
        radius -= 0.5 * d.lifter_diameter_m  # keep clear of the protruding half-spheres
    a = LATTICE_GAP * bound_d
    a_z = LATTICE_GAP * (length_d or bound_d)
    rmax = radius - 0.5 * a
    half = 0.5 * scene.drum.length_m
    # The same clearance at both ends: from the end caps, or from the periodic images.
    zlo, zhi = -half + 0.5 * a_z, half - 0.5 * a_z
    if zhi < zlo:
        return np.zeros((0, 3))
    if length_d is None:
        sites = _fcc(a, np.array([-rmax, -rmax, zlo]), np.array([rmax, rmax, zhi]))
    else:
        sites = _hex_columns(a, a_z, rmax, zlo, zhi)
    sites = sites[sites[:, 0] ** 2 + sites[:, 1] ** 2 <= rmax**2]
    # Fill from the bottom so the bed is nearly settled already; ties broken by position.
    order = np.lexsort((sites[:, 2], sites[:, 0], np.round(sites[:, 1] / (0.1 * a))))
    return sites[order]


def axis_quaternion(axis: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) rotating +x onto each row of ``axis`` (shortest arc)."""
    axis = np.asarray(axis, dtype=float)
    x = np.array([1.0, 0.0, 0.0])
    dot = axis @ x
    cross = np.cross(np.broadcast_to(x, axis.shape), axis)
    q = np.column_stack([1.0 + dot, cross])
    anti = dot < -1.0 + 1e-12  # +x -> -x: any half-turn about an axis normal to x
    q[anti] = [0.0, 0.0, 0.0, 1.0]
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _random_axes(n: int, rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def generate(scene: Scene, derived: Derived | None = None) -> InitialState:
    """Generate the initial state of ``scene`` (deterministic for a given ``run.seed``).

    Raises
    ------
    InputError
        ``particles.count`` (or ``fill_level``) when the drum cannot hold that many bodies at
        the initial lattice spacing.
    """
    d = derived or derive(scene)
    p = scene.particles
    rng = np.random.default_rng(scene.run.seed)
    n = d.n_particles
    clump = p.shape == "clump"
    bound = d.d_max_m * (1.0 + p.db_ratio) if clump else d.d_max_m
    sites = _lattice(scene, d, bound)
    aligned = False
    if clump and len(sites) < n:
        # Randomly oriented clumps need a bounding sphere each; aligned with z they pack denser.
        sites = _lattice(scene, d, d.d_max_m, length_d=bound)
        aligned = True
    if len(sites) < n:
        key = "particles.count" if p.count is not None else "particles.fill_level"
        value = p.count if p.count is not None else p.fill_level
        raise InputError(
            key,
            value,
            f"at most {len(sites)} {'clumps' if clump else 'spheres'} fit in this "
            f"drum at the initial lattice spacing ({n} asked)",
        )
    sites = sites[:n]
    # A small jitter breaks the lattice's symmetry without creating overlaps.
    # Two neighbours move apart by at most 0.5 * sqrt(3) * slack < slack: still no overlap.
    slack = (LATTICE_GAP - 1.0) * (d.d_max_m if aligned else bound)
    sites = sites + rng.uniform(-0.25 * slack, 0.25 * slack, size=sites.shape)
    scale = physics.sample_sizes(n, p.d_min_ratio, p.d_max_ratio, rng)
    size_class = np.zeros(n, dtype=int)
    if clump:
        edges, reps = size_classes(p.d_min_ratio, p.d_max_ratio)
        size_class = np.clip(np.searchsorted(edges, scale, side="right") - 1, 0, len(reps) - 1)
        scale = reps[size_class]
    if not clump:
        axis = np.tile([1.0, 0.0, 0.0], (n, 1))
        return InitialState(
            sites,
            scale,
            axis,
            sites.copy(),
            scale * d.d_p_m,
            np.arange(1, n + 1),
            lifter_positions(scene, d),
            d.lifter_diameter_m,
            size_class,
        )
    if aligned:
        axis = np.zeros((n, 3))
        axis[:, 2] = rng.choice([-1.0, 1.0], size=n)
    else:
        axis = _random_axes(n, rng)
    props = physics.clump_properties(d.d_p_m, d.d_b_m, p.density_kgpm3)
    a, b = 0.5 * d.d_p_m, 0.5 * d.d_b_m
    # The site is the midpoint of the clump's extent; the centre of mass sits off it along the axis.
    mid_from_big = b  # the extent runs from -a to a + 2b along the axis; its midpoint is at +b
    big = sites - (mid_from_big * scale)[:, None] * axis
    small = big + ((a + b) * scale)[:, None] * axis
    com = big + (props["com_m"] * scale)[:, None] * axis
    pos = np.empty((2 * n, 3))
    pos[0::2], pos[1::2] = big, small
    dia = np.empty(2 * n)
    dia[0::2], dia[1::2] = scale * d.d_p_m, scale * d.d_b_m
    body = np.repeat(np.arange(1, n + 1), 2)
    return InitialState(com, scale, axis, pos, dia, body, lifter_positions(scene, d), d.lifter_diameter_m, size_class)
