"""Arrays of the numpy engine: the model constants, the bodies, the evolving state, restart files.

``Model`` holds every constant the time step needs (built from a scene by :func:`model_from_scene`,
or by hand in tests), ``Bodies`` the per-body and per-sphere constants, ``State`` what evolves.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import physics
from ..deck.initial import InitialState
from ..scene import Derived, Scene
from . import clumps

#: The numpy engine's neighbour skin, as a fraction of the particle diameter (or the scene's skin if
#: smaller). A KD-tree rebuild costs a few steps, while every candidate pair costs work in every
#: step: d/10 keeps ~1.9 candidates per contact in a dense bed (3.6 at LIGGGHTS' d/2). The skin
#: changes which pairs are examined, not the forces (beyond the round-off of folding the positions
#: into a periodic box, which happens at rebuilds).
SKIN_FRACTION = 0.1


@dataclass(frozen=True)
class Model:
    """Constants of one simulation (SI).

    ``wall`` is 'primitive', 'mesh' or 'none'; ``end_caps`` 'flat', 'periodic' or 'none'. The drum
    turns at ``omega`` rad/s about +z once ``step > settle_steps``.
    """

    dt: float
    kn: float
    kt: float
    eta_n: float
    eta_t: float
    mu_p: float
    mu_wall: float
    gamman_pp: float
    gammat_pp: float
    gamman_pw: float
    gammat_pw: float
    gravity: tuple[float, float, float] = (0.0, -9.81, 0.0)
    law: str = "liggghts"
    integrator: str = "verlet"
    limit_force: bool = True
    wall: str = "primitive"
    drum_radius: float = 0.05
    facets: int = 120
    end_caps: str = "flat"
    length: float = 0.1
    omega: float = 0.0
    settle_steps: int = 0
    skin: float = 0.0015
    lifter_radius: float = 0.0
    #: LIGGGHTS law, primitive wall: the wall moves at ``primitive_factor * omega`` about +z,
    #: evaluated at the particle centre (the deck sets ``shear x`` to omega R / (R - a_nominal)).
    primitive_factor: float = 1.0

    @property
    def vertex_radius(self) -> float:
        return physics.polygon_vertex_radius(self.drum_radius, self.facets)

    @property
    def period_z(self) -> float | None:
        return self.length if self.end_caps == "periodic" else None

    def drum_angle(self, step: int) -> float:
        """Drum angle at ``step`` (zero while settling)."""
        return self.omega * self.dt * max(0, step - self.settle_steps)

    def drum_omega(self, step: int) -> float:
        """Drum angular velocity at ``step``."""
        return self.omega if step > self.settle_steps else 0.0

    def replace(self, **kw) -> Model:
        return dataclasses.replace(self, **kw)


def model_from_scene(scene: Scene, d: Derived) -> Model:
    """The :class:`Model` of a scene (contact law and integrator from its ``engine`` table)."""
    c, dr = scene.contact, scene.drum
    return Model(
        dt=d.dt_s,
        kn=d.kn_pair_npm,
        kt=d.kt_pair_npm,
        eta_n=c.eta_n,
        eta_t=c.eta_t,
        mu_p=c.mu_p,
        mu_wall=d.mu_wall,
        gamman_pp=d.gamman_pp,
        gammat_pp=d.gammat_pp,
        gamman_pw=d.gamman_pw,
        gammat_pw=d.gammat_pw,
        gravity=(0.0, -scene.run.gravity_mps2, 0.0),
        law=scene.engine.contact_law,
        integrator=scene.engine.integrator,
        wall=dr.wall,
        drum_radius=0.5 * dr.diameter_m,
        facets=dr.facets,
        end_caps=dr.end_caps,
        length=dr.length_m,
        omega=d.omega_radps,
        settle_steps=d.settle_steps,
        skin=min(d.skin_m, SKIN_FRACTION * d.d_p_m),
        lifter_radius=0.5 * d.lifter_diameter_m if scene.lifters.enabled else 0.0,
        primitive_factor=0.5 * dr.diameter_m / (0.5 * dr.diameter_m - 0.5 * d.d_p_m),
    )


@dataclass
class Bodies:
    """Constant properties of the bodies (spheres or clumps) and their component spheres.

    Attributes
    ----------
    mass, inertia : (N,), (N, 3) body mass and principal inertia (isotropic for spheres)
    sphere_body : (S,) 0-based body of each sphere; sphere_radius, sphere_mass : (S,)
    offsets : (S, 3) body-frame sphere centres relative to the centre of mass (clumps)
    clump : whether bodies are clumps (orientation tracked) or single spheres
    lifters : (M, 3) lifter centres at drum angle 0
    """

    mass: np.ndarray
    inertia: np.ndarray
    sphere_body: np.ndarray
    sphere_radius: np.ndarray
    sphere_mass: np.ndarray
    offsets: np.ndarray
    clump: bool
    lifters: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    @property
    def n(self) -> int:
        return len(self.mass)

    @classmethod
    def spheres(cls, diameter: np.ndarray, density: float, lifters=None) -> Bodies:
        """Single-sphere bodies of the given diameters."""
        d = np.asarray(diameter, dtype=float)
        m = density * physics.sphere_volume(d)
        i = 0.1 * m * d * d  # 2/5 m r^2
        return cls(
            m,
            np.column_stack([i, i, i]),
            np.arange(len(d)),
            0.5 * d,
            m,
            np.zeros((len(d), 3)),
            False,
            np.zeros((0, 3)) if lifters is None else np.asarray(lifters, float),
        )


@dataclass
class State:
    """Everything that evolves; saved whole in restart files."""

    step: int
    x: np.ndarray  # (N, 3) centres of mass
    v: np.ndarray  # (N, 3)
    angmom: np.ndarray  # (N, 3) world-frame angular momentum
    q: np.ndarray | None  # (N, 4) orientation (clumps only)
    force: np.ndarray = None
    torque: np.ndarray = None

    def copy(self) -> State:
        return State(
            self.step,
            self.x.copy(),
            self.v.copy(),
            self.angmom.copy(),
            None if self.q is None else self.q.copy(),
            None if self.force is None else self.force.copy(),
            None if self.torque is None else self.torque.copy(),
        )


def from_initial(scene: Scene, d: Derived, init: InitialState) -> tuple[Bodies, State]:
    """Bodies and the t = 0 state (at rest) of a generated or saved initial state."""
    rho = scene.particles.density_kgpm3
    n = init.n_bodies
    if scene.particles.shape == "clump":
        props = clumps.clump_bodies(d.d_p_m, d.d_b_m, rho, init.scale)
        dia = np.asarray(init.sphere_diameter_m, float)
        bodies = Bodies(
            props["mass"],
            props["inertia"],
            np.asarray(init.sphere_body) - 1,
            0.5 * dia,
            rho * physics.sphere_volume(dia),
            props["offsets"],
            True,
            np.asarray(init.lifter_pos_m, float).reshape(-1, 3),
        )
        q = clumps.quat_from_axis(np.asarray(init.axis, float))
    else:
        bodies = Bodies.spheres(init.sphere_diameter_m, rho, np.asarray(init.lifter_pos_m, float).reshape(-1, 3))
        q = None
    state = State(0, np.asarray(init.centre_m, float).copy(), np.zeros((n, 3)), np.zeros((n, 3)), q)
    return bodies, state


def load_initial(path: Path) -> InitialState:
    """An ``initial.npz`` written by :func:`save_initial` or by the deck renderer."""
    with np.load(path) as z:
        kw = {f.name: z[f.name] for f in dataclasses.fields(InitialState)}
    kw["lifter_diameter_m"] = float(kw["lifter_diameter_m"])
    return InitialState(**kw)


def save_initial(path: Path, init: InitialState) -> None:
    """Write the initial state (same keys as the deck renderer's ``initial.npz``), atomically."""
    atomic_savez(path, **{f.name: getattr(init, f.name) for f in dataclasses.fields(InitialState)})


def atomic_savez(path: Path, **arrays) -> None:
    """``np.savez`` to a temporary file, then rename over ``path`` (never a half-written file)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
