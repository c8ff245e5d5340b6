"""One simulation in memory: sphere kinematics, contact detection and force summation.

:class:`Simulation` owns the model, the bodies, the state, the neighbour list and every contact
history, and advances with :meth:`Simulation.advance`. Nothing here knows about run folders
(see :mod:`.runner`).
"""

from __future__ import annotations

import numpy as np

from . import clumps, integrators, walls
from .contacts import contact_forces, cross, damping, dot, put_columns
from .neighbours import NeighbourList
from .state import Bodies, Model, State


def rowdot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (K, 3) arrays."""
    return np.einsum("ij,ij->i", a, b)


def scatter(idx: np.ndarray, values: np.ndarray, size: int) -> np.ndarray:
    """Sum rows of ``values`` (K, 3) into ``size`` bins by ``idx`` (vectorised ``np.add.at``)."""
    out = np.empty((size, 3))
    for k in range(3):
        out[:, k] = np.bincount(idx, weights=values[:, k], minlength=size)
    return out


class Simulation:
    """Spheres or two-sphere clumps in a drum, advanced by velocity Verlet or AB3.

    Parameters
    ----------
    model : Model
    bodies : Bodies
    state : State
        Initial state; forces are evaluated on construction if ``state.force`` is None.
    """

    def __init__(self, model: Model, bodies: Bodies, state: State):
        self.model, self.bodies, self.state = model, bodies, state
        b, m = bodies, model
        self.n_spheres = len(b.sphere_radius)
        self.n_lifters = len(b.lifters)
        s, nl_ = self.n_spheres, self.n_lifters
        self.radius_ext = np.concatenate([b.sphere_radius, np.full(nl_, m.lifter_radius)])
        body_ext = np.concatenate([b.sphere_body, np.full(nl_, -1)])
        # Far beyond any sane state (a blow-up reaches 1e300 m), so no real run is ever stopped by it.
        bound = 100.0 * max(m.drum_radius, m.length, float(self.radius_ext.max(initial=0.0)))
        self.nl = NeighbourList(m.skin, body_ext, m.period_z, bound=bound)
        self.sphere_m = b.mass[b.sphere_body]  # body mass seen by each sphere's contacts
        self._after_build(np.zeros((3, 0)))  # history (3, K), aligned with the pair list
        # Wall contacts: effective mass = body mass (the wall is infinitely heavy).
        self.wall_cn = damping(m.law, self.sphere_m, m.kn, m.eta_n, m.gamman_pw)
        self.wall_ct = damping(m.law, self.sphere_m, m.kt, m.eta_t, m.gammat_pw)
        self.wall_cand = None  # spheres that may touch the drum wall
        self.wall_xi = np.zeros((3, s))  # smooth cylinder, one contact per sphere
        self._wall_force = (np.zeros(0, dtype=np.intp), np.zeros((3, 0)))  # last forces(): drum-wall contacts
        self.mesh_fid = np.full((s, 3), -1, dtype=np.intp)  # faceted: up to 3 facets per sphere
        self.mesh_xi = np.zeros((s, 3, 3))
        self.gravity = np.asarray(m.gravity, dtype=float)
        self.weight = b.mass[:, None] * self.gravity
        self.half_kick = (0.5 * m.dt / b.mass)[:, None]  # velocity Verlet: dv = half_kick F
        self.integrator = integrators.make(m.integrator)
        self.check = False  # set for one force call to record the largest overlap
        self.max_overlap_ratio = 0.0
        if state.force is None:
            state.force, state.torque = self.forces(state, update_history=False)

    # --- kinematics -------------------------------------------------------------------------

    def omega(self, st: State | None = None) -> np.ndarray:
        """World angular velocity of each body."""
        st = st or self.state
        if self.bodies.clump:
            return clumps.world_omega(st.q, st.angmom, self.bodies.inertia)
        return st.angmom / self.bodies.inertia[:, :1]

    def spheres(self, st: State | None = None):
        """Per-sphere position, velocity, angular velocity and offset from the body centre."""
        st = st or self.state
        b = self.bodies
        w = self.omega(st)
        if not b.clump:
            return st.x, st.v, w, None
        rel = np.einsum("nij,nj->ni", clumps.quat_to_matrix(st.q)[b.sphere_body], b.offsets)
        xs = st.x[b.sphere_body] + rel
        ws = w[b.sphere_body]
        return xs, st.v[b.sphere_body] + cross(ws.T, rel.T).T, ws, rel

    def _wrap_z(self, x: np.ndarray) -> None:
        p = self.model.period_z
        if p:
            x[:, 2] = np.mod(x[:, 2] + 0.5 * p, p) - 0.5 * p

    def wrap(self, st: State) -> None:
        """Fold body centres back into the periodic slice (done at neighbour-list builds)."""
        self._wrap_z(st.x)

    def lifters(self, step: int):
        """Lifter positions and velocities at ``step`` (rigid with the drum)."""
        m = self.model
        x = walls.rotate_z(self.bodies.lifters, m.drum_angle(step))
        w = m.drum_omega(step)
        v = np.column_stack([-w * x[:, 1], w * x[:, 0], np.zeros(len(x))])
        return x, v

    def _pair_coeffs(self) -> None:
        """Friction and dashpot coefficients of the current candidate pairs."""
        m, s = self.model, self.n_spheres
        i, j = self.nl.i, self.nl.j
        lifter = j >= s
        mi = self.sphere_m[i]
        mj = self.sphere_m[np.where(lifter, 0, j)]
        m_eff = np.where(lifter, mi, mi * mj / (mi + mj))
        mu = np.where(lifter, m.mu_wall, m.mu_p)
        cn = np.where(
            lifter, damping(m.law, m_eff, m.kn, m.eta_n, m.gamman_pw), damping(m.law, m_eff, m.kn, m.eta_n, m.gamman_pp)
        )
        ct = np.where(
            lifter, damping(m.law, m_eff, m.kt, m.eta_t, m.gammat_pw), damping(m.law, m_eff, m.kt, m.eta_t, m.gammat_pp)
        )
        ri, rj = self.radius_ext[i], self.radius_ext[j]
        # One contiguous row per constant, so the time step gathers them all in one ``take``.
        self.pair_c = np.vstack([(ri + rj) ** 2, ri + rj, ri, rj, mu, cn, ct])

    def _after_build(self, pair_xi: np.ndarray) -> None:
        """Per-list data of a new (or restored) neighbour list: its history, the pair constants,
        the spheres that may touch the drum wall before the next build."""
        self.pair_xi = pair_xi
        self._pair_coeffs()
        m, ref = self.model, self.nl.ref
        if m.wall not in ("primitive", "mesh") or ref is None:
            self.wall_cand = None
            return
        # Until the next build no sphere moves more than half the skin, so only spheres within
        # the skin of the wall's inscribed circle can reach the wall.
        reach = m.drum_radius if m.wall == "primitive" else walls.polygon(m.vertex_radius, m.facets)[0]
        self.wall_cand = walls.near_wall(ref[: self.n_spheres], self.bodies.sphere_radius, reach - m.skin)

    # --- forces -----------------------------------------------------------------------------

    def _positions(self, xs: np.ndarray, step: int) -> np.ndarray:
        """Sphere centres with the lifters appended, (M, 3)."""
        if not self.n_lifters:
            return xs
        return np.concatenate([xs, self.lifters(step)[0]])

    def _kinematics(self, vs: np.ndarray, ws: np.ndarray, step: int) -> np.ndarray:
        """Velocity and angular velocity of every sphere and lifter, component-first (6, M)."""
        s = self.n_spheres
        kin = np.empty((6, s + self.n_lifters))
        kin[:3, :s] = vs.T
        kin[3:, :s] = ws.T
        if self.n_lifters:
            kin[:3, s:] = self.lifters(step)[1].T
            kin[3:5, s:] = 0.0
            kin[5, s:] = self.model.drum_omega(step)
        return kin

    def forces(self, st: State, update_history: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Force and torque on every body at ``st`` (contacts, walls, gravity).

        All contacts of the step (sphere–sphere, sphere–lifter, sphere–drum) go through one call of
        the contact law and one scatter; vectors are component-first ``(3, K)``.
        """
        m, b = self.model, self.bodies
        s, ntot = self.n_spheres, self.n_spheres + self.n_lifters
        xs, vs, ws, rel = self.spheres(st)
        pos = self._positions(xs, st.step)
        if self.nl.needs_rebuild(pos):
            if m.period_z:
                # Centres are folded back into the slice only here, so that each pair keeps the
                # periodic image chosen at the build until the next one.
                self.wrap(st)
                xs, vs, ws, rel = self.spheres(st)
                pos = self._positions(xs, st.step)
            (xi,) = self.nl.build(pos, self.radius_ext, self.pair_xi.T)
            self._after_build(np.ascontiguousarray(xi.T))
        self.max_overlap_ratio = 0.0
        kin = self._kinematics(vs, ws, st.step)

        # sphere-sphere and sphere-lifter: the touching subset of the candidates
        pos_t = np.ascontiguousarray(pos.T)
        d = self.nl.separation(pos_t)
        r2 = dot(d, d)
        a = (r2 < self.pair_c[0]).nonzero()[0]
        kp = len(a)
        ia, ja = self.nl.i[a], self.nl.j[a]
        c = self.pair_c.take(a, axis=1)  # rsum², rsum, R_i, R_j, mu, cn, ct
        r = np.sqrt(r2[a])
        n = d.take(a, axis=1)
        n /= r
        delta = c[1] - r
        half = 0.5 * delta
        cri = c[2] - half  # contact point: middle of the overlap
        crj = c[3] - half
        ki, kj = kin.take(ia, axis=1), kin.take(ja, axis=1)
        arm = ki[3:] * cri
        arm += kj[3:] * crj
        vrel = ki[:3] - kj[:3]
        vrel += cross(n, arm)
        xi_old = self.pair_xi.take(a, axis=1)
        mu, cn, ct = c[4], c[5], c[6]
        if self.check and kp:
            self.max_overlap_ratio = float((delta / (2.0 * np.minimum(c[2], c[3]))).max())

        # drum wall: appended to the same arrays
        wall = self._wall_contacts(xs, pos_t[:, :s], kin, st.step)
        if wall is not None:
            iw, dw, nw, vw, xw, muw, cnw, ctw, crw, store = wall
            delta, n, vrel, xi_old = (
                np.concatenate([delta, dw]),
                np.concatenate([n, nw], axis=1),
                np.concatenate([vrel, vw], axis=1),
                np.concatenate([xi_old, xw], axis=1),
            )
            mu, cn, ct = np.concatenate([mu, muw]), np.concatenate([cn, cnw]), np.concatenate([ct, ctw])
        else:
            iw, crw = a[:0], delta[:0]
        f, ft, xi = contact_forces(m.law, delta, n, vrel, xi_old, m.kn, m.kt, mu, cn, ct, m.dt, m.limit_force)
        self._wall_force = (iw, f[:, kp:])  # references only: summed per sphere when a dump asks
        tq = cross(ft, n)  # torque arm -cr n on both spheres
        # One scatter: forces into bins [0, ntot), torques into [ntot, 2 ntot); per bin the pair
        # contributions come first (i side, then j side), then the wall's.
        kw = len(iw)
        k1 = 2 * kp + kw
        idx = np.concatenate([ia, ja, iw, ia + ntot, ja + ntot, iw + ntot])
        w = np.empty((3, 2 * k1))
        w[:, :kp] = f[:, :kp]
        np.negative(f[:, :kp], out=w[:, kp : 2 * kp])
        w[:, 2 * kp : k1] = f[:, kp:]
        np.multiply(tq[:, :kp], cri, out=w[:, k1 : k1 + kp])
        np.multiply(tq[:, :kp], crj, out=w[:, k1 + kp : k1 + 2 * kp])
        np.multiply(tq[:, kp:], crw, out=w[:, k1 + 2 * kp :])
        fs, ts = np.empty((s, 3)), np.empty((s, 3))
        for k in range(3):  # three components, not contacts
            acc = np.bincount(idx, weights=w[k], minlength=2 * ntot)
            fs[:, k], ts[:, k] = acc[:s], acc[ntot : ntot + s]
        if update_history:
            self.pair_xi = np.zeros_like(self.pair_xi)
            put_columns(self.pair_xi, a, xi[:, :kp])
            if wall is not None:
                store(xi[:, kp:])

        if m.end_caps == "flat":
            radius = b.sphere_radius
            idx, delta, n = walls.end_caps(xs, radius, 0.5 * m.length)
            vn = np.einsum("ij,ij->i", vs[idx], n)
            fn = m.kn * delta - self.wall_cn[idx] * vn
            if m.limit_force:
                fn = np.maximum(fn, 0.0)
            fs += scatter(idx, fn[:, None] * n, s)
            self._note_overlap(idx, delta)

        if b.clump:
            force = scatter(b.sphere_body, fs, b.n)
            torque = scatter(b.sphere_body, ts + cross(rel.T, fs.T).T, b.n)
        else:
            force, torque = fs, ts
        force += self.weight
        return force, torque

    def _note_overlap(self, idx, delta):
        if self.check and len(idx):
            self.max_overlap_ratio = max(
                self.max_overlap_ratio, float((delta / (2.0 * self.bodies.sphere_radius[idx])).max())
            )

    def _wall_contacts(self, xs, pos_t, kin, step):
        """Touching drum-wall contacts, component-first, or None without a drum wall.

        Returns ``idx, delta, n, v_rel, xi_old, mu, cn, ct, cr, store`` (``store(xi)`` keeps the
        updated history); the wall point ``pw`` moves at ``w ẑ × pw``.
        """
        m, s = self.model, self.n_spheres
        radius = self.bodies.sphere_radius
        wd = m.drum_omega(step)
        if m.wall == "primitive":
            idx, delta, n, _ = walls.cylinder_primitive(pos_t, radius, m.drum_radius, self.wall_cand)
            pw = pos_t.take(idx, axis=1)
            if m.law == "liggghts":
                # LIGGGHTS' primitive wall velocity is V ẑ × (particle centre); the deck compensates
                # with V = omega R / (R - a_nominal), exact only for the nominal size.
                wd = wd * m.primitive_factor
            else:
                pw -= (radius[idx] - delta) * n
            xi_old = self.wall_xi.take(idx, axis=1)

            def store(xi):
                self.wall_xi = np.zeros((3, s))
                put_columns(self.wall_xi, idx, xi)
        elif m.wall == "mesh":
            idx, cols, fid, delta, n, pw = walls.cylinder_mesh(
                xs, radius, m.vertex_radius, m.facets, m.drum_angle(step), self.wall_cand
            )
            n, pw = np.ascontiguousarray(n.T), pw.T
            match = self.mesh_fid[idx] == fid[:, None]
            xi_old = np.einsum("kc,kcj->jk", match.astype(float), self.mesh_xi[idx])

            def store(xi):
                self.mesh_fid = np.full((s, 3), -1, dtype=np.intp)
                self.mesh_xi = np.zeros((s, 3, 3))
                self.mesh_fid[idx, cols] = fid
                self.mesh_xi[idx, cols] = xi.T
        else:
            return None
        self._note_overlap(idx, delta)
        cr = radius[idx] - 0.5 * delta
        kw = kin.take(idx, axis=1)
        vrel = kw[:3].copy()
        vrel[0] -= -wd * pw[1]
        vrel[1] -= wd * pw[0]
        vrel += cross(n, kw[3:] * cr)
        return (
            idx,
            delta,
            n,
            vrel,
            xi_old,
            np.full(len(idx), m.mu_wall),
            self.wall_cn[idx],
            self.wall_ct[idx],
            cr,
            store,
        )

    def wall_force(self) -> np.ndarray:
        """The drum wall's force on each sphere at the last force evaluation, (N_spheres, 3) in N.

        What LIGGGHTS' ``fix wall/gran ... store_force yes`` keeps (the cylinder only, never the end
        caps or lifters; a sphere touching two facets gets their sum); zero off the wall.
        """
        idx, f = self._wall_force
        return scatter(idx, f.T, self.n_spheres)

    # --- stepping and diagnostics ---------------------------------------------------------

    def advance(self, n_steps: int = 1) -> None:
        """Advance ``n_steps`` time steps."""
        for _ in range(int(n_steps)):
            self.integrator.step(self)

    def kinetic_energy(self) -> float:
        """Translational plus rotational kinetic energy."""
        st = self.state
        return float(0.5 * (self.bodies.mass * rowdot(st.v, st.v)).sum() + 0.5 * rowdot(self.omega(), st.angmom).sum())

    def potential_energy(self) -> float:
        """Gravitational energy ``-m g·x`` plus the normal springs' ``kn δ² / 2`` (no tangential springs)."""
        m, b = self.model, self.bodies
        xs, _, _, _ = self.spheres()
        e = float(-(b.mass * (self.state.x @ self.gravity)).sum())
        pos = np.concatenate([xs, self.lifters(self.state.step)[0]]) if self.n_lifters else xs
        if self.n_lifters + self.n_spheres > 1:
            nl = NeighbourList(0.0, self.nl.body, m.period_z)
            nl.build(pos, self.radius_ext)
            d = nl.minimum_image(pos[nl.i] - pos[nl.j])
            delta = np.maximum(self.radius_ext[nl.i] + self.radius_ext[nl.j] - np.sqrt(rowdot(d, d)), 0.0)
            e += 0.5 * m.kn * float((delta**2).sum())
        r = b.sphere_radius
        if m.wall == "primitive":
            e += 0.5 * m.kn * float((walls.cylinder_primitive(xs.T, r, m.drum_radius)[1] ** 2).sum())
        elif m.wall == "mesh":
            e += (
                0.5
                * m.kn
                * float(
                    (walls.cylinder_mesh(xs, r, m.vertex_radius, m.facets, m.drum_angle(self.state.step))[4] ** 2).sum()
                )
            )
        if m.end_caps == "flat":
            e += 0.5 * m.kn * float((walls.end_caps(xs, r, 0.5 * m.length)[1] ** 2).sum())
        return e

    # --- restart ------------------------------------------------------------------------------

    def snapshot(self) -> dict:
        """Every array needed to continue bit for bit (state, histories, neighbour list)."""
        st = self.state
        out = {
            "step": np.array(st.step),
            "x": st.x,
            "v": st.v,
            "angmom": st.angmom,
            "force": st.force,
            "torque": st.torque,
            "pair_xi": self.pair_xi.T,
            "wall_xi": self.wall_xi.T,
            "mesh_fid": self.mesh_fid,
            "mesh_xi": self.mesh_xi,
            "wall_force": self.wall_force(),
            **self.nl.state(),
            **self.integrator.history(),
        }
        if st.q is not None:
            out["q"] = st.q
        return out

    def restore(self, data) -> None:
        """Load a :meth:`snapshot` (as read from a restart file)."""
        st = self.state
        st.step = int(data["step"])
        for k in ("x", "v", "angmom", "force", "torque"):
            setattr(st, k, np.array(data[k]))
        if "q" in data:
            st.q = np.array(data["q"])
        self.nl.load_state(data)
        # Files keep one row per pair / sphere, (K, 3); in memory the history is component-first.
        self._after_build(np.ascontiguousarray(np.asarray(data["pair_xi"]).T))
        self.wall_xi = np.ascontiguousarray(np.asarray(data["wall_xi"]).T)
        self.mesh_fid, self.mesh_xi = np.array(data["mesh_fid"]), np.array(data["mesh_xi"])
        self.integrator.load_history(data)
        s = self.n_spheres
        wf = np.asarray(data["wall_force"]) if "wall_force" in data else np.zeros((s, 3))
        self._wall_force = (np.arange(s), np.ascontiguousarray(wf.T))
