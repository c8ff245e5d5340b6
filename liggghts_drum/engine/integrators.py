"""Time integrators: velocity Verlet (as LIGGGHTS ``nve/sphere``) and third-order Adams–Bashforth
(the paper's). Both advance translation, world-frame angular momentum and, for clumps, the
orientation quaternion; the force call at the end of a step leaves ``state.force``/``torque`` at
the new positions, ready for the next step.
"""

from __future__ import annotations

import numpy as np

from . import clumps

INTEGRATORS = ("verlet", "ab3")


def _midpoint_rotate(q, angmom, inertia, dt):
    """Orientation after ``dt`` at constant angular momentum, with ω taken at the half step.

    Second order: the body's angular velocity changes as it turns even without torque.
    """
    w0 = clumps.world_omega(q, angmom, inertia)
    q_half = clumps.rotate(q, 0.5 * dt * w0)
    return clumps.rotate(q, dt * clumps.world_omega(q_half, angmom, inertia))


class Verlet:
    """Velocity Verlet: half kick, drift, force, half kick (forces see half-step velocities)."""

    name = "verlet"

    def step(self, sim) -> None:
        st, b, dt = sim.state, sim.bodies, sim.model.dt
        st.v += sim.half_kick * st.force
        st.angmom += 0.5 * dt * st.torque
        st.x += dt * st.v
        if b.clump:
            st.q = _midpoint_rotate(st.q, st.angmom, b.inertia, dt)
        st.step += 1
        st.force, st.torque = sim.forces(st)
        st.v += sim.half_kick * st.force
        st.angmom += 0.5 * dt * st.torque

    def history(self) -> dict:
        return {}

    def load_history(self, data) -> None:
        pass


class AB3:
    """Third-order Adams–Bashforth on (x, v, L, q): ``y += dt (23 f_n - 16 f_{n-1} + 5 f_{n-2}) / 12``.

    Starts with Euler and AB2 while the history fills. The orientation turns by the AB3
    combination of world angular velocities (exponential map), so it stays a unit quaternion.
    """

    name = "ab3"
    COEFS = {1: (1.0,), 2: (1.5, -0.5), 3: (23.0 / 12.0, -16.0 / 12.0, 5.0 / 12.0)}
    KEYS = ("dx", "dv", "dl", "w")

    def __init__(self):
        self.hist: list[dict] = []

    def step(self, sim) -> None:
        st, b, dt = sim.state, sim.bodies, sim.model.dt
        f = {"dx": st.v.copy(), "dv": st.force / b.mass[:, None], "dl": st.torque.copy()}
        if b.clump:
            f["w"] = clumps.world_omega(st.q, st.angmom, b.inertia)
        self.hist = [f] + self.hist[:2]
        c = self.COEFS[len(self.hist)]

        def comb(key):
            out = c[0] * self.hist[0][key]
            for ck, h in zip(c[1:], self.hist[1:]):
                out = out + ck * h[key]
            return out

        st.x += dt * comb("dx")
        st.v += dt * comb("dv")
        st.angmom += dt * comb("dl")
        if b.clump:
            st.q = clumps.rotate(st.q, dt * comb("w"))
        st.step += 1
        st.force, st.torque = sim.forces(st)

    def history(self) -> dict:
        out = {"ab3_len": np.array(len(self.hist))}
        for k in self.KEYS:
            if self.hist and k in self.hist[0]:
                out["ab3_" + k] = np.stack([h[k] for h in self.hist])
        return out

    def load_history(self, data) -> None:
        n = int(data["ab3_len"])
        self.hist = [{k: data["ab3_" + k][i] for k in self.KEYS if "ab3_" + k in data} for i in range(n)]


def make(name: str):
    """The integrator called ``name`` ('verlet' or 'ab3')."""
    if name == "verlet":
        return Verlet()
    if name == "ab3":
        return AB3()
    raise ValueError(f"unknown integrator {name!r}; allowed: {INTEGRATORS}")
