"""Verlet neighbour list with a skin, built with a KD-tree, and contact history carried across rebuilds.

Candidate pairs are all sphere pairs closer than ``R_i + R_j + skin``. The list stays valid until
some sphere has moved half the skin since the build (two spheres then cannot have closed a gap
larger than the skin). Per-pair history is stored aligned with the pair list, so the time step
touches it only by position; at a rebuild it is matched to the new list by the sorted pair key
``i * M + j``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..errors import BlowUp


class NeighbourList:
    """Candidate sphere pairs of a set of ``M`` spheres (particles and lifters).

    Parameters
    ----------
    skin : float
        Extra distance beyond contact kept in the list.
    body : (M,) int
        Body id of each sphere; pairs within one body are excluded. Equal negative ids mark
        spheres that never interact with each other (lifters).
    period_z : float or None
        Box length of a periodic z axis (positions then lie in ``[-L/2, L/2)``).
    bound : float or None
        The largest coordinate magnitude a sane state can have; a build at positions beyond it (or
        not finite) raises :class:`~liggghts_drum.errors.BlowUp` instead of handing them to the
        KD-tree, which fails on them with an unrelated ``ValueError``. None: finite is enough.
    """

    def __init__(self, skin: float, body: np.ndarray, period_z: float | None = None, bound: float | None = None):
        self.skin = float(skin)
        self.bound = bound
        self.body = np.asarray(body)
        self.period_z = period_z
        self.i = np.zeros(0, dtype=np.intp)
        self.j = np.zeros(0, dtype=np.intp)
        self.keys = np.zeros(0, dtype=np.int64)
        self.ref = None
        self.shift_z = None
        self.builds = 0

    def minimum_image(self, d: np.ndarray) -> np.ndarray:
        """Fold the z component of separation vectors into ``[-L/2, L/2]`` (in place)."""
        if self.period_z:
            d[:, 2] -= self.period_z * np.round(d[:, 2] / self.period_z)
        return d

    def separation(self, pos_t: np.ndarray) -> np.ndarray:
        """``pos[i] - pos[j]`` of every candidate pair, component-first ``(3, K)``, from positions
        given component-first ``(3, M)``, through the periodic image chosen at the build."""
        d = pos_t.take(self.i, axis=1)
        d -= pos_t.take(self.j, axis=1)
        if self.shift_z is not None:
            d[2] -= self.shift_z
        return d

    def needs_rebuild(self, pos: np.ndarray) -> bool:
        """Whether some sphere moved more than half the skin since the last build.

        Positions are folded into the periodic box only at builds, so the displacement is the
        plain difference (no minimum image).
        """
        if self.ref is None or len(self.ref) != len(pos):
            return True
        d = pos - self.ref
        limit = (0.5 * self.skin) ** 2
        # Cheap bound first: |d|² <= 3 max|d_k|² (with a margin for round-off).
        big = max(float(d.max(initial=0.0)), -float(d.min(initial=0.0)))
        if 3.0 * big * big * (1.0 + 1e-9) <= limit:
            return False
        return float(np.einsum("ij,ij->i", d, d).max(initial=0.0)) > limit

    def build(self, pos: np.ndarray, radius: np.ndarray, *histories: np.ndarray) -> list[np.ndarray]:
        """Rebuild the pair list at ``pos``; return the given per-pair histories remapped to it.

        Pairs present before and after keep their history; new pairs start from zero.
        """
        m = len(pos)
        self._require_sane(pos)
        cutoff = 2.0 * float(radius.max(initial=0.0)) + self.skin
        if self.period_z:
            # cKDTree's periodic box needs coordinates in [0, box); x, y get a box too big to wrap.
            lo = pos.min(axis=0)
            span = float(np.ptp(pos[:, :2], axis=0).max(initial=0.0)) + 2 * cutoff + 1.0
            shifted = pos - [lo[0], lo[1], -0.5 * self.period_z]
            shifted[:, 2] = np.mod(shifted[:, 2], self.period_z)
            tree = cKDTree(shifted, boxsize=[4 * span, 4 * span, self.period_z])
        else:
            tree = cKDTree(pos)
        pairs = tree.query_pairs(cutoff, output_type="ndarray") if m > 1 else np.zeros((0, 2), int)
        i, j = pairs[:, 0].astype(np.intp), pairs[:, 1].astype(np.intp)
        swap = i > j
        i, j = np.where(swap, j, i), np.where(swap, i, j)
        keep = self.body[i] != self.body[j]
        d = self.minimum_image(pos[i] - pos[j])
        reach = radius[i] + radius[j] + self.skin
        keep &= np.einsum("ij,ij->i", d, d) < reach * reach
        i, j = i[keep], j[keep]
        keys = i.astype(np.int64) * m + j
        order = np.argsort(keys, kind="stable")
        i, j, keys = i[order], j[order], keys[order]
        out = [remap(self.keys, keys, h) for h in histories]
        self.i, self.j, self.keys = i, j, keys
        # Which periodic image each pair uses: fixed until the next build, as positions are only
        # folded back into the box at builds.
        self.shift_z = self.period_z * np.round((pos[i, 2] - pos[j, 2]) / self.period_z) if self.period_z else None
        self.ref = pos.copy()
        self.builds += 1
        return out

    def _require_sane(self, pos: np.ndarray) -> None:
        if not np.isfinite(pos).all():
            raise BlowUp("non-finite positions (the state blew up)")
        worst = float(np.abs(pos).max(initial=0.0))
        if self.bound is not None and worst > self.bound:
            raise BlowUp(f"a sphere at {worst:.3g} m from the origin, beyond any drum ({self.bound:.3g} m)")

    def state(self) -> dict:
        """Arrays that reproduce this list exactly (for restart files)."""
        out = {
            "nl_i": self.i,
            "nl_j": self.j,
            "nl_keys": self.keys,
            "nl_ref": self.ref if self.ref is not None else np.zeros((0, 3)),
        }
        if self.shift_z is not None:
            out["nl_shift_z"] = self.shift_z
        return out

    def load_state(self, data) -> None:
        """Restore a list saved by :meth:`state`."""
        self.i, self.j, self.keys = data["nl_i"], data["nl_j"], data["nl_keys"]
        self.ref = data["nl_ref"] if len(data["nl_ref"]) else None
        self.shift_z = data["nl_shift_z"] if "nl_shift_z" in data else None


def remap(old_keys: np.ndarray, new_keys: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Rows of ``values`` (aligned with sorted ``old_keys``) moved to sorted ``new_keys``; zero if absent."""
    out = np.zeros((len(new_keys),) + values.shape[1:], dtype=values.dtype)
    if len(old_keys) == 0 or len(new_keys) == 0:
        return out
    pos = np.searchsorted(old_keys, new_keys)
    pos = np.minimum(pos, len(old_keys) - 1)
    found = old_keys[pos] == new_keys
    out[found] = values[pos[found]]
    return out
