"""Tangential-velocity and spin profiles along A–B (Third et al. 2010, §3).

Selection, per frame and at the time-averaged angle of repose θ:

* inside the central axial band (``|z| ≤ band/2``; whole length for a periodic slice);
* within ``±half_width`` (2.5 mm) of the plane that contains A–B and the drum axis,
  i.e. ``|p·t| ≤ half_width`` with ``t`` the downslope direction.

``r = p·n`` (distance from the axis along A–B, positive into the bed) is cut into slices
``dr`` (0.5 mm) thick, parallel to the free surface, with edges at multiples of ``dr``
from the axis. Per slice: mean ``v·t`` (positive downslope, so rigid rotation at Ω is
``-Ω r``), mean spin (positive with the drum), and the number of particle samples.

Errors: the steady frames are split into ``n_blocks`` consecutive blocks; the error is
the standard error of the block means (:func:`~.base.block_mean_error`). Frames are
correlated in time, so the per-sample scatter would underestimate the error; blocks
long compared with the correlation time are treated as independent.
"""

from __future__ import annotations

import math

import numpy as np

from .base import AnalysisBase, BlockAccumulator, DrumGeometry, surface_axes

__all__ = ["TangentialProfile"]


class TangentialProfile(AnalysisBase):
    """Block-averaged TVP and spin profile.

    Parameters
    ----------
    geometry : DrumGeometry
    theta_deg : float
        Angle of repose used for every frame (the time average).
    n_frames : int
        Number of frames that will be passed (to lay out the blocks).
    n_blocks : int
        Blocks for the error estimate (reduced to ``n_frames`` if larger).
    slice_m : float
        Slice thickness (0.5 mm).
    half_width_m : float
        Half-thickness of the slab around the A–B plane (2.5 mm).

    Results
    -------
    r_m, v_t_mps, v_t_err_mps, spin_radps, spin_err_radps, count (arrays over slices),
    count_per_frame, n_blocks, mean_diameter_m.
    """

    def __init__(
        self,
        geometry: DrumGeometry,
        theta_deg: float,
        n_frames: int,
        *,
        n_blocks: int = 10,
        slice_m: float = 0.5e-3,
        half_width_m: float = 2.5e-3,
    ):
        super().__init__(geometry)
        self.theta_deg = float(theta_deg)
        self.n_expected = max(1, int(n_frames))
        self.n_blocks = max(1, min(int(n_blocks), self.n_expected))
        self.slice_m = float(slice_m)
        self.half_width_m = float(half_width_m)

    def _prepare(self):
        R = self.geometry.radius_m
        self.n_half = int(math.ceil(R / self.slice_m))
        self.edges = np.arange(-self.n_half, self.n_half + 1) * self.slice_m
        self.acc = BlockAccumulator(self.n_blocks, 2 * self.n_half, ["v_t", "spin"])
        self.t, self.n = surface_axes(math.radians(self.theta_deg))
        self._dsum = 0.0
        self._dn = 0

    def block_of(self, index: int) -> int:
        return min(index * self.n_blocks // self.n_expected, self.n_blocks - 1)

    def _single_frame(self, index, p, frame):
        half = self.geometry.band_half_length(frame)
        band = np.abs(p.z) <= half if math.isfinite(half) else None
        self.add(index, p.x, p.y, p.vx, p.vy, p.spin, band, float(2.0 * p.radius.sum()), len(p))

    def add(self, index, x, y, vx, vy, spin, band, diameter_sum_m, n_particles) -> None:
        """Add frame ``index`` from its arrays (canonical frame).

        ``band`` is the axial-band mask, or None when the arrays hold only band particles
        (the one-pass cache keeps a superset of the slab, in frame order: the selection
        below then picks the same particles in the same order, so the sums are the same).
        ``diameter_sum_m`` and ``n_particles`` are over the whole frame (mean diameter).
        """
        t, n = self.t, self.n
        u = x * t[0] + y * t[1]
        r = x * n[0] + y * n[1]
        sel = np.abs(u) <= self.half_width_m
        if band is not None:
            sel &= band
        k = np.floor(r[sel] / self.slice_m).astype(np.int64) + self.n_half
        ok = (k >= 0) & (k < 2 * self.n_half)
        vt = (vx * t[0] + vy * t[1])[sel][ok]
        self.acc.add(self.block_of(index), k[ok], v_t=vt, spin=spin[sel][ok])
        self._dsum += diameter_sum_m
        self._dn += n_particles

    def _conclude(self):
        res = self.results
        res.r_m = 0.5 * (self.edges[:-1] + self.edges[1:])
        res.v_t_mps, res.v_t_err_mps = self.acc.result("v_t")
        res.spin_radps, res.spin_err_radps = self.acc.result("spin")
        res.count = self.acc.count.sum(axis=0).astype(np.int64)
        res.count_per_frame = res.count / max(self.n_frames, 1)
        res.n_blocks = self.acc.blocks_with_data()
        res.mean_diameter_m = self._dsum / self._dn if self._dn else math.nan
