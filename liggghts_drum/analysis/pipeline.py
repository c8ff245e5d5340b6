"""The analysis of one run's dumps: :class:`DrumAnalysis` computes, :class:`AnalysisResults` holds.

Writing is :class:`.io.AnalysisFolder`'s (``profile.csv``, ``summary.json``, the other tables),
drawing :mod:`liggghts_drum.plots`' (from the results, never from the dumps); :func:`analyze`
computes and writes, ``liggghts_drum.workflow.analyze_dumps`` also draws, and writes the summary
once, with the figures' names.

One pass over the frames (memory: a few frames plus a bounded per-frame cache):

1. θ(t) (by every definition of :data:`.surface.THETA_DEFINITIONS`; the default decides
   the cut and the profile's A–B line), ω_bed(t) and the band's particle volume for every
   frame → the start-up cut (:mod:`.steady`) and the time-averaged θ; on the way,
   :class:`.cache.SteadyCache` keeps each frame's wall sums and the particles near its A–B
   plane (or, while it is small, the whole band), the last frame's cross-section snapshot is
   kept, :class:`.wall_arc.WallArc` keeps each frame's wall-layer sums along the arc and
   :class:`.wallforce.WallMechanics` each frame's wall-force sums (dumps with the wall-force
   columns only), both averaged from the cut on;
2. over the steady frames only, at that θ: the TVP and spin profile (:mod:`.profiles`) and
   the wall-contact ratios (:mod:`.wall`), replayed from the cache (identical to reading
   the frames again); only when a steady frame's θ is more than the cache's margin from the
   mean, or the cache hit its cap, are the steady frames read a second time
   (``summary["passes"]`` says which).

Before either pass the dumps must be of one run (:func:`one_run`), and every frame goes
through a :class:`~.base.FrameScreen` (steps strictly increasing, the same atoms in every frame:
count, ids, radii, masses; zero-atom frames and files without a frame are skipped, logged and
counted in ``summary["dump_screen"]``); dumps in a run folder must be analysed with its scene's
drum (:func:`one_run`: ``rpm`` and ``drum_diameter_m``).

Then ``r_s``, the fill level and ε (:mod:`.surface`), the two Nakagawa fits with
optimised ``r0`` and the paper's own procedure (``r0 = 29 mm``) (:mod:`.fits`),
Mellmann's μ*_w and the regime label (:mod:`.wall`). ``theta_definitions`` and
``fill_level_definitions`` report the other definitions side by side.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import math
from pathlib import Path

import numpy as np

from .. import physics
from ..errors import InputError
from ..frames import expand_paths
from ..runfolder import DUMPS_DIR, RunFolder
from .base import AnalysisBase, DrumGeometry, FrameScreen, run_many
from .bounds import guard, note_undefined
from .cache import SteadyCache
from .fits import fit_nakagawa, fit_nakagawa_paper
from .io import (
    PROFILE_COLUMNS,
    PROFILE_CSV,
    SUMMARY_JSON,
    TIMESERIES_CSV,
    WALL_ARC_CSV,
    AnalysisFolder,
    jsonable,
    table_columns,
)
from .profiles import TangentialProfile
from .steady import BedRotation, detect_steady, series_mean_error
from .surface import (
    FILL_DEFINITIONS,
    THETA_DEFINITIONS,
    SurfaceAngle,
    fill_level_from_surface,
    passive_solid_fraction,
    surface_radius_from_counts,
)
from .wall import REGIME_RULE, WallContact, classify_regime, mellmann_mu_w_crit
from .wall_arc import WALL_ARC_COLUMNS, WallArc
from .wallforce import WALL_FORCE_COLUMNS, WallMechanics

__all__ = ["AnalysisResults", "DrumAnalysis", "analyze", "one_run"]

log = logging.getLogger(__name__)

#: Where the fill definitions sit in the summary (dotted prefix).
FILL_KEY = "fill_level_definitions."


class _Snapshot(AnalysisBase):
    """Keeps the band particles of the last frame it sees (for the cross-section figure)."""

    def _single_frame(self, index, p, frame):
        self._last = (p, self.geometry.band_half_length(frame), frame.step)

    def _conclude(self):
        if not hasattr(self, "_last"):
            return
        p, half, step = self._last
        if math.isfinite(half):
            p = p.subset(np.abs(p.z) <= half)
        self.results.update(
            step=step, x=p.x, y=p.y, radius=p.radius, band_half_m=half, speed=np.sqrt(p.vx**2 + p.vy**2 + p.vz**2)
        )


def _run_folder_in(here: Path) -> RunFolder | None:
    """The run folder dumps in ``here`` belong to: ``here``, or the one holding it as ``dumps/``."""
    for cand in (here, here.parent) if here.name == DUMPS_DIR else (here,):
        folder = RunFolder(cand)
        if folder.scene_file.exists() or folder.record_file.exists():
            return folder
    return None


def _identity(folder: RunFolder) -> str | None:
    """The scene digest of a run folder: ``scene.toml`` read back, else ``run.json``'s."""
    try:
        scene = folder.saved_scene()
    except InputError:  # unreadable (e.g. written by hand long ago): the record still knows
        scene = None
    if scene is not None:
        return scene.digest()
    return (folder.record() or {}).get("scene_digest")


def one_run(files: list[str], *, rpm: float | None = None, drum_diameter_m: float | None = None) -> dict:
    """Check that ``files`` are the dumps of one run; return where they come from.

    A dump beside a run folder's identity (``scene.toml``/``run.json`` in its folder or in
    the folder holding its ``dumps/``) belongs to that run; all dumps must then belong to the
    same run folder, and ``rpm`` and ``drum_diameter_m``, when given, must be its scene's.
    Dumps outside any run folder are checked by their steps and atoms alone
    (:class:`~.base.FrameScreen`, which also checks the run folder's own dumps).

    Returns
    -------
    dict
        ``run_folder`` (str or None) and ``scene_digest`` (str or None).

    Raises
    ------
    InputError
        Dumps of two run folders, or of a run folder and none, named with their folders; a drum
        speed or diameter other than the run folder's scene's.
    """
    by_folder: dict[str | None, list[str]] = {}
    folders: dict[str | None, RunFolder | None] = {}
    in_dir: dict[Path, RunFolder | None] = {}  # thousands of per-step files share a few folders
    for f in files:
        here = Path(f).resolve().parent
        if here not in in_dir:
            in_dir[here] = _run_folder_in(here)
        folder = in_dir[here]
        key = str(folder.path) if folder else None
        by_folder.setdefault(key, []).append(f)
        folders[key] = folder
    if len(by_folder) > 1:
        parts = []
        for key, fs in by_folder.items():
            what = f"run folder {key} (scene digest {_identity(folders[key]) or '?'})" if key else "no run folder"
            parts.append(f"{len(fs)} from {what}, e.g. {fs[0]}")
        raise InputError(
            "dump",
            by_folder[list(by_folder)[1]][0],
            "the dumps of one run; these are of more than one: " + "; ".join(parts),
        )
    (key,) = by_folder
    if key is None:
        return {"run_folder": None, "scene_digest": None}
    _same_drum(folders[key], rpm=rpm, drum_diameter_m=drum_diameter_m)
    return {"run_folder": key, "scene_digest": _identity(folders[key])}


def _same_drum(folder: RunFolder, **given: float | None) -> None:
    """Refuse a drum speed or diameter other than the run folder's scene's.

    Refused rather than warned about: both are facts of the run, not choices of the analysis, and a
    wrong one gives a wrong rigid-rotation reference (-Ω r), Froude number, wall ratios and regime
    with nothing in the results to show it. A scene that cannot be read back is not checked.
    """
    try:
        scene = folder.saved_scene()
    except InputError:
        return
    if scene is None:
        return
    for key, value in given.items():
        own = {"rpm": scene.drum.rpm, "drum_diameter_m": scene.drum.diameter_m}[key]
        if value is not None and not math.isclose(value, own, rel_tol=1e-6):
            raise InputError(
                key,
                value,
                f"the run's own, {own!r} (drum.{key.removeprefix('drum_')} in {folder.scene_file}): "
                "the dumps are of that run folder",
            )


@dataclasses.dataclass
class AnalysisResults:
    """What :meth:`DrumAnalysis.run` computes; written by :mod:`.io`, drawn by :mod:`liggghts_drum.plots`.

    Attributes
    ----------
    summary : dict
        The summary (``summary.json``'s content before :func:`.io.jsonable`; NaN where undefined).
    tables : dict
        ``{file name: (header, rows)}``: ``timeseries.csv`` always; ``profile.csv`` and
        ``wall_arc.csv`` when the run was averaged.
    snapshot : dict or None
        The last frame's cross-section (``snapshot.npz``'s arrays), when averaged.
    """

    summary: dict
    tables: dict = dataclasses.field(default_factory=dict)
    snapshot: dict | None = None

    def columns(self, name: str) -> dict[str, np.ndarray] | None:
        """Table ``name`` as a reader of its file gets it (:func:`.io.table_columns`), None if not computed."""
        return table_columns(*self.tables[name]) if name in self.tables else None

    def summary_json(self) -> dict:
        """The summary as ``summary.json`` holds it (:func:`.io.jsonable`)."""
        return jsonable(self.summary)


class DrumAnalysis:
    """A drum trajectory analysed the way Third et al. (2010) do, every analysis in one pass.

    MDAnalysis' ``AnalysisBase`` style: the parameters are checked here, :meth:`run` reads the
    frames once (:func:`~.base.run_many` over θ, the bed rotation, the one-pass cache, the
    snapshot, the wall arc and the wall mechanics, the last two keeping per-frame sums until the
    steady cut is known), averages after the cut and returns an :class:`AnalysisResults`. Nothing
    is written: :class:`.io.AnalysisFolder` writes the results, :mod:`liggghts_drum.plots` draws them.

    Parameters
    ----------
    paths : str, path or list
        Dump file(s) or glob(s), ``.gz`` allowed (LIGGGHTS or numpy-engine dumps).
    rpm : float
        Drum speed (> 0 counter-clockwise seen from +axis).
    drum_diameter_m : float
        Inner drum diameter.
    band_m : float or None
        Central axial band (paper: 100 mm); None or a periodic axis: whole length.
    axis, gravity : str
        Drum axis and gravity direction in dump coordinates.
    particle_diameter_m : float, optional
        Needed only if the dump has no ``radius`` column.
    n_blocks : int
        Blocks for the block-averaged standard errors.
    slice_m, half_width_m : float
        Slice thickness (0.5 mm) and half-thickness of the slab around A–B (2.5 mm).
    fit_r_max_m : float, optional
        Upper end of the Nakagawa fit range (default ``R - d``).
    require_steady : bool
        If True (default) a run that never reached a steady state is reported as such
        and not averaged (no ``profile.csv``). If False it is averaged after the cut
        anyway and flagged ``averaged_unsteady``.
    min_frames : int
        Fewer frames than this cannot establish a steady state.
    wall_friction : float, optional
        The wall friction of the simulation; compared with Mellmann's μ*_w when given.
    g_mps2 : float
        Gravity for the Froude number.
    workers : int, optional
        Parser processes for the dumps (:func:`~liggghts_drum.frames.iter_frames`).
    cache_mb : float
        Cap of the one-pass cache (:class:`~.cache.SteadyCache`); beyond it, and at 0, the steady
        frames are read a second time (same results).
    dt_s : float, optional
        The run's timestep: the steady frames' autocorrelation time in seconds (``tau_s``).
    where : str, optional
        The summary's name in the out-of-bounds warnings (:func:`~.bounds.guard`).

    Raises
    ------
    InputError
        Bad parameters, no dump file, dumps of more than one run (two run folders), ``rpm`` or
        ``drum_diameter_m`` other than the run folder's scene's; from :meth:`run`: steps that
        repeat or go back, atoms that change between frames, no frame with atoms left, or a drum
        diameter the particles do not fit in.
    liggghts_drum.frames.DumpError
        An InputError too: a corrupt or unreadable dump (file and line in the message).
    """

    def __init__(
        self,
        paths,
        *,
        rpm: float,
        drum_diameter_m: float,
        band_m: float | None = 0.100,
        axis: str = "z",
        gravity: str = "-y",
        particle_diameter_m: float | None = None,
        n_blocks: int = 10,
        slice_m: float = 0.5e-3,
        half_width_m: float = 2.5e-3,
        fit_r_max_m: float | None = None,
        require_steady: bool = True,
        min_frames: int = 10,
        wall_friction: float | None = None,
        g_mps2: float = 9.81,
        workers: int | None = None,
        cache_mb: float = 256,
        dt_s: float | None = None,
        where: str | None = None,
    ):
        self.geometry = DrumGeometry(
            rpm=rpm,
            diameter_m=drum_diameter_m,
            band_m=band_m,
            axis=axis,
            gravity=gravity,
            particle_diameter_m=particle_diameter_m,
        )
        if not (isinstance(n_blocks, int) and n_blocks >= 2):
            raise InputError("n_blocks", n_blocks, "an integer >= 2")
        if not slice_m > 0 or not half_width_m > 0:
            raise InputError("slice_m/half_width_m", (slice_m, half_width_m), "positive lengths")
        try:
            self.files = expand_paths(paths)
        except FileNotFoundError as exc:
            raise InputError("dump", paths, f"existing dump files or globs ({exc})") from None
        self.origin = one_run(self.files, rpm=rpm, drum_diameter_m=drum_diameter_m)
        self.rpm, self.drum_diameter_m, self.band_m, self.axis, self.gravity = (
            rpm,
            drum_diameter_m,
            band_m,
            axis,
            gravity,
        )
        self.n_blocks, self.slice_m, self.half_width_m = n_blocks, slice_m, half_width_m
        self.fit_r_max_m, self.require_steady, self.min_frames = fit_r_max_m, require_steady, min_frames
        self.wall_friction, self.g_mps2, self.workers = wall_friction, g_mps2, workers
        self.cache_mb, self.dt_s = cache_mb, dt_s
        self.where = where or SUMMARY_JSON
        #: Passes over the dumps the last :meth:`run` made (1, or 2 when the cache did not cover).
        self.passes = 0

    def _frames(self):
        required, optional = self.geometry.columns()
        # the wall forces too, when the dumps have them: the wall arc and mechanics read them
        return self._screen.read(required, (*optional, *WALL_FORCE_COLUMNS), workers=self.workers)

    def run(self) -> AnalysisResults:
        """Read the frames once, average after the steady cut; return the results (nothing written)."""
        geom = self.geometry
        self._screen = FrameScreen(self.files)
        # ---- the pass: time series and the steady cut, and what the averaging needs (cache.py)
        self._surf, self._rot = SurfaceAngle(geom), BedRotation(geom)
        self._cache = SteadyCache(
            geom, self._surf, half_width_m=self.half_width_m, max_bytes=int(self.cache_mb * (1 << 20))
        )
        self._snap = _Snapshot(geom)
        kw = dict(n_blocks=self.n_blocks, mu_wall=self.wall_friction, g_mps2=self.g_mps2)
        self._arc, self._mech = WallArc(geom, **kw), WallMechanics(geom, **kw)
        run_many([self._surf, self._rot, self._cache, self._snap, self._arc, self._mech], self._frames())
        self.passes = 1
        if self._surf.n_frames == 0:
            rep = self._screen.report()
            raise InputError(
                "dump",
                self.files if len(self.files) > 1 else self.files[0],
                f"dumps holding at least one complete frame with atoms ({rep['files']} file(s): "
                f"{rep['n_files_without_frames']} without a complete frame, "
                f"{rep['n_zero_atom_frames']} frame(s) with zero atoms)",
            )
        self._screen.warn()
        try:
            return self._conclude()
        finally:
            self._cache.release()

    def _timeseries(self) -> tuple:
        S = self._surf.results
        names = list(THETA_DEFINITIONS)
        header = ["step", "theta_deg", "omega_bed_radps", "n_particles"] + [f"theta_{k}_deg" for k in names]
        rows = zip(
            S.step.tolist(),
            S.theta_deg.tolist(),
            self._rot.results.omega_bed_radps.tolist(),
            self._rot.results.n_particles.tolist(),
            *[S[f"theta_{k}_deg"].tolist() for k in names],
        )
        return header, list(rows)

    def _conclude(self) -> AnalysisResults:
        geom, surf, n_blocks = self.geometry, self._surf, self.n_blocks
        n_total = surf.n_frames
        out = AnalysisResults(summary={}, tables={TIMESERIES_CSV: self._timeseries()})
        steps, theta = surf.results.step, surf.results.theta_deg
        wbed = self._rot.results.omega_bed_radps
        steady = detect_steady(steps, theta, wbed, geom.omega_radps, min_frames=self.min_frames, dt_s=self.dt_s)
        if steady["steady"] and not steady.get("decorrelated", True):
            log.warning("%s", steady["decorrelation_warning"])
        cut = steady["cut_frames"]
        fr = physics.froude_number(geom.omega_radps, geom.diameter_m, self.g_mps2)
        summary = out.summary
        summary.update(
            {
                "inputs": {
                    "dumps": [str(f) for f in self.files],
                    "rpm": self.rpm,
                    "drum_diameter_m": self.drum_diameter_m,
                    "band_m": self.band_m,
                    "axis": self.axis,
                    "gravity": self.gravity,
                    "slice_m": self.slice_m,
                    "half_width_m": self.half_width_m,
                    "n_blocks_requested": n_blocks,
                },
                "n_frames_total": n_total,
                "dump_screen": {**self._screen.report(), **self.origin},
                "steady": bool(steady["steady"]),
                "steady_from_step": steady["steady_from_step"],
                "steady_decorrelated": steady.get("decorrelated"),
                "steady_detection": steady,
                "froude": fr,
            }
        )
        if not steady["steady"] and self.require_steady:
            summary.update(
                n_frames=0,
                averaged=False,
                regime="not steady",
                note="run never reached a steady state: not averaged (" + steady["reason"] + ")",
            )
            return out

        # ---- time-averaged θ over the kept frames
        theta_mean, theta_err = series_mean_error(theta[cut:], n_blocks)
        if not math.isfinite(theta_mean):
            raise InputError(
                "dump", [str(f) for f in self.files], "frames with a bed large enough to define a free surface"
            )
        n_kept = n_total - cut
        # every θ definition over the same kept frames, with the same block errors
        theta_defs: dict = {}
        for k in THETA_DEFINITIONS:
            m, e = series_mean_error(surf.results[f"theta_{k}_deg"][cut:], n_blocks)
            theta_defs[f"{k}_deg"], theta_defs[f"{k}_err_deg"] = m, e
        theta_defs["methods"] = dict(THETA_DEFINITIONS)

        prof, wall = self._profiles(cut, theta_mean, n_kept)
        summary["passes"] = self.passes
        self._averages(summary, prof, wall, cut, n_kept, steady, fr, theta_mean, theta_err, theta_defs)
        # the wall layer along the arc and its mechanics, over the same steady frames (kept per frame)
        self._mech.conclude(cut)
        mech = self._mech.summary()
        if mech is not None:
            summary["wall_mechanics"] = mech
        self._arc.conclude(cut)
        summary["wall_arc"] = self._arc.summary(theta_deg=theta_mean, eps_deg=summary["segment_half_angle_deg"])
        out.tables[WALL_ARC_CSV] = (WALL_ARC_COLUMNS, self._arc.rows())
        out.tables[PROFILE_CSV] = (PROFILE_COLUMNS, _profile_rows(prof.results))
        for key, why in self._undefined.items():
            note_undefined(summary, key, why)
        out.summary, _ = guard(summary, where=self.where)  # out of bounds: NaN with a reason, warned
        S = self._snap.results
        if S:
            out.snapshot = {
                k: np.asarray(v)
                for k, v in dict(
                    x=S.x,
                    y=S.y,
                    radius=S.radius,
                    speed=S.speed,
                    step=S.step,
                    theta_deg=theta_mean,
                    r_s_m=self._r_s,
                    radius_m=geom.radius_m,
                    mirrored=geom.rpm < 0,
                ).items()
            }
        return out

    def _profiles(self, cut: int, theta_mean: float, n_kept: int) -> tuple[TangentialProfile, WallContact]:
        """The profile and the wall ratios over the kept frames: from the cache, else a second pass."""
        geom = self.geometry
        prof = TangentialProfile(
            geom, theta_mean, n_kept, n_blocks=self.n_blocks, slice_m=self.slice_m, half_width_m=self.half_width_m
        )
        wall = WallContact(geom, n_kept, n_blocks=self.n_blocks)
        if self._cache.covers(cut, theta_mean):
            self._cache.replay(cut, prof, wall)
        else:  # a steady frame's θ too far from the mean for its cached slab, or the cache was full
            log.info("reading the %d steady frames again (%s)", n_kept, self._cache.why_not(cut, theta_mean))
            self._cache.release()
            run_many([prof, wall], itertools.islice(self._frames(), cut, None))
            self.passes = 2
        return prof, wall

    def _averages(self, summary, prof, wall, cut, n_kept, steady, fr, theta_mean, theta_err, theta_defs) -> None:
        """The profile's fits, the fill level, the wall ratios and the regime, into ``summary``."""
        geom, g_mps2 = self.geometry, self.g_mps2
        P = prof.results
        d_mean = P.mean_diameter_m
        R = geom.radius_m
        r_s = self._r_s = surface_radius_from_counts(P.r_m, P.count, d_mean)
        fill, eps = fill_level_from_surface(r_s, R)
        r_max = self.fit_r_max_m if self.fit_r_max_m is not None else R - d_mean
        fits = {
            "omega_fixed": fit_nakagawa(
                P.r_m, P.v_t_mps, P.v_t_err_mps, r_s_m=r_s, r_max_m=r_max, omega_fixed_radps=geom.omega_radps
            ),
            "omega_free": fit_nakagawa(P.r_m, P.v_t_mps, P.v_t_err_mps, r_s_m=r_s, r_max_m=r_max),
            # the paper's own Fig. 4 procedure (r0 = 29 mm by hand): decides claim F4.V_m
            "paper_procedure": fit_nakagawa_paper(P.r_m, P.v_t_mps, P.v_t_err_mps, omega_radps=geom.omega_radps),
        }
        fill_defs, self._undefined = _fill_definitions(
            prof,
            self._surf.results,
            cut,
            self.n_blocks,
            fill=fill,
            r_s=r_s,
            R=R,
            d_mean=d_mean,
            slice_m=self.slice_m,
            half_width_m=self.half_width_m,
        )
        W = wall.results
        mu_crit = mellmann_mu_w_crit(theta_mean, fill, eps, geom.omega_radps, geom.diameter_m, g_mps2)
        regime = classify_regime(
            froude=fr,
            velocity_ratio=W.velocity_ratio,
            velocity_ratio_rigid=W.velocity_ratio_rigid,
            spin_over_omega=W.spin_over_omega,
        )
        nb = P.n_blocks
        band_half = self._snap.results.get("band_half_m", math.inf)
        summary.update(
            {
                "averaged": True,
                "averaged_unsteady": not steady["steady"],
                "n_frames": n_kept,
                "angle_of_repose_deg": theta_mean,
                "angle_of_repose_err_deg": theta_err,
                "angle_of_repose_method": "free-surface line fit per frame (top-layer median heights "
                "in columns across the central 60 % of the chord, iterated), "
                "mean over the steady frames",
                "theta_definitions": theta_defs,
                "r_s_m": r_s,
                "r_s_method": "half of the bulk level of the count profile smoothed over one diameter",
                "fill_level": fill,
                "fill_level_definitions": fill_defs,
                "segment_half_angle_deg": math.degrees(eps) if math.isfinite(eps) else math.nan,
                "mean_particle_diameter_m": d_mean,
                "band_used_m": 2 * band_half if math.isfinite(band_half) else "whole length",
                "nakagawa": fits,
                "wall": dict(W),
                "mellmann_mu_w_crit": mu_crit,
                "regime": regime,
                "regime_rule": REGIME_RULE,
                "errors": (
                    f"block-averaged standard errors over correlated frames: {nb} blocks of "
                    f"~{n_kept / max(nb, 1):.3g} consecutive frames each"
                ),
                "n_blocks": nb,
                "count_meaning": "particle samples per slice summed over the averaged frames",
            }
        )
        if self.wall_friction is not None and math.isfinite(mu_crit):
            summary["wall_friction"] = self.wall_friction
            summary["mellmann_predicts"] = (
                "slipping (mu_w < mu_w*)" if self.wall_friction < mu_crit else "no bed slip (mu_w >= mu_w*)"
            )


def _profile_rows(P) -> list[list]:
    """``profile.csv``'s rows: the slices from the first to the last with a sample."""
    nz = np.flatnonzero(P.count > 0)
    if not len(nz):
        return []
    return [
        [
            float(P.r_m[k]),
            float(P.v_t_mps[k]),
            float(P.v_t_err_mps[k]),
            float(P.spin_radps[k]),
            float(P.spin_err_radps[k]),
            int(P.count[k]),
        ]
        for k in range(nz[0], nz[-1] + 1)
    ]


def analyze(paths, out_dir, **options) -> dict:
    """Analyse a drum trajectory and write the results into ``out_dir``; return the summary.

    :class:`DrumAnalysis` ``(paths, **options).run()`` then :meth:`.io.AnalysisFolder.write`
    (the tables, the snapshot and ``summary.json``, once). No figures: drawing them is
    :mod:`liggghts_drum.plots`' (``liggghts_drum.workflow.analyze_dumps`` composes all three).

    Returns
    -------
    dict
        The summary as ``summary.json`` holds it; see docs/analysis.md.
    """
    folder = AnalysisFolder(out_dir).check()
    results = DrumAnalysis(paths, where=str(folder.summary_file), **options).run()
    folder.write(results)
    return results.summary_json()


def _fill_definitions(
    prof: TangentialProfile,
    S,
    cut: int,
    n_blocks: int,
    *,
    fill: float,
    r_s: float,
    R: float,
    d_mean: float,
    slice_m: float,
    half_width_m: float,
) -> dict:
    """The fill level by the surface and by the particle volume, with the measured packing,
    and ``{summary key: reason}`` for the values the recipe cannot give (NaN).

    ``S`` holds the per-frame band totals of :class:`~.surface.SurfaceAngle`; the solid
    fraction comes from the TVP's per-block slice counts (:func:`~.surface.passive_solid_fraction`).
    """
    vol = S.band_volume_m3[cut:]
    length = float(np.mean(S.band_length_m[cut:]))
    v_mean, v_err = series_mean_error(vol, n_blocks)
    vp = float(np.sum(vol) / max(int(np.sum(S.band_count[cut:])), 1))  # mean particle volume
    drum = math.pi * R**2 * length
    solids, solids_err = v_mean / drum, v_err / drum
    # frames per block, laid out exactly as the profile's blocks
    frames_b = np.bincount([prof.block_of(i) for i in range(prof.n_frames)], minlength=prof.n_blocks)
    phi = passive_solid_fraction(
        prof.results.r_m,
        prof.acc.count,
        frames_b,
        r_s_m=r_s,
        radius_m=R,
        diameter_m=d_mean,
        particle_volume_m3=vp,
        slice_m=slice_m,
        slab_width_m=2.0 * half_width_m,
        band_length_m=length,
    )
    # a value the recipe cannot give is NaN with its reason (bounds.UNDEFINED_KEY in the summary)
    reasons = {FILL_KEY + "passive_solid_fraction": phi["reason"]} if "reason" in phi else {}
    if reasons:
        reasons[FILL_KEY + "from_particle_volume"] = "computed from passive_solid_fraction, which is undefined"
    f_vol = solids / phi["value"] if phi["value"] > 0 else math.nan
    f_vol_err = (
        f_vol * math.hypot(solids_err / solids, phi["err"] / phi["value"])
        if math.isfinite(f_vol) and solids > 0
        else math.nan
    )
    return {
        "from_surface": fill,
        "solids_volume_fraction": solids,
        "solids_volume_fraction_err": solids_err,
        "passive_solid_fraction": phi["value"],
        "passive_solid_fraction_err": phi["err"],
        "passive_r_range_m": phi["r_range_m"],
        "from_particle_volume": f_vol,
        "from_particle_volume_err": f_vol_err,
        "band_length_m": length,
        "mean_particle_volume_m3": vp,
        "methods": dict(FILL_DEFINITIONS),
    }, reasons
