"""What the averaging after the steady cut needs, kept per frame in one pass over the dumps.

The profiles are taken at the time-averaged θ of the steady frames, known only once every
frame has been read. Instead of reading the steady frames a second time, the first pass keeps
per frame (:class:`SteadyCache`):

* the wall-contact sums (:meth:`.wall.WallContact.frame_sums`: they need no θ);
* the band particles (``x, y, vx, vy, spin``, float64, in frame order): all of them while the
  whole bands kept take at most :data:`WHOLE_BAND_SHARE` of ``max_bytes`` (a superset of the
  slab at any θ_mean, so a small run is never read twice); then, and from then on, only those
  within ``half_width + R · δ`` of the A–B plane at the frame's own θ, with ``δ`` =
  ``margin_deg``: turning A–B by ``Δθ`` moves a particle's distance from the plane by at most
  ``ρ |Δθ|``, so for every frame with ``|θ_mean - θ_frame| ≤ δ`` this is a superset of the slab
  at ``θ_mean`` (the whole bands kept so far are cut to these slabs, the memory they would have
  taken);
* the frame's diameter sum and particle count (the mean diameter).

:meth:`SteadyCache.replay` then feeds the steady frames to the profile and wall analyses with
the same numbers in the same order as a second pass would (identical results). When a steady
frame's θ is farther than ``δ`` from the mean (or undefined), or the cache outgrew
``max_bytes``, :meth:`SteadyCache.covers` says no and the caller reads the steady frames again.

Memory: 40 bytes per kept particle. The widened slab (2.5 mm + 50 mm x 3° = 5.1 mm each side in
the paper's drum) holds about a tenth of a 42 % bed, ~4 bytes per dump row per frame, so the
cache stays near 1/30 of a binary dump's size and is capped at ``max_bytes`` (256 MB: about
3,000 base-case frames).
"""

from __future__ import annotations

import math

import numpy as np

from .base import AnalysisBase, DrumGeometry, surface_axes
from .surface import SurfaceAngle
from .wall import WallContact

__all__ = ["SteadyCache", "WHOLE_BAND_SHARE"]

#: The whole band of every frame is kept while it takes at most this share of ``max_bytes``
#: (then covers any θ_mean, so a small run is always read once); beyond, each frame's slab.
WHOLE_BAND_SHARE = 0.125


class SteadyCache(AnalysisBase):
    """Per-frame data for the profiles and the wall ratios (see the module docstring).

    Run it after ``surface`` in the same :func:`~.base.run_many` pass: it reads the θ that
    ``surface`` has just computed for the frame.

    Parameters
    ----------
    geometry : DrumGeometry
    surface : SurfaceAngle
        The pass's θ analysis.
    half_width_m : float
        The profile slab's half-thickness (2.5 mm).
    margin_deg : float
        ``δ``: how far a frame's θ may be from the mean for its cached slab to cover it.
    max_bytes : int
        Stop caching particles beyond this (the caller then makes the second pass).
    """

    def __init__(
        self,
        geometry: DrumGeometry,
        surface: SurfaceAngle,
        *,
        half_width_m: float = 2.5e-3,
        margin_deg: float = 3.0,
        max_bytes: int = 256 << 20,
    ):
        super().__init__(geometry)
        self.surface = surface
        self.half_width_m = float(half_width_m)
        self.margin_deg = float(margin_deg)
        self.max_bytes = int(max_bytes)

    def _prepare(self):
        self._wall = WallContact(self.geometry, 1)
        self._wall._prepare()  # only its frame_sums are used: they do not depend on the blocks
        self._theta: list[float] = []
        self._slab: list[np.ndarray | None] = []
        self._wall_sums: list[tuple | None] = []
        self._dsum: list[float] = []
        self._dn: list[int] = []
        self.nbytes = 0
        self.overflow = False
        self._whole = True  # keeping whole bands (until they pass WHOLE_BAND_SHARE of max_bytes)

    def _single_frame(self, index, p, frame):
        theta_deg = self.surface._theta[-1]
        self._theta.append(theta_deg)
        self._wall_sums.append(self._wall.frame_sums(p, frame))
        self._dsum.append(float(2.0 * p.radius.sum()))
        self._dn.append(len(p))
        slab = None
        if self.max_bytes <= 0:
            self.overflow = True
        if not self.overflow:
            half = self.geometry.band_half_length(frame)
            # the whole band while it is small (any θ_mean, an undefined θ too), else the slab
            idx = np.flatnonzero(np.abs(p.z) <= half) if math.isfinite(half) else np.arange(len(p))
            if self._whole:
                slab = self._take(p, idx)
                if self.nbytes + slab.nbytes > self.max_bytes * WHOLE_BAND_SHARE:
                    self._to_slabs()
                    slab = self._slab_of(slab, theta_deg)
            elif math.isfinite(theta_deg):
                slab = self._slab_of(self._take(p, idx), theta_deg)
            if slab is not None:
                self.nbytes += slab.nbytes
                if self.nbytes > self.max_bytes:
                    self.overflow = True
                    self._slab = [None] * len(self._slab)
                    slab = None
        self._slab.append(slab)

    @staticmethod
    def _take(p, idx) -> np.ndarray:
        out = np.empty((5, len(idx)))
        for row, arr in zip(out, (p.x, p.y, p.vx, p.vy, p.spin)):
            np.take(arr, idx, out=row)
        return out

    def _slab_of(self, band: np.ndarray | None, theta_deg: float) -> np.ndarray | None:
        """The band's particles within reach of the A–B plane at the frame's own θ (None: θ undefined)."""
        if band is None or not math.isfinite(theta_deg):
            return None
        t, _ = surface_axes(math.radians(theta_deg))
        # every centre is within R (1 + 1e-6) of the axis (DrumGeometry.check_fit); 1e-9 m: rounding
        reach = self.half_width_m + self.geometry.radius_m * (1.0 + 1e-6) * math.radians(self.margin_deg) + 1e-9
        return band[:, np.abs(band[0] * t[0] + band[1] * t[1]) <= reach]

    def _to_slabs(self) -> None:
        """Cut the whole bands kept so far down to their slabs (from here on only slabs are kept)."""
        self._whole = False
        self._n_whole = len(self._slab)
        self._slab = [self._slab_of(b, th) for b, th in zip(self._slab, self._theta)]
        self.nbytes = sum(b.nbytes for b in self._slab if b is not None)

    def covers(self, cut: int, theta_mean_deg: float) -> bool:
        """Whether every frame from ``cut`` on can be replayed at ``theta_mean_deg``."""
        if self.overflow or not math.isfinite(theta_mean_deg):
            return False
        if self._whole:
            return True
        limit = self.margin_deg * (1.0 - 1e-9)
        return all(
            s is not None and abs(th - theta_mean_deg) <= limit for th, s in zip(self._theta[cut:], self._slab[cut:])
        )

    def replay(self, cut: int, profile, wall: WallContact) -> None:
        """Run ``profile`` (:class:`~.profiles.TangentialProfile`) and ``wall`` over the
        frames from ``cut`` on, from the cache (call only if :meth:`covers`)."""
        profile._prepare()
        wall._prepare()
        n = len(self._theta) - cut
        for j in range(n):
            i = cut + j
            x, y, vx, vy, spin = self._slab[i]
            profile.add(j, x, y, vx, vy, spin, None, self._dsum[i], self._dn[i])
            if self._wall_sums[i] is not None:
                wall.add_frame(j, self._wall_sums[i])
        profile.n_frames = wall.n_frames = n
        profile._conclude()
        wall._conclude()

    def release(self) -> None:
        """Drop the cached arrays."""
        self._slab, self._wall_sums = [], []

    def why_not(self, cut: int, theta_mean_deg: float) -> str:
        """Why :meth:`covers` is False, in words."""
        if self.overflow:
            return f"the cache passed {self.max_bytes >> 20} MB"
        if not math.isfinite(theta_mean_deg):
            return "the mean θ is undefined"
        bad = [
            i
            for i in range(cut, len(self._theta))
            if self._slab[i] is None or not abs(self._theta[i] - theta_mean_deg) <= self.margin_deg * (1.0 - 1e-9)
        ]
        return (
            f"{len(bad)} steady frame(s) with θ undefined or more than {self.margin_deg:g}° from the "
            f"mean {theta_mean_deg:.2f}°, e.g. frame {bad[0] if bad else '?'}"
        )
