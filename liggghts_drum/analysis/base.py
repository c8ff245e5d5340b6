"""Shared machinery: the analysis base class, drum geometry and block averaging.

All analyses work in a *canonical drum frame*: axis ``+z'`` along the drum axis, ``+y'``
against gravity, and ``x'`` mirrored if needed so that the drum always turns
counter-clockwise seen from ``+z'``. The bed is then always lifted on the ``+x'`` side,
the surface normal into the bed is ``n = (sin θ, -cos θ)`` and the downslope direction is
``t = (-cos θ, -sin θ)``; rigid rotation at ``Ω`` gives ``v·t = -Ω r`` with ``r = p·n``
(docs/architecture.md). Spin is the angular velocity about the axis, positive with the
drum.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math
import types
from collections.abc import Iterable, Iterator

import numpy as np

from ..errors import InputError
from ..frames import Frame, iter_frames
from ..frames.bodies import collapse_bodies
from ..physics import rpm_to_radps

__all__ = [
    "AnalysisBase",
    "BlockAccumulator",
    "DrumGeometry",
    "FrameScreen",
    "Particles",
    "Results",
    "block_mean_error",
    "REQUIRED_COLUMNS",
    "OPTIONAL_COLUMNS",
]

log = logging.getLogger(__name__)

REQUIRED_COLUMNS = ("x", "y", "z", "vx", "vy", "vz")
#: Read when present; only the axis component of omega is used (see DrumGeometry.columns).
OPTIONAL_COLUMNS = ("omegax", "omegay", "omegaz", "radius", "mass", "mol")

_AXES = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}


class Results(dict):
    """A dict whose keys are also attributes (``results.theta_deg``)."""

    def __getattr__(self, key):
        try:
            return self[key]
        except KeyError as exc:
            raise AttributeError(key) from exc

    def __setattr__(self, key, value):
        self[key] = value


def _axis_vector(spec: str, key: str) -> np.ndarray:
    s = str(spec).strip().lower()
    sign = -1.0 if s.startswith("-") else 1.0
    name = s.lstrip("+-")
    if name not in _AXES:
        raise InputError(key, spec, "one of x, y, z with an optional sign, e.g. '-y'")
    return sign * _AXES[name]


@dataclasses.dataclass
class Particles:
    """Per-particle arrays in the canonical drum frame (see module docstring).

    Read only: an array may be the frame's own column (:meth:`DrumGeometry.particles` copies
    only what it must turn, negate or make contiguous).
    """

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    vz: np.ndarray
    spin: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    step: int = 0

    def __len__(self) -> int:
        return len(self.x)

    def subset(self, mask: np.ndarray, names: tuple[str, ...] | None = None):
        """The particles where ``mask`` is true; with ``names``, a namespace holding only
        those arrays (cheaper when an analysis needs a few)."""
        if names is not None:
            return types.SimpleNamespace(step=self.step, **{k: getattr(self, k)[mask] for k in names})
        kw = {f.name: getattr(self, f.name)[mask] for f in dataclasses.fields(self) if f.name != "step"}
        return Particles(step=self.step, **kw)


@dataclasses.dataclass(frozen=True)
class DrumGeometry:
    """Drum and frame conventions for one analysis.

    Parameters
    ----------
    rpm : float
        Drum speed; > 0 is counter-clockwise seen from the +axis end.
    diameter_m : float
        Inner drum diameter ``D``.
    band_m : float or None
        Central axial band used for profiles and θ (100 mm in the paper). ``None``, a band
        at least as long as the box along the axis, or a periodic axis use the whole length.
    axis : str
        Drum axis in dump coordinates (``x``, ``y`` or ``z``); the drum is centred on the
        origin.
    gravity : str
        Gravity direction in dump coordinates, e.g. ``-y``; must be perpendicular to the
        axis.
    particle_diameter_m : float or None
        Used when the dump has no ``radius`` column.
    """

    rpm: float
    diameter_m: float
    band_m: float | None = 0.100
    axis: str = "z"
    gravity: str = "-y"
    particle_diameter_m: float | None = None

    def __post_init__(self):
        if not (isinstance(self.rpm, (int, float)) and math.isfinite(self.rpm) and self.rpm != 0):
            raise InputError("rpm", self.rpm, "a finite non-zero number (> 0 is counter-clockwise)")
        if not (isinstance(self.diameter_m, (int, float)) and 0 < self.diameter_m < 100):
            raise InputError("drum_diameter_m", self.diameter_m, "a positive length in metres")
        if self.band_m is not None and not (self.band_m > 0):
            raise InputError("band_m", self.band_m, "a positive length in metres, or None for the whole drum")
        a = _axis_vector(self.axis, "axis")
        g = _axis_vector(self.gravity, "gravity")
        if abs(float(a @ g)) > 0:
            raise InputError("gravity", self.gravity, f"a direction perpendicular to the axis {self.axis!r}")
        if self.particle_diameter_m is not None and not self.particle_diameter_m > 0:
            raise InputError("particle_diameter_m", self.particle_diameter_m, "a positive length")

    # -- derived
    @property
    def radius_m(self) -> float:
        return 0.5 * self.diameter_m

    @property
    def omega_radps(self) -> float:
        """|Ω| in rad/s (the canonical frame always turns counter-clockwise)."""
        return rpm_to_radps(abs(self.rpm))

    @property
    def wall_speed_mps(self) -> float:
        """``ω R``."""
        return self.omega_radps * self.radius_m

    @property
    def sense(self) -> float:
        return 1.0 if self.rpm > 0 else -1.0

    def basis(self) -> np.ndarray:
        """Rows: canonical ``x', y', z'`` in dump coordinates (x' mirrored for rpm < 0)."""
        return _basis(self.axis, self.gravity, self.sense).copy()

    def axis_index(self) -> int:
        return "xyz".index(self.axis.strip().lstrip("+-").lower())

    def columns(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """``(required, optional)`` dump columns the analysis reads (parsing fewer is faster)."""
        return REQUIRED_COLUMNS, (f"omega{self.axis.strip().lstrip('+-').lower()}", "radius", "mass", "mol")

    def band_half_length(self, frame: Frame) -> float:
        """Half-length of the axial band for this frame (``inf`` = whole drum)."""
        k = self.axis_index()
        if self.band_m is None or frame.periodic(k):
            return math.inf
        if self.band_m >= frame.box[k, 1] - frame.box[k, 0]:
            return math.inf
        return 0.5 * self.band_m

    def particles(self, frame: Frame) -> Particles:
        """Canonical-frame particles of ``frame`` (clumps collapsed into bodies).

        Raises
        ------
        InputError
            A required column is missing, or the particles do not fit in the drum
            (:meth:`check_fit`).
        """
        frame = collapse_bodies(frame)
        missing = [c for c in REQUIRED_COLUMNS if c not in frame]
        if missing:
            raise InputError(
                "dump columns",
                frame.names,
                f"a dump with {', '.join(REQUIRED_COLUMNS)} (missing {', '.join(missing)}) in {frame.source}",
            )
        M = self.basis()
        # contiguous arrays: every analysis reads them, and a strided view of a row-major frame
        # makes each read touch the whole frame (measured: 2x the time downstream); the frame's
        # own columns where they are contiguous already (binary and text readers): no copy.
        # v_z as it is (read once, for the last frame's figure)
        x, y, z = _rotate(M, frame["x"], frame["y"], frame["z"], copy=None)
        vx, vy = _rotate(M, frame["vx"], frame["vy"], frame["vz"], rows=(0, 1), copy=None)
        (vz,) = _rotate(M, frame["vx"], frame["vy"], frame["vz"], rows=(2,), copy=False)
        n = len(x)
        w_axis = "omega" + "xyz"[self.axis_index()]
        if w_axis in frame:
            # M[2] is the axis unit vector (±), so only that omega component matters; an
            # angular velocity is a pseudovector: the mirror (rpm < 0) flips it once more
            # (one product by the ±1 sign, none for +1: the same numbers as two)
            sign = M[2][self.axis_index()] * self.sense
            spin = _contiguous(frame[w_axis]) if sign == 1.0 else frame[w_axis] * sign
        else:
            spin = np.full(n, np.nan)
        if "radius" in frame:
            radius = _contiguous(frame["radius"])
        elif self.particle_diameter_m is not None:
            radius = np.full(n, 0.5 * self.particle_diameter_m)
        else:
            raise InputError("particle_diameter_m", None, f"a particle diameter: {frame.source} has no 'radius' column")
        mass = _contiguous(frame["mass"]) if "mass" in frame else radius**3
        p = Particles(x=x, y=y, z=z, vx=vx, vy=vy, vz=vz, spin=spin, radius=radius, mass=mass, step=frame.step)
        self.check_fit(p, frame)
        return p

    def check_fit(self, p: Particles, frame: Frame) -> None:
        """Refuse a drum the particles do not fit in: a centre farther from the axis than ``R``.

        A particle pressed into the wall overlaps it by a small fraction of its radius, so a
        centre beyond ``R`` (the particle more than its radius outside the drum) means the
        diameter, or the axis, is not the run's.

        Raises
        ------
        InputError
            Naming ``drum_diameter_m``, its value, and the diameter the particles need.
        """
        if not len(p):
            return
        r2 = p.x * p.x
        r2 += p.y * p.y  # squared: ~3x cheaper than np.hypot, a small cost per frame
        k = int(np.argmax(r2))
        R = self.radius_m
        if r2[k] <= (R * (1.0 + 1e-6)) ** 2:  # dumps round to a few digits
            return
        rho = np.sqrt(r2)
        need = 2.0 * float(np.max(rho + p.radius))
        raise InputError(
            "drum_diameter_m",
            self.diameter_m,
            f"a diameter the particles fit in: at step {frame.step} ({frame.where}) "
            f"a particle centre is {1e3 * rho[k]:.4g} mm from the {self.axis} axis, beyond "
            f"R = {1e3 * R:.4g} mm (particle radius {1e3 * p.radius[k]:.3g} mm); these particles "
            f"need D >= {need:.4g} m (check --drum-diameter-m and --axis)",
        )


@functools.lru_cache(maxsize=64)
def _basis(axis: str, gravity: str, sense: float) -> np.ndarray:
    """:meth:`DrumGeometry.basis`, computed once per drum (a few microseconds a frame otherwise)."""
    ez = _axis_vector(axis, "axis")
    ey = -_axis_vector(gravity, "gravity")
    ex = np.cross(ey, ez) * sense
    return np.vstack([ex, ey, ez])


def _rotate(
    M: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray, *, rows=(0, 1, 2), copy: bool | None = True
) -> tuple[np.ndarray, ...]:
    """Rows ``rows`` of ``M @ (a, b, c)``.

    For a signed permutation (axes along x, y, z: every scene) by picking and negating
    columns: the same numbers without the stacking and the product (a fifth of a frame's
    analysis time). A kept-sign column is copied with ``copy=True``, returned as it is (as
    float) with ``copy=False`` (possibly a strided view), and with ``copy=None`` copied only
    if it is not contiguous (:func:`_contiguous`).
    """
    perm = _signed_permutation(M.tobytes())
    cols = (a, b, c)
    if perm is not None:
        out = []
        for i in rows:
            j, sign = perm[i]
            if sign < 0:
                out.append(np.negative(cols[j], dtype=float))
            elif copy is None:
                out.append(_contiguous(cols[j]))
            else:
                out.append(np.array(cols[j], dtype=float) if copy else np.asarray(cols[j], dtype=float))
        return tuple(out)
    full = M @ np.vstack(cols)
    return tuple(full[i] for i in rows)


def _contiguous(a: np.ndarray) -> np.ndarray:
    """``a`` as contiguous float64: ``a`` itself if it is already (then shared with the frame, so
    the analyses treat :class:`Particles` arrays as read only), else a copy."""
    a = np.asarray(a, dtype=float)
    return a if a.flags.c_contiguous else a.copy()


@functools.lru_cache(maxsize=64)
def _signed_permutation(basis: bytes) -> tuple[tuple[int, float], ...] | None:
    """``((column, sign), ...)`` per row of a 3x3 float64 basis (given as its bytes) that is a
    signed permutation, else None; decided once per basis (~0.1 ms a call otherwise)."""
    M = np.frombuffer(basis, dtype=float).reshape(3, 3)
    if not (np.all(np.isin(M, (-1.0, 0.0, 1.0))) and np.all(np.count_nonzero(M, axis=1) == 1)):
        return None
    return tuple((int(np.flatnonzero(row)[0]), float(row[np.flatnonzero(row)[0]])) for row in M)


def surface_axes(theta_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """``(t, n)``: downslope unit vector and unit normal into the bed (canonical x', y')."""
    c, s = math.cos(theta_rad), math.sin(theta_rad)
    return np.array([-c, -s]), np.array([s, -c])


# --------------------------------------------------------------------------- blocks


def block_mean_error(sums: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and block-averaged standard error from per-block sums and counts.

    Parameters
    ----------
    sums, counts : ndarray, shape (n_blocks, n_bins)
        Per block, the sum of the samples and their number.

    Returns
    -------
    mean, err, n_blocks_used : ndarray, shape (n_bins,)
        ``mean = Σ sums / Σ counts``; ``err`` is the standard error of that ratio
        estimated from the scatter of the block means (frames within a block are
        correlated, blocks are treated as independent):
        ``err² = B/(B-1) Σ_b (N_b/N)² (m_b - mean)²`` over the ``B`` blocks with data,
        which is ``std(m_b)/sqrt(B)`` for equal blocks. NaN where fewer than 2 blocks
        have data.
    """
    sums = np.asarray(sums, float)
    counts = np.asarray(counts, float)
    total = counts.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = sums.sum(axis=0) / total
        mb = sums / counts
        has = counts > 0
        B = has.sum(axis=0)
        w = counts / total
        dev = np.where(has, w * (mb - mean), 0.0)
        var = (dev**2).sum(axis=0) * B / (B - 1)
    err = np.where(B >= 2, np.sqrt(var), np.nan)
    mean = np.where(total > 0, mean, np.nan)
    return mean, err, B


class BlockAccumulator:
    """Per-block, per-bin sums of several quantities, for block-averaged errors.

    Parameters
    ----------
    n_blocks, n_bins : int
    names : iterable of str
        Quantities to accumulate; each sample adds to every quantity of its bin.
    """

    def __init__(self, n_blocks: int, n_bins: int, names: Iterable[str]):
        self.n_blocks, self.n_bins = int(n_blocks), int(n_bins)
        self.names = list(names)
        self.count = np.zeros((self.n_blocks, self.n_bins))
        # a quantity may be undefined for some samples (NaN spin), so it keeps its own count
        self.sums = {k: np.zeros((self.n_blocks, self.n_bins)) for k in self.names}
        self.counts = {k: np.zeros((self.n_blocks, self.n_bins)) for k in self.names}

    def add(self, block: int, bins: np.ndarray, **values: np.ndarray) -> None:
        """Add samples falling in ``bins`` (ints in ``[0, n_bins)``) to ``block``."""
        self.add_sums(block, self.frame_sums(bins, **values))

    def frame_sums(self, bins: np.ndarray, **values: np.ndarray) -> tuple:
        """One frame's per-bin count, sums and counts, to :meth:`add_sums` later (a frame
        binned before its block is known: the same numbers, added in the same order)."""
        nb = self.n_bins
        out = [np.bincount(bins, minlength=nb)[:nb]]
        for k in self.names:
            v = np.asarray(values[k], float)
            ok = np.isfinite(v)
            out.append(np.bincount(bins[ok], weights=v[ok], minlength=nb)[:nb])
            out.append(np.bincount(bins[ok], minlength=nb)[:nb])
        return tuple(out)

    def add_sums(self, block: int, sums: tuple) -> None:
        """Add one frame's :meth:`frame_sums` to ``block``."""
        self.count[block] += sums[0]
        for j, k in enumerate(self.names):
            self.sums[k][block] += sums[1 + 2 * j]
            self.counts[k][block] += sums[2 + 2 * j]

    def result(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """``(mean, err)`` per bin of ``name``."""
        mean, err, _ = block_mean_error(self.sums[name], self.counts[name])
        return mean, err

    def blocks_with_data(self) -> int:
        return int((self.count.sum(axis=1) > 0).sum())


# --------------------------------------------------------------------------- base class


class AnalysisBase:
    """Base of every per-frame analysis (MDAnalysis ``AnalysisBase`` style).

    Subclasses implement ``_prepare()``, ``_single_frame(frame_index, particles, frame)``
    and ``_conclude()``, and put their output in ``self.results``. ``run`` drives them
    over an iterable of :class:`~liggghts_drum.frames.Frame` objects, converting each to
    canonical :class:`Particles` through ``self.geometry`` once.
    """

    def __init__(self, geometry: DrumGeometry):
        self.geometry = geometry
        self.results = Results()
        self.n_frames = 0

    def _prepare(self) -> None:
        pass

    def _single_frame(self, index: int, particles: Particles, frame: Frame) -> None:
        raise NotImplementedError

    def _conclude(self) -> None:
        pass

    def run(self, frames: Iterable[Frame]) -> AnalysisBase:
        """Run over ``frames`` and return ``self`` (results in ``self.results``)."""
        self._prepare()
        i = 0
        for i, fr in enumerate(frames):
            self._single_frame(i, self.geometry.particles(fr), fr)
            self.n_frames = i + 1
        self._conclude()
        return self


class FrameScreen:
    """The frames of one run that the analyses see: in step order, of one set of atoms, without empty frames.

    Call it on a frame iterator, or read through :meth:`read` (once per pass; each call starts
    afresh and gives the same frames). The owner of "these frames are of one run", for every
    pass over dumps:

    * steps must increase strictly across all frames and files: a step that repeats or goes
      back means dumps of two runs were mixed;
    * the box and the atoms are the run's identity, which loose dumps carry too: every frame with
      atoms has the same box and boundary flags, the same atom count, the same atom ids and, per
      id, the same :data:`IDENTITY_COLUMNS` values (radius, mass) as the frame before it (dumps of
      two runs interleaved by step: another drum, 300 and 290 atoms, two size distributions). No
      run of this package changes its box or its atoms while it dumps (lost atoms stop it), so a
      change is refused, naming the two frames.

    Frames with zero atoms are skipped and counted; :attr:`files_without_frames` lists the
    files that gave no complete frame (empty, or only a truncated one).

    Parameters
    ----------
    files : sequence of str
        The dump files, in the order they are read.
    """

    def __init__(self, files: Iterable[str]):
        self.files = [str(f) for f in files]
        self._reset()

    def _reset(self) -> None:
        self.n_frames = 0  # frames passed on
        self.zero_atom_steps: list[int] = []
        self._sources: set[str] = set()

    def read(
        self, columns: Iterable[str], optional: Iterable[str] = (), *, workers: int | None = None
    ) -> Iterator[Frame]:
        """The screened frames of :attr:`files`, with ``columns`` (required) and ``optional`` parsed.

        The identity columns (atom ids and :data:`IDENTITY_COLUMNS`) are parsed too, when the dumps
        have them, so that the identity check sees them whatever the analysis reads.
        """
        optional = tuple(dict.fromkeys((*optional, "id", *IDENTITY_COLUMNS)))
        return self(iter_frames(self.files, columns=tuple(columns), optional=optional, workers=workers))

    def __call__(self, frames: Iterable[Frame]) -> Iterator[Frame]:
        self._reset()
        last: Frame | None = None
        atoms: _Atoms | None = None  # the last frame with atoms: the identity the next one must keep
        for fr in frames:
            if last is not None and fr.step <= last.step:
                how = "repeats" if fr.step == last.step else "goes back from"
                raise InputError(
                    "dump",
                    fr.source,
                    f"frames of one run, steps increasing: step {fr.step} ({fr.where}) "
                    f"{how} step {last.step} ({last.where}), so these are dumps "
                    "of more than one run mixed; give the dumps of one run",
                )
            last = fr
            self._sources.add(fr.source)
            if fr.natoms == 0:
                self.zero_atom_steps.append(fr.step)
                continue
            atoms = _Atoms(fr) if atoms is None else _same_atoms(atoms, fr)
            self.n_frames += 1
            yield fr

    @property
    def files_without_frames(self) -> list[str]:
        """Files that gave no complete frame (valid only once a pass has ended)."""
        return [f for f in self.files if f not in self._sources]

    def report(self) -> dict:
        """Counts for the summary."""
        return {
            "files": len(self.files),
            "files_without_frames": self.files_without_frames,
            "n_files_without_frames": len(self.files_without_frames),
            "n_zero_atom_frames": len(self.zero_atom_steps),
            "zero_atom_steps": self.zero_atom_steps[:20],
            "n_frames_used": self.n_frames,
        }

    def warn(self) -> None:
        """Log what was skipped (a warning each for empty files and zero-atom frames)."""
        empty = self.files_without_frames
        if empty:
            shown = ", ".join(empty[:5]) + (f" and {len(empty) - 5} more" if len(empty) > 5 else "")
            log.warning("%d of %d dump files hold no complete frame (skipped): %s", len(empty), len(self.files), shown)
        if self.zero_atom_steps:
            z = self.zero_atom_steps
            log.warning(
                "%d frame(s) with zero atoms skipped (steps %s%s)",
                len(z),
                ", ".join(map(str, z[:5])),
                ", ..." if len(z) > 5 else "",
            )


#: Per-atom columns fixed for the whole of a run (with the atom ids and count: its identity in the dumps).
IDENTITY_COLUMNS = ("radius", "mass")
#: Relative difference beyond which an identity value changed: text dumps carry 6 significant
#: digits (LIGGGHTS' %g), binary ones all 17, so one run's frames in both formats still agree.
_IDENTITY_RTOL = 1e-5


class _Atoms:
    """One frame's atoms for :func:`_same_atoms`, with the rows sorted by id once, when needed."""

    def __init__(self, frame: Frame):
        self.frame = frame
        self._by_id: dict | None = None

    def by_id(self) -> dict:
        """``id`` and the :data:`IDENTITY_COLUMNS` the frame has, in id order (values sorted without ids)."""
        if self._by_id is None:
            fr = self.frame
            if "id" in fr:
                order = np.argsort(fr["id"])  # ids are unique: no stability needed
                self._by_id = {c: fr[c][order] for c in ("id", *IDENTITY_COLUMNS) if c in fr}
            else:
                self._by_id = {c: np.sort(fr[c]) for c in IDENTITY_COLUMNS if c in fr}
        return self._by_id


def _same_atoms(prev: _Atoms, b: Frame) -> _Atoms:
    """Refuse frame ``b`` unless it is of the run of ``prev``: box, atom count, ids, radius and mass per id.

    Rows may come in any order (LIGGGHTS writes them by rank); they are matched by id, or, in dumps
    without ids, the values are compared as sorted sets. Returns ``b``'s atoms, the next reference
    (so each frame's rows are sorted at most once).
    """
    a, atoms = prev.frame, _Atoms(b)

    def refuse(in_b: str, in_a: str) -> None:
        raise InputError(
            "dump",
            b.source,
            f"frames of one run, the same atoms in each: step {b.step} ({b.where}) has {in_b}, step "
            f"{a.step} ({a.where}) {in_a}, so these are dumps of more than one run mixed; give the dumps of one run",
        )

    if tuple(a.boundary) != tuple(b.boundary) or not np.allclose(a.box, b.box, rtol=_IDENTITY_RTOL, atol=0.0):
        box = lambda fr: f"box {np.round(fr.box, 6).tolist()} {' '.join(fr.boundary)}"  # noqa: E731
        refuse(box(b), box(a))  # both engines keep the box of a run fixed: another drum, or another engine
    if a.natoms != b.natoms:
        refuse(f"{b.natoms} atoms", f"{a.natoms}")
    ids = "id" in a and "id" in b
    if ids and np.array_equal(a["id"], b["id"]):
        va, vb = a.columns, b.columns  # the usual case (one rank): the same rows in the same order
    else:
        va, vb = prev.by_id(), atoms.by_id()
        if ids and not np.array_equal(va["id"], vb["id"]):
            k = int(np.flatnonzero(va["id"] != vb["id"])[0])
            refuse(f"atom id {int(vb['id'][k])}", f"id {int(va['id'][k])} in its place")
    for col in IDENTITY_COLUMNS:
        if col not in a or col not in b or np.array_equal(va[col], vb[col]):
            continue
        bad = ~np.isclose(va[col], vb[col], rtol=_IDENTITY_RTOL, atol=0.0)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            who = f"atom id {int(vb['id'][k])}" if ids else "an atom (by sorted value)"
            refuse(f"{col} {vb[col][k]:.6g} for {who}", f"{va[col][k]:.6g}")
    return atoms


def run_many(analyses: list[AnalysisBase], frames: Iterable[Frame]) -> None:
    """Run several analyses in one pass over ``frames`` (one parse, one conversion)."""
    for a in analyses:
        a._prepare()
    geom = analyses[0].geometry
    for i, fr in enumerate(frames):
        p = geom.particles(fr)
        for a in analyses:
            a._single_frame(i, p, fr)
            a.n_frames = i + 1
    for a in analyses:
        a._conclude()
