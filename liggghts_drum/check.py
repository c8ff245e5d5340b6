"""``python -m liggghts_drum check [RESULTS_DIR]``: our results against the paper's numbers.

The claims are in ``reference/third2010/values.toml``: each names its source (table, figure,
equation, text), the scene(s) it belongs to (names of ``reference/third2010/paper.toml`` points),
a quantity, a kind of check and a tolerance with its reason. ``check`` finds every run folder
below RESULTS_DIR (a sweep workspace or a folder of run folders: any folder holding ``run.json``),
matches runs to scenes by name or, failing that, by physical parameters (drum, lifters,
particles, contact, gravity and timestep fraction; run length, seed and engine may differ), and
prints one row per claim: claim, paper, ours ± error, verdict.

Verdicts: ``pass``, ``fail``, ``not run`` (no finished run of a scene the claim needs; never a
pass), ``no value`` (the runs exist but do not give the quantity, e.g. not steady, or the
quantity is out of its physical bounds) and ``information`` (a claim with ``role =
"information"``: reported with its rule's verdict in the note, counted apart). The exit status is
1 when any checked claim fails. Each claim names where its tolerance comes from
(``tolerance_source``, :data:`TOLERANCE_SOURCES`).

Quantities
----------
``scene.<section>.<key>``   the run's scene;  ``derived.<key>`` its derived values (run.json);
``derived.dt_over_t_col``   timestep over the smallest pair's collision time;
``summary.<dotted.key>``    ``analysis/summary.json``; the error is the sibling ``<key>_err``
                            (``angle_of_repose_err_deg`` style for keys with a unit suffix);
``summary.wall.slip``       ``1 - velocity_ratio / velocity_ratio_rigid`` (0 for rigid rotation);
``profile.wall_layer_spin_over_omega``  Fig. 8's procedure: the spin profile along A-B in the
                            outermost particle layer (``r >= R - d``), count-weighted, over Omega;
``profile.wall_layer_velocity_ratio``, ``profile.wall_layer_slip``  the TVP figures' procedure: the
                            A-B TVP in the same layer over the wall speed, and ``1 - v_t/(-Omega r)``;
``profile.core_rotation``   mean TVP in the middle third of the bed depth ``[r_s, R]`` over the
                            rigid-rotation speed there: 1 rotating with the drum, 0 at rest;
``profile.second_layer_rigid_fraction``, ``profile.layer_speed_difference``  the second layer from
                            the wall (``R - 2d <= r < R - d``) over rigid rotation, and the outermost
                            layer's fraction minus the second's (Fig. 5's speed difference);
``profile.gradient_ratio_at_r_s``  the TVP's slope over the diameter above r_s over that below it;
``profile.eq1_rms_inside_over_vm``, ``profile.eq1_rms_beyond_over_vm``  RMS residual of the paper's
                            Fig. 4 fit over 7.5 mm < r < 23 mm and 23 mm < r < 29 mm, over V_m;
``profile.negative_spin_min_over_omega``, ``profile.negative_spin_sample_fraction``  over the
                            outermost three layers: the most negative slice of the spin profile over
                            Omega, and the share of samples in slices of negative mean spin (Fig. 8).

Kinds
-----
``value``   ``|ours - paper| <= tol + 2 sigma``;  ``min`` / ``max``: ``ours -/+ sigmas*sigma``
at least / at most ``paper`` for every listed scene; ``between``: ``lo <= ours <= hi``;
``equals``: a label such as the regime; ``trend``: ordered by the scene parameter ``x``, the
change from first to last has the stated direction by more than ``sigmas`` combined errors and no
step goes the other way by more than that; ``compare``: two scenes, ``a > b`` / ``a < b`` by more
than ``sigmas`` combined errors, or ``a ~ b`` within ``tol + 2 sigma``; ``spread``: max - min over
the scenes at least (``relation = ">="``) or at most (``"<="``) ``paper``; ``profiles``: the
whole A-B TVP of every pair of scenes (quantity ``profile.tvp_rms_rel``: the RMS difference over
omega R on the slices both hold below the deeper free surface) at most ``paper`` by ``sigmas``
errors.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import data
from .analysis.bounds import guard
from .analysis.io import AnalysisFolder, read_rows
from .errors import InputError
from .io import read_json
from .physics import rpm_to_radps
from .runfolder import ANALYSIS_DIR, DUMPS_DIR, RESTART_DIR, RUN_JSON, RunFolder
from .scene import Scene, derive, from_dict, load

VALUES = data.values_file()
PAPER = data.paper_sweep()
PROFILE_QUANTITIES = (
    "core_rotation",
    "wall_layer_spin_over_omega",
    "wall_layer_velocity_ratio",
    "wall_layer_slip",
    "second_layer_rigid_fraction",
    "layer_speed_difference",
    "gradient_ratio_at_r_s",
    "eq1_rms_inside_over_vm",
    "eq1_rms_beyond_over_vm",
    "negative_spin_min_over_omega",
    "negative_spin_sample_fraction",
    "tvp_rms_rel",
)
#: Fig. 8's "negative spins ... between the discrete layers": read over the outermost three layers.
NEAR_WALL_LAYERS = 3
KINDS = ("value", "min", "max", "between", "equals", "trend", "compare", "spread", "profiles")
#: Eq. (1)'s good-fit range as the paper states it (Fig. 4: "fits the data well ... 7.5 mm < r < 23 mm"),
#: and the rest of its fit range, up to its r0 = 29 mm.
EQ1_GOOD_FIT_M = (0.0075, 0.023)
EQ1_BEYOND_M = (0.023, 0.029)
#: Where a claim's tolerance comes from: ``tolerance_source = "<category>: <how>"`` in values.toml.
#: ``input`` an input, exact; ``paper`` the precision the paper states; ``figure`` the reading resolution
#: of a figure (and how it was read); ``physics`` a physical argument; ``analysis`` a threshold that is
#: the analysis's own (the regime rule's 0.1 slip, 2 Omega spin) or the project's reading of a word.
TOLERANCE_SOURCES = ("input", "paper", "figure", "physics", "analysis")
#: ``role``: a claim decides (counted among passes and fails); an ``information`` claim is reported
#: with the verdict its rule would give, and counted apart.
ROLES = ("claim", "information")
_UNITS = ("_deg", "_m", "_mps", "_radps", "_s")
_RUN_ONLY = (
    "revolutions",
    "settle_s",
    "dump_interval_s",
    "restart_interval_s",
    "seed",
    "vtk",
    "dump_mesh",
    "thermo_interval_steps",
    "skin_m",
)


# ---- claims ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Claim:
    id: str
    text: str
    source: str
    kind: str
    quantity: str
    scenes: tuple[str, ...]
    reason: str
    paper: Any = None
    tol: float = 0.0
    lo: float | None = None
    hi: float | None = None
    sigmas: float = 0.0
    x: str | None = None
    direction: str | None = None
    relation: str | None = None
    tolerance_source: str = ""
    role: str = "claim"

    @property
    def information(self) -> bool:
        """True for a claim reported for information: decided by its rule, never counted as a pass or fail."""
        return self.role == "information"


def _need(c: dict, key: str, where: str, ok, allowed: str):
    if key not in c:
        raise InputError(f"{where}.{key}", None, allowed)
    if not ok(c[key]):
        raise InputError(f"{where}.{key}", c[key], allowed)
    return c[key]


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def load_claims(path: str | Path = VALUES, known_scenes: set[str] | None = None) -> list[Claim]:
    """Read and validate ``values.toml``; scene names are checked against ``known_scenes``."""
    from .sweep.spec import read_toml

    data = read_toml(path, "--values")
    raw = data.get("claim")
    if not isinstance(raw, list) or not raw:
        raise InputError("claim", raw, "an array of [[claim]] tables")
    claims, ids = [], set()
    for i, c in enumerate(raw):
        w = f"claim[{i}]"
        cid = _need(c, "id", w, lambda v: isinstance(v, str) and v, "a unique identifier")
        if cid in ids:
            raise InputError(f"{w}.id", cid, "an identifier not used by another claim")
        ids.add(cid)
        w = f"claim[{i}] ({cid})"
        kind = _need(c, "kind", w, lambda v: v in KINDS, "one of " + ", ".join(KINDS))
        for key in ("text", "source", "reason", "quantity"):
            _need(c, key, w, lambda v: isinstance(v, str) and v, "a non-empty string")
        if ("scene" in c) == ("scenes" in c):
            raise InputError(f"{w}.scene", c.get("scene"), "exactly one of scene and scenes")
        scenes = (c["scene"],) if "scene" in c else tuple(c["scenes"])
        if not scenes or not all(isinstance(s, str) for s in scenes):
            raise InputError(f"{w}.scenes", c.get("scenes"), "a non-empty list of scene names")
        if known_scenes is not None:
            for s in scenes:
                if s not in known_scenes:
                    raise InputError(f"{w}.scene", s, "a scene of paper.toml or reference/third2010/scenes")
        q = c["quantity"]
        if q.split(".")[0] not in ("scene", "derived", "summary", "profile"):
            raise InputError(
                f"{w}.quantity", q, "scene.*, derived.*, summary.* or profile.<" + ", ".join(PROFILE_QUANTITIES) + ">"
            )
        kw: dict[str, Any] = {}
        if kind in ("value", "min", "max", "spread"):
            kw["paper"] = _need(c, "paper", w, _num, "a number")
        if kind == "equals":
            kw["paper"] = _need(c, "paper", w, lambda v: isinstance(v, (str, bool, int)), "a label")
        if kind == "between":
            kw["lo"] = _need(c, "lo", w, _num, "a number")
            lo = kw["lo"]
            kw["hi"] = _need(c, "hi", w, lambda v, lo=lo: _num(v) and v >= lo, "a number >= lo")
            kw["paper"] = c.get("paper")
        if kind == "trend":
            kw["x"] = _need(c, "x", w, lambda v: isinstance(v, str) and "." in v, "a scene key such as contact.mu_p")
            kw["direction"] = _need(
                c, "direction", w, lambda v: v in ("increasing", "decreasing"), "'increasing' or 'decreasing'"
            )
            if len(scenes) < 2:
                raise InputError(f"{w}.scenes", list(scenes), "at least two scenes")
        if kind == "compare":
            kw["relation"] = _need(c, "relation", w, lambda v: v in (">", "<", "~"), "'>', '<' or '~'")
            if len(scenes) != 2:
                raise InputError(f"{w}.scenes", list(scenes), "exactly two scenes [a, b]")
        if kind == "spread":
            kw["relation"] = _need(c, "relation", w, lambda v: v in (">=", "<="), "'>=' or '<='")
        if kind == "profiles":
            kw["paper"] = _need(c, "paper", w, _num, "the largest RMS TVP difference over omega R")
            if len(scenes) < 2 or q != "profile.tvp_rms_rel":
                raise InputError(f"{w}.scenes", list(scenes), "at least two scenes, quantity profile.tvp_rms_rel")
        if "tol" in c:
            kw["tol"] = float(_need(c, "tol", w, lambda v: _num(v) and v >= 0, "a tolerance >= 0"))
        elif kind == "value" or (kind == "compare" and kw["relation"] == "~"):
            raise InputError(f"{w}.tol", None, "a tolerance >= 0 (with its reason)")
        if "sigmas" in c:
            kw["sigmas"] = float(_need(c, "sigmas", w, lambda v: _num(v) and v >= 0, "a number >= 0"))
        if "tolerance_source" in c:
            kw["tolerance_source"] = _need(
                c,
                "tolerance_source",
                w,
                lambda v: (
                    isinstance(v, str)
                    and v.partition(":")[0].strip() in TOLERANCE_SOURCES
                    and v.partition(":")[2].strip()
                ),
                "'<category>: <how>' with a category of " + ", ".join(TOLERANCE_SOURCES),
            )
        if "role" in c:
            kw["role"] = _need(c, "role", w, lambda v: v in ROLES, "one of " + ", ".join(ROLES))
        claims.append(
            Claim(
                id=cid,
                text=c["text"],
                source=c["source"],
                kind=kind,
                quantity=q,
                scenes=scenes,
                reason=c["reason"],
                **kw,
            )
        )
    return claims


# ---- results ---------------------------------------------------------------------------------------


@dataclass
class Result:
    """One finished run folder, or one published campaign point (``point`` set).

    A published point may have run a reduced model of its paper scene (``model``); claims on the
    inputs (``scene.*``, ``derived.*``, the analysis settings) are then read from ``paper_scene``,
    the scene as the paper states it, and physics claims carry the model's measured bias.
    """

    path: Path
    scene: Scene
    run: dict
    summary: dict | None
    profile: Path | None = None
    _profile_rows: list | None = field(default=None, repr=False)
    point: str | None = None
    paper_scene: Scene | None = None
    model: dict | None = None


#: Quantity prefixes that echo an input (the scene, its derived values, the analysis settings): a
#: claim on them passes by construction and is counted apart from the physics claims.
INPUT_PREFIXES = ("scene.", "derived.", "summary.inputs.", "summary.band_used_m")


def is_input_claim(c: Claim) -> bool:
    """True when the claim echoes an input rather than a simulated result."""
    return c.quantity.startswith(INPUT_PREFIXES)


def physics_key(scene: Scene) -> str:
    """The parameters a claim depends on: everything but run length, output, seed and engine."""
    d = scene.to_dict()
    d.pop("name", None)
    d.pop("engine", None)
    d["run"] = {k: v for k, v in d.get("run", {}).items() if k not in _RUN_ONLY}
    return json.dumps(d, sort_keys=True)


def scan(root: str | Path) -> list[Result]:
    """Every folder below ``root`` whose ``run.json`` says ok (dumps and restarts are not entered)."""
    root = Path(root)
    if not root.is_dir():
        raise InputError("RESULTS_DIR", str(root), "a folder holding run folders (a sweep workspace or runs/)")
    found = []
    for folder, dirs, files in os.walk(root):
        dirs[:] = sorted(
            d
            for d in dirs
            if d not in (DUMPS_DIR, RESTART_DIR, ANALYSIS_DIR, "figures", "slurm") and not d.startswith(".")
        )
        if RUN_JSON not in files:
            continue
        r = result_of(folder)
        if r is not None:
            found.append(r)
    return found


def catalogue(paper: str | Path | None = PAPER) -> dict[str, Scene]:
    """The named scenes claims may refer to: ``paper.toml``'s points and the reference scene files."""
    scenes = {}
    for f in sorted(data.require(data.scenes_dir(), "reference scenes").glob("*.toml")):
        s = load(f)
        scenes[s.name] = s
    if paper is not None and Path(paper) == PAPER:
        data.require(PAPER, "the paper's points (paper.toml)")
    if paper is not None and Path(paper).exists():
        from .sweep.spec import load_sweep

        for p in load_sweep(paper).points:
            scenes[p.scene.name] = p.scene
    return scenes


def match(results: list[Result], scenes: dict[str, Scene]) -> dict[str, list[Result]]:
    """Runs per scene name: same name and physics, else same physics (any name)."""
    by_key: dict[str, list[str]] = {}
    for name, s in scenes.items():
        by_key.setdefault(physics_key(s), []).append(name)
    out: dict[str, list[Result]] = {name: [] for name in scenes}
    for r in results:
        if r.point is not None:  # a published point stands for its paper point, whatever model it ran
            if r.point in out:
                out[r.point].append(r)
            continue
        names = by_key.get(physics_key(r.scene), [])
        for name in names:
            out[name].append(r)
    return out


# ---- quantities ------------------------------------------------------------------------------------


def _dig(d: Any, keys: list[str]) -> Any:
    for k in keys:
        if not isinstance(d, dict) or k not in d:
            return None
        d = d[k]
    return d


def _err_key(leaf: str) -> list[str]:
    keys = [leaf + "_err"]
    for u in _UNITS:
        if leaf.endswith(u):
            keys.append(leaf[: -len(u)] + "_err" + u)
    return keys


def _profile(r: Result) -> list[dict]:
    if r._profile_rows is None:
        r._profile_rows = []
        if r.profile is not None:
            r._profile_rows = read_rows(r.profile)
    return r._profile_rows


def _diameter(r: Result) -> float:
    s = r.summary or {}
    return s.get("mean_particle_diameter_m") if _num(s.get("mean_particle_diameter_m")) else derive(r.scene).d_p_m


def _wall_layer(r: Result, column: str, scale, layer: int = 0) -> tuple[float | None, float]:
    """Count-weighted mean of ``scale(row) * row[column]`` over the A-B profile's outermost layer
    (``R - d <= r <= R``), or the ``layer``-th one inward (``R - (k+1) d <= r < R - k d``), with its
    propagated error (column ``<column minus unit>_err<unit>``)."""
    R = 0.5 * r.scene.drum.diameter_m
    d = _diameter(r)
    lo, hi = R - (layer + 1) * d, R - layer * d
    rows = [
        p
        for p in _profile(r)
        if lo <= p["r_m"]
        and (p["r_m"] <= hi if layer == 0 else p["r_m"] < hi)
        and p["count"] > 0
        and math.isfinite(p[column])
    ]
    if not rows:
        return None, 0.0
    stem, _, unit = column.rpartition("_")
    ecol = f"{stem}_err_{unit}"
    w = sum(p["count"] for p in rows)
    value = sum(p["count"] * scale(p) * p[column] for p in rows) / w
    errs = [p["count"] * scale(p) * p[ecol] for p in rows if math.isfinite(p.get(ecol, math.nan))]
    err = math.sqrt(sum(e * e for e in errs)) / w if errs else 0.0
    return value, abs(err)


def _omega(r: Result) -> float:
    return rpm_to_radps(abs(r.scene.drum.rpm))


def wall_layer_spin(r: Result) -> tuple[float | None, float]:
    """Fig. 8's wall-layer spin: the A-B spin profile over ``R - d <= r <= R``, count-weighted, over Omega.

    Unlike ``summary.wall.spin_over_omega`` (every particle touching the wall in the band, round the
    whole circumference, Figs. 9 and 12), this is the paper's spin profile read at the wall, in the
    2.5 mm slab through A-B at the bottom of the bed.
    """
    om = _omega(r)
    return _wall_layer(r, "spin_radps", lambda p: 1.0 / om)


def wall_layer_velocity_ratio(r: Result) -> tuple[float | None, float]:
    """The TVP read at the wall (A-B, ``R - d <= r <= R``) over the wall speed: ``-v_t / (Omega R)``.

    Rigid rotation gives ``r/R`` (~0.97 for the paper's 3 mm spheres); the paper's TVP figures
    (3, 5, 7, 10, 11) show slip as this layer falling below ``-Omega r``.
    """
    om, R = _omega(r), 0.5 * r.scene.drum.diameter_m
    return _wall_layer(r, "v_t_mps", lambda p: -1.0 / (om * R))


def wall_layer_slip(r: Result) -> tuple[float | None, float]:
    """Slip as the TVP figures show it: ``1 - v_t / (-Omega r)`` in the A-B profile's wall layer.

    0 for rigid rotation. ``summary.wall.slip`` (every wall-touching particle round the
    circumference) reads ~0.05-0.07 even for beds whose TVP meets rigid rotation at the wall: it
    includes the toe and shoulder, where particles leave and rejoin the wall.
    """
    om = _omega(r)
    value, err = _wall_layer(r, "v_t_mps", lambda p: 1.0 / (-om * p["r_m"]))
    return (None, 0.0) if value is None else (1.0 - value, err)


def layer_rigid_fraction(r: Result, layer: int) -> tuple[float | None, float]:
    """The A-B TVP in layer ``layer`` from the wall (0 outermost) over rigid rotation ``-Omega r``: 1 with the drum."""
    om = _omega(r)
    return _wall_layer(r, "v_t_mps", lambda p: 1.0 / (-om * p["r_m"]), layer=layer)


def layer_speed_difference(r: Result) -> tuple[float | None, float]:
    """Fig. 5's "speed difference between the outermost particles and the second layer", read from the TVP:
    the outermost layer's fraction of rigid rotation minus the second layer's (0 for a bed turning with
    the drum, however the layers sit; each layer as :func:`layer_rigid_fraction`)."""
    (a, ea), (b, eb) = layer_rigid_fraction(r, 0), layer_rigid_fraction(r, 1)
    return (None, 0.0) if a is None or b is None else (a - b, math.hypot(ea, eb))


def _slope(rows: list[dict]) -> tuple[float, float] | None:
    """Weighted least-squares slope of ``v_t`` against ``r`` (weights 1/err², error scaled by chi²_red >= 1)."""
    import numpy as np

    rows = [p for p in rows if math.isfinite(p["v_t_mps"]) and p.get("v_t_err_mps", 0) > 0]
    if len(rows) < 3:
        return None
    x = np.array([p["r_m"] for p in rows])
    y = np.array([p["v_t_mps"] for p in rows])
    w = 1.0 / np.array([p["v_t_err_mps"] for p in rows]) ** 2
    A = np.column_stack([np.ones_like(x), x])
    cov = np.linalg.inv(A.T @ (A * w[:, None]))
    b = cov @ (A.T @ (w * y))
    chi2 = float(np.sum(w * (y - A @ b) ** 2)) / (len(rows) - 2)
    return float(b[1]), math.sqrt(float(cov[1, 1]) * max(1.0, chi2))


def gradient_ratio_at_r_s(r: Result) -> tuple[float | None, float]:
    """Fig. 3's "increase in the gradient of the TVP" at the free surface: the TVP's slope over the
    diameter above ``r_s`` (``r_s - d <= r <= r_s``) over its slope over the diameter below
    (``r_s <= r <= r_s + d``); 1 for a gradient that does not change at ``r_s``."""
    s = r.summary or {}
    r_s, d = s.get("r_s_m"), _diameter(r)
    if not _num(r_s):
        return None, 0.0
    rows = [p for p in _profile(r) if p["count"] > 0]
    above = _slope([p for p in rows if r_s - d <= p["r_m"] <= r_s])
    below = _slope([p for p in rows if r_s <= p["r_m"] <= r_s + d])
    if above is None or below is None or below[0] == 0:
        return None, 0.0
    ratio = above[0] / below[0]
    return ratio, abs(ratio) * math.hypot(above[1] / above[0], below[1] / below[0])


def _eq1_rms(r: Result, lo_m: float, hi_m: float) -> tuple[float | None, float]:
    """RMS residual of the paper's own Fig. 4 fit (eq. (1), r0 and V_m of ``nakagawa.paper_procedure``,
    Omega_hat the drum's speed) over ``lo_m < r < hi_m``, over V_m, with its propagated error."""
    from .analysis.fits import nakagawa

    pp = _dig(r.summary or {}, ["nakagawa", "paper_procedure"]) or {}
    vm, r0 = pp.get("vm_mps"), pp.get("r0_m")
    if not (_num(vm) and _num(r0) and vm > 0):
        return None, 0.0
    om = _omega(r)
    rows = [p for p in _profile(r) if lo_m < p["r_m"] < hi_m and p["count"] > 0 and math.isfinite(p["v_t_mps"])]
    if not rows:
        return None, 0.0
    res = [p["v_t_mps"] - float(nakagawa(p["r_m"], r0, vm, om)) for p in rows]
    rms = math.sqrt(sum(x * x for x in res) / len(res))
    errs = [x * p["v_t_err_mps"] for x, p in zip(res, rows) if math.isfinite(p.get("v_t_err_mps", math.nan))]
    err = math.sqrt(sum(e * e for e in errs)) / (len(res) * rms) if rms > 0 and errs else 0.0
    return rms / vm, err / vm


def tvp_rms_rel(a: Result, b: Result) -> tuple[float | None, float]:
    """RMS difference of two runs' A-B TVPs over omega R, on the slices both hold from the deeper of
    their free surfaces to the wall (the whole TVP below the surface), with its propagated error."""
    rs = [x.summary.get("r_s_m") if x.summary else None for x in (a, b)]
    if not all(_num(v) for v in rs):
        return None, 0.0
    R = 0.5 * a.scene.drum.diameter_m
    lo = max(rs)

    def rows(x):
        return {
            round(p["r_m"], 6): p
            for p in _profile(x)
            if lo <= p["r_m"] <= R and p["count"] > 0 and math.isfinite(p["v_t_mps"])
        }

    pa, pb = rows(a), rows(b)
    common = sorted(set(pa) & set(pb))
    if not common:
        return None, 0.0
    wall = _omega(a) * R
    diff = [(pa[k]["v_t_mps"] - pb[k]["v_t_mps"]) / wall for k in common]
    rms = math.sqrt(sum(x * x for x in diff) / len(diff))
    e2 = [
        (x * math.hypot(pa[k].get("v_t_err_mps", 0.0), pb[k].get("v_t_err_mps", 0.0)) / wall) ** 2
        for x, k in zip(diff, common)
        if math.isfinite(pa[k].get("v_t_err_mps", math.nan)) and math.isfinite(pb[k].get("v_t_err_mps", math.nan))
    ]
    err = math.sqrt(sum(e2)) / (len(diff) * rms) if rms > 0 and e2 else 0.0
    return rms, err


def _near_wall_rows(r: Result) -> list[dict]:
    R = 0.5 * r.scene.drum.diameter_m
    lo = R - NEAR_WALL_LAYERS * _diameter(r)
    return [p for p in _profile(r) if lo <= p["r_m"] <= R and p["count"] > 0 and math.isfinite(p["spin_radps"])]


def negative_spin_min(r: Result) -> tuple[float | None, float]:
    """The most negative slice of the A-B spin profile over the outermost three layers, over Omega,
    with its error (Fig. 8: spins against the drum's sense near the wall)."""
    rows = _near_wall_rows(r)
    if not rows:
        return None, 0.0
    p = min(rows, key=lambda p: p["spin_radps"])
    om = _omega(r)
    e = p.get("spin_err_radps", math.nan)
    return p["spin_radps"] / om, (e / om if math.isfinite(e) else 0.0)


def negative_spin_sample_fraction(r: Result) -> tuple[float | None, float]:
    """The share of the outermost three layers' samples in slices whose mean spin is negative: Fig. 8's
    "only a few particles are rotating in this direction" (the slices between the layers)."""
    rows = _near_wall_rows(r)
    total = sum(p["count"] for p in rows)
    if not total:
        return None, 0.0
    neg = sum(p["count"] for p in rows if p["spin_radps"] < 0)
    return neg / total, math.sqrt(neg) / total  # counting error of the samples, correlated: a floor


def core_rotation(r: Result) -> tuple[float | None, float]:
    """Mean TVP over ``-Omega r`` in the middle third of ``[r_s, R]`` (count-weighted)."""
    s = r.summary or {}
    r_s = s.get("r_s_m")
    if not _num(r_s):
        return None, 0.0
    R = 0.5 * r.scene.drum.diameter_m
    omega = _omega(r)
    lo, hi = r_s + (R - r_s) / 3, R - (R - r_s) / 3
    rows = [p for p in _profile(r) if lo <= p["r_m"] <= hi and p["count"] > 0 and math.isfinite(p["v_t_mps"])]
    if not rows:
        return None, 0.0
    w = sum(p["count"] for p in rows)
    ratio = sum(p["count"] * p["v_t_mps"] / (-omega * p["r_m"]) for p in rows) / w
    errs = [p["v_t_err_mps"] / (omega * p["r_m"]) for p in rows if math.isfinite(p["v_t_err_mps"])]
    err = math.sqrt(sum(e * e for e in errs)) / len(errs) if errs else 0.0
    return ratio, err


def quantity(r: Result, q: str) -> tuple[Any, float]:
    """``(value, error)`` of quantity ``q`` for one run (value None when the run does not give it)."""
    ns, _, rest = q.partition(".")
    keys = rest.split(".")
    if r.paper_scene is not None and q.startswith(INPUT_PREFIXES):
        # inputs are the paper scene's, whatever model ran (the model's own are in its record)
        if ns == "scene":
            return _dig(r.paper_scene.to_dict(), keys), 0.0
        if ns == "derived":
            der = derive(r.paper_scene).to_dict()
            if rest == "dt_over_t_col":
                return der["dt_s"] / der["t_col_min_s"], 0.0
            return _dig(der, keys), 0.0
        if q == "summary.band_used_m":
            from .workflow import analysis_band_m

            return analysis_band_m(r.paper_scene), 0.0
    if ns == "scene":
        return _dig(r.scene.to_dict(), keys), 0.0
    if ns == "derived":
        der = r.run.get("derived") or derive(r.scene).to_dict()
        if rest == "dt_over_t_col":
            return der["dt_s"] / der["t_col_min_s"], 0.0
        return _dig(der, keys), 0.0
    if ns == "profile":
        if rest == "core_rotation":
            return core_rotation(r)
        if rest == "wall_layer_spin_over_omega":
            return wall_layer_spin(r)
        if rest == "wall_layer_velocity_ratio":
            return wall_layer_velocity_ratio(r)
        if rest == "wall_layer_slip":
            return wall_layer_slip(r)
        if rest == "second_layer_rigid_fraction":
            return layer_rigid_fraction(r, 1)
        if rest == "layer_speed_difference":
            return layer_speed_difference(r)
        if rest == "gradient_ratio_at_r_s":
            return gradient_ratio_at_r_s(r)
        if rest == "eq1_rms_inside_over_vm":
            return _eq1_rms(r, *EQ1_GOOD_FIT_M)
        if rest == "eq1_rms_beyond_over_vm":
            return _eq1_rms(r, *EQ1_BEYOND_M)
        if rest == "negative_spin_min_over_omega":
            return negative_spin_min(r)
        if rest == "negative_spin_sample_fraction":
            return negative_spin_sample_fraction(r)
        return None, 0.0  # profile.tvp_rms_rel is a pair's (kind "profiles"), not one run's
    s = r.summary
    if s is None:
        return None, 0.0
    if rest == "wall.slip":
        w = s.get("wall") or {}
        vr, rigid = w.get("velocity_ratio"), w.get("velocity_ratio_rigid")
        if not (_num(vr) and _num(rigid) and rigid > 0):
            return None, 0.0
        e = w.get("velocity_ratio_err")
        return 1 - vr / rigid, (e / rigid if _num(e) else 0.0)
    value = _dig(s, keys)
    parent = _dig(s, keys[:-1]) if len(keys) > 1 else s
    err = 0.0
    for k in _err_key(keys[-1]):
        if isinstance(parent, dict) and _num(parent.get(k)):
            err = float(parent[k])
            break
    return value, err


def result_of(folder: str | Path) -> Result | None:
    """A finished run folder (``run.json`` ok) as a :class:`Result`, or None."""
    rf = RunFolder(folder)
    f = Path(folder)
    if not rf.finished():
        return None
    run = rf.record()
    try:
        scene = rf.saved_scene() or from_dict(run.get("scene", {}))
    except InputError:
        return None
    prof = AnalysisFolder(f / ANALYSIS_DIR).profile_file
    summary = read_json(rf.summary_file)
    if summary is not None:  # an older analysis' impossible numbers read NaN with their reason
        summary, _ = guard(summary, where=str(rf.summary_file))
    return Result(f, scene, run, summary, prof if prof.exists() else None)


def claim_quantities(r: Result, claims: list[Claim] | None = None) -> dict[str, list]:
    """``{quantity: [value, error]}`` for every physics quantity the claims use (for study evidence)."""
    claims = claims if claims is not None else load_claims(VALUES)
    out: dict[str, list] = {}
    for c in claims:
        if is_input_claim(c) or c.quantity in out:
            continue
        v, e = quantity(r, c.quantity)
        if v is not None:
            out[c.quantity] = [v, e]
    return out


def combined(results: list[Result], q: str) -> tuple[Any, float, int]:
    """One value per scene from its runs: the mean, with the larger of the propagated and scatter errors."""
    vals = [quantity(r, q) for r in results]
    vals = [(v, e) for v, e in vals if v is not None and (not _num(v) or math.isfinite(v))]
    if not vals:
        return None, 0.0, 0
    if not all(_num(v) for v, _ in vals):
        return vals[0][0], 0.0, len(vals)
    n = len(vals)
    mean = sum(v for v, _ in vals) / n
    prop = math.sqrt(sum(e * e for _, e in vals)) / n
    scatter = math.sqrt(sum((v - mean) ** 2 for v, _ in vals) / (n - 1) / n) if n > 1 else 0.0
    return mean, max(prop, scatter), n


# ---- verdicts --------------------------------------------------------------------------------------


@dataclass
class Row:
    claim: Claim
    paper: str
    ours: str
    verdict: str
    note: str = ""


def _fmt(v: Any, e: float = 0.0) -> str:
    if not _num(v):
        return str(v)
    if e:
        return f"{v:.4g} ± {e:.2g}"
    return f"{v:.6g}"


def _paper_text(c: Claim) -> str:
    if c.kind == "value":
        return f"{_fmt(c.paper)} (tol {c.tol:.2g})"
    if c.kind == "min":
        return f">= {_fmt(c.paper)}"
    if c.kind == "max":
        return f"<= {_fmt(c.paper)}"
    if c.kind == "between":
        return f"[{_fmt(c.lo)}, {_fmt(c.hi)}]"
    if c.kind == "equals":
        return str(c.paper)
    if c.kind == "trend":
        return f"{c.direction} with {c.x.split('.')[-1]}"
    if c.kind == "compare":
        return f"{c.scenes[0]} {c.relation} {c.scenes[1]}" + (f" (tol {c.tol:.2g})" if c.relation == "~" else "")
    if c.kind == "profiles":
        return f"every pair's TVP RMS difference <= {_fmt(c.paper)} ωR"
    return f"spread {c.relation} {_fmt(c.paper)}"


def evaluate(c: Claim, matched: dict[str, list[Result]]) -> Row:
    """The verdict of one claim from the runs matched to its scenes.

    An information claim (``role = "information"``) gets the verdict ``information`` when its rule
    decides, with the rule's verdict in the note: it is reported, never counted as a pass or fail.
    """
    row = _evaluate(c, matched)
    if c.information and row.verdict in ("pass", "fail"):
        note = f"information (by its rule: {row.verdict})" + (f"; {row.note}" if row.note else "")
        return Row(c, row.paper, row.ours, "information", note)
    return row


def _evaluate(c: Claim, matched: dict[str, list[Result]]) -> Row:
    paper = _paper_text(c)
    missing = [s for s in c.scenes if not matched.get(s)]
    if missing:
        note = f"no finished run of {', '.join(missing)}"
        return Row(c, paper, "-", "not run", note)
    if c.kind == "profiles":
        return _evaluate_profiles(c, matched, paper)
    values = {s: combined(matched[s], c.quantity) for s in c.scenes}
    empty = [s for s, (v, _e, _n) in values.items() if v is None]
    if empty:
        return Row(c, paper, "-", "no value", f"{c.quantity} not given by the runs of {', '.join(empty)}")
    runs = sum(n for _v, _e, n in values.values())
    note = f"{runs} run(s)"
    if c.kind == "equals":
        v = [values[s][0] for s in c.scenes]
        ok = all(x == c.paper for x in v)
        return Row(c, paper, ", ".join(map(str, v)), "pass" if ok else "fail", note)
    if any(not _num(v) for v, _e, _n in values.values()):
        return Row(c, paper, "-", "no value", f"{c.quantity} is not a number")
    ours = ", ".join(_fmt(v, e) for v, e, _n in values.values())
    k = c.sigmas
    if c.kind == "value":
        ok = all(abs(v - c.paper) <= c.tol + 2 * e for v, e, _n in values.values())
    elif c.kind == "min":
        ok = all(v - k * e >= c.paper for v, e, _n in values.values())
    elif c.kind == "max":
        ok = all(v + k * e <= c.paper for v, e, _n in values.values())
    elif c.kind == "between":
        ok = all(c.lo <= v <= c.hi for v, e, _n in values.values())
    elif c.kind == "spread":
        vs = [v for v, _e, _n in values.values()]
        spread = max(vs) - min(vs)
        ours = f"spread {_fmt(spread)} ({ours})"
        ok = spread >= c.paper if c.relation == ">=" else spread <= c.paper
    elif c.kind == "compare":
        (a, ea, _), (b, eb, _) = values[c.scenes[0]], values[c.scenes[1]]
        sig = math.hypot(ea, eb)
        ok = {">": a - b > k * sig, "<": b - a > k * sig, "~": abs(a - b) <= c.tol + 2 * sig}[c.relation]
    else:  # trend
        xs = {}
        for s in c.scenes:
            x, _ = quantity(matched[s][0], "scene." + c.x)
            if not _num(x):
                return Row(c, paper, "-", "no value", f"scene key {c.x} is not a number in {s}")
            xs[s] = x
        order = sorted(c.scenes, key=lambda s: xs[s])
        sign = 1 if c.direction == "increasing" else -1
        seq = [values[s] for s in order]
        steps = [(sign * (b[0] - a[0]), math.hypot(a[1], b[1])) for a, b in zip(seq, seq[1:])]
        total = sign * (seq[-1][0] - seq[0][0])
        ok = total > k * math.hypot(seq[0][1], seq[-1][1]) and all(d >= -k * e for d, e in steps)
        ours = ", ".join(f"{_fmt(xs[s])}: {_fmt(values[s][0], values[s][1])}" for s in order)
    return Row(c, paper, ours, "pass" if ok else "fail", note)


def profile_pairs(c: Claim, matched: dict[str, list[Result]]) -> dict[tuple[str, str], tuple[float, float]]:
    """``(a, b) -> (RMS TVP difference over omega R, error)`` for every pair of a ``profiles`` claim's
    scenes (the first run of each), the pairs whose profiles give it."""
    out = {}
    for i, a in enumerate(c.scenes):
        for b in c.scenes[i + 1 :]:
            v, e = tvp_rms_rel(matched[a][0], matched[b][0])
            if v is not None:
                out[(a, b)] = (v, e)
    return out


def _evaluate_profiles(c: Claim, matched: dict[str, list[Result]], paper: str) -> Row:
    """Every pair's TVPs within ``paper`` (RMS over omega R) by ``sigmas`` errors: similar profiles."""
    pairs = profile_pairs(c, matched)
    n_pairs = len(c.scenes) * (len(c.scenes) - 1) // 2
    if len(pairs) < n_pairs:
        return Row(c, paper, "-", "no value", "a pair of profiles without common slices below the surface")
    (a, b), (v, e) = max(pairs.items(), key=lambda kv: kv[1][0] + c.sigmas * kv[1][1])
    ok = all(x + c.sigmas * ex <= c.paper for x, ex in pairs.values())
    ours = f"largest {_fmt(v, e)} ({a} vs {b}; {len(pairs)} pair(s))"
    return Row(c, paper, ours, "pass" if ok else "fail", f"{len(c.scenes)} run(s)")


def check(
    results_dir: str | Path,
    *,
    values: str | Path | None = None,
    paper: str | Path | None = None,
    published: Callable[[Path, dict[str, Scene]], list[Result]] | None = None,
) -> list[Row]:
    """Evaluate every claim of ``values`` against the runs below ``results_dir``.

    ``results_dir`` may hold run folders (any depth) or, with ``published``, be a campaign's results
    store (``reference/third2010/results``: published points, matched to the paper's scenes by
    digest). ``published(results_dir, scenes)``: the published points as results, the store's
    reader given by the layer that owns it (:func:`liggghts_drum.campaign.results.store_results`;
    ``check`` is below the campaign and does not import it).

    Raises
    ------
    InputError
        ``results_dir`` is not a folder, or holds no finished run and no published point.
    """
    scenes = catalogue(paper or PAPER)
    claims = load_claims(values or VALUES, set(scenes))
    results = scan(results_dir) + (published(Path(results_dir), scenes) if published is not None else [])
    if not results:  # "53 not run" would read as a verdict on results that are not there
        raise InputError(
            "RESULTS_DIR",
            str(results_dir),
            f"a folder holding finished run folders or published points; no runs in {results_dir}",
        )
    matched = match(results, scenes)
    return [evaluate(c, matched) for c in claims]


def _clip(s: str, n: int) -> str:
    return s if len(s) <= n else s[: n - 1] + "…"


def format_table(rows: list[Row]) -> str:
    head = ("claim", "source", "paper", "ours ± error", "verdict")
    body = [
        (
            _clip(f"{r.claim.id}: {r.claim.text}", 64),
            _clip(r.claim.source, 18),
            _clip(r.paper, 30),
            _clip(r.ours, 46),
            r.verdict,
        )
        for r in rows
    ]
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(head)]
    line = lambda cells: "  ".join(c.ljust(w) for c, w in zip(cells, widths)).rstrip()  # noqa: E731
    out = [line(head), line(["-" * w for w in widths])] + [line(b) for b in body]
    return "\n".join(out)


def command(
    results_dir: str | Path = "runs",
    *,
    values: str | None = None,
    paper: str | None = None,
    show: str = "all",
    published: Callable[[Path, dict[str, Scene]], list[Result]] | None = None,
) -> int:
    """What ``python -m liggghts_drum check`` does; returns 1 when a checked claim fails.

    ``published``: :func:`check`'s (the command line passes the campaign store's reader).
    """
    rows = check(results_dir, values=values, paper=paper, published=published)
    shown = [
        r
        for r in rows
        if show == "all"
        or (show == "run" and r.verdict in ("pass", "fail"))
        or (show == "fail" and r.verdict == "fail")
    ]
    print(format_table(shown))
    print(f"\n{_tally(rows)}  (results: {results_dir})")
    print(f"physics: {_tally([r for r in rows if not is_input_claim(r.claim) and not r.claim.information])}")
    info = [r for r in rows if r.claim.information]
    if info:
        print(f"information (not counted): {_tally(info)}")
    print(f"inputs: {_tally([r for r in rows if is_input_claim(r.claim)])}")
    return 1 if any(r.verdict == "fail" for r in rows) else 0


def _tally(rows: list[Row]) -> str:
    """``N claims: P pass, F fail, R not run, V no value`` (the summary lines of ``check``)."""
    n = {v: sum(r.verdict == v for r in rows) for v in ("pass", "fail", "not run", "no value", "information")}
    info = f", {n['information']} information" if n["information"] else ""
    return (
        f"{len(rows)} claims: {n['pass']} pass, {n['fail']} fail, {n['not run']} not run, "
        f"{n['no value']} no value{info}"
    )
