"""The scene: frozen dataclasses loaded from TOML, validated on load, with derived values.

A scene file has six tables, each a dataclass below (all SI, unit in the key's name)::

    name = "base"
    [drum]       diameter_m, length_m, rpm, wall, facets, curvature_deg, end_caps, mu_wall
    [lifters]    enabled, spacing_dp, diameter_m
    [particles]  count | fill_level, diameter_m, d_min_ratio, d_max_ratio, density_kgpm3,
                 shape, db_ratio, equal_volume_diameter_m, packing_fraction
    [contact]    kn_npm, kt_npm, eta_n, eta_t, mu_p
    [run]        gravity_mps2, dt_fraction, settle_s, revolutions, dump_interval_s,
                 restart_interval_s, seed, skin_m, vtk, dump_mesh, thermo_interval_steps,
                 wall_forces
    [engine]     name ("liggghts" | "numpy"), integrator, contact_law, np

Every bad value raises :class:`~liggghts_drum.errors.InputError` naming the dotted key, the value
and what is allowed; unknown keys are rejected with a "did you mean" where one is close.
:func:`derive` computes everything that follows from a scene (pair stiffnesses, LIGGGHTS gammas,
collision time, timestep, particle count ↔ fill level, step counts) in one place, so the deck, the
numpy engine and ``run.json`` all see the same numbers.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import hashlib
import json
import math
import tomllib
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from . import physics
from .errors import InputError

#: LIGGGHTS 3.8 reads ``run N upto``, ``thermo N``, ``dump ... N`` and ``restart N`` as 32-bit ints:
#: N = 2^31 stops it with "Invalid run command upto value", "Illegal thermo command" or "Invalid dump
#: frequency" (measured with the Debian binary), after the deck is written and the solver launched.
MAX_STEPS = 2**31 - 1
#: A restart file is the whole state and every one is kept (LIGGGHTS' ``restart N file.*``, the
#: numpy engine's ``state.<step>.npz``): a restart every step writes hundreds of MB in seconds. So
#: restarts are at least this many steps apart ...
MIN_RESTART_STEPS = 100
#: ... and at most this many in one run.
MAX_RESTART_FILES = 1000


def _check(ok: Callable[[Any], bool], allowed: str) -> dict:
    return {"ok": ok, "allowed": allowed}


_POS = _check(lambda v: v > 0 and math.isfinite(v), "a positive finite number")
_NONNEG = _check(lambda v: v >= 0 and math.isfinite(v), "a finite number >= 0")
_FRICTION = _check(lambda v: 0 <= v <= 10, "a friction coefficient in [0, 10]")
_DAMPING = _check(lambda v: 0 <= v < 1, "a damping ratio in [0, 1) (underdamped contact)")


# Neighbour skin over d_p when the scene gives none. The skin changes only when LIGGGHTS rebuilds its
# lists, never the equations of motion; 0.2 d_p was the fastest or within a few per cent of it on
# every campaign family (benchmarks/bench_neighbour.py, benchmarks/README.md); 0.5 d_p was 1-12 %
# slower (median 8 %).
SKIN_DP = 0.2


@dataclass(frozen=True)
class Drum:
    """The rotating cylinder. Axis +z through the origin, spanning ``-L/2 .. L/2``."""

    diameter_m: float = field(default=0.100, metadata=_POS)
    length_m: float = field(default=0.152, metadata=_POS)
    rpm: float = field(
        default=10.0,
        metadata=_check(
            lambda v: math.isfinite(v) and v != 0 and abs(v) <= 1000,
            "a non-zero rotation speed in rpm, |rpm| <= 1000 (positive is counter-clockwise seen from +z)",
        ),
    )
    wall: str = field(
        default="primitive",
        metadata=_check(
            lambda v: v in ("mesh", "primitive"), "'mesh' (STL, faceted) or 'primitive' (smooth zcylinder)"
        ),
    )
    facets: int = field(
        default=120,
        metadata=_check(lambda v: 12 <= v <= 20000, "an integer number of facets around the circumference, 12..20000"),
    )
    curvature_deg: float | None = field(
        default=None,
        metadata=_check(
            lambda v: v is None or 0 < v <= 60,
            "an angle in degrees in (0, 60] above the facet angle 360/facets (default: 1.5 x that angle)",
        ),
    )
    end_caps: str = field(
        default="flat",
        metadata=_check(
            lambda v: v in ("flat", "periodic"), "'flat' (frictionless end plates) or 'periodic' (axial slice)"
        ),
    )
    mu_wall: float | None = field(
        default=None,
        metadata=_check(
            lambda v: v is None or 0 <= v <= 10, "a friction coefficient in [0, 10] (default: contact.mu_p)"
        ),
    )


@dataclass(frozen=True)
class Lifters:
    """Lines of spheres along the wall, centres at D/2 so half of each protrudes (paper §4)."""

    enabled: bool = field(default=False, metadata=_check(lambda v: isinstance(v, bool), "true or false"))
    spacing_dp: float = field(
        default=5.0,
        metadata=_check(
            lambda v: 1.0 <= v <= 1000, "centre-to-centre spacing around the circumference in particle diameters, >= 1"
        ),
    )
    diameter_m: float | None = field(
        default=None,
        metadata=_check(
            lambda v: v is None or (v > 0 and math.isfinite(v)), "a positive diameter (default: particles.diameter_m)"
        ),
    )


@dataclass(frozen=True)
class Particles:
    """The granular material: spheres, or two touching spheres d_p and d_b (paper Fig. 2)."""

    count: int | None = field(
        default=None,
        metadata=_check(
            lambda v: v is None or (isinstance(v, int) and v > 0), "a positive integer (or give fill_level)"
        ),
    )
    fill_level: float | None = field(
        default=None, metadata=_check(lambda v: v is None or 0 < v < 0.9, "a fill fraction in (0, 0.9) (or give count)")
    )
    diameter_m: float = field(default=0.003, metadata=_POS)
    d_min_ratio: float = field(
        default=0.95,
        metadata=_check(lambda v: 0.5 <= v <= 1.0, "a lower bound of eq. (4) as a fraction of diameter_m, in [0.5, 1]"),
    )
    d_max_ratio: float = field(
        default=1.05,
        metadata=_check(lambda v: 1.0 <= v <= 2.0, "an upper bound of eq. (4) as a fraction of diameter_m, in [1, 2]"),
    )
    density_kgpm3: float = field(default=2500.0, metadata=_POS)
    shape: str = field(
        default="sphere",
        metadata=_check(lambda v: v in ("sphere", "clump"), "'sphere' or 'clump' (two touching spheres)"),
    )
    db_ratio: float = field(default=0.5, metadata=_check(lambda v: 0 < v <= 1, "d_b/d_p of a clump, in (0, 1]"))
    equal_volume_diameter_m: float | None = field(
        default=None,
        metadata=_check(
            lambda v: v is None or (v > 0 and math.isfinite(v)),
            "a positive diameter: size d_p so the clump has this sphere's volume (then diameter_m is ignored)",
        ),
    )
    packing_fraction: float | None = field(
        default=None,
        metadata=_check(
            lambda v: v is None or 0.2 <= v <= 0.74,
            "solid fraction of the bed in [0.2, 0.74], used for count <-> fill level "
            "(default 0.545 for spheres, 0.473 for clumps, calibrated on the paper's cases)",
        ),
    )


@dataclass(frozen=True)
class Contact:
    """Table 2's Hookean spring-dashpot model, per-particle values (eqs. 2, 3)."""

    kn_npm: float = field(default=2000.0, metadata=_POS)
    kt_npm: float = field(default=1000.0, metadata=_POS)
    eta_n: float = field(default=0.22, metadata=_DAMPING)
    eta_t: float = field(default=0.20, metadata=_DAMPING)
    mu_p: float = field(default=0.7, metadata=_FRICTION)


@dataclass(frozen=True)
class Run:
    """Time stepping, output and the random seed."""

    gravity_mps2: float = field(default=9.81, metadata=_POS)
    dt_fraction: float = field(
        default=1.0 / 30.0,
        metadata=_check(
            lambda v: 0 < v <= 1, "the timestep as a fraction of the collision time, in (0, 1] (paper: 1/30)"
        ),
    )
    settle_s: float = field(default=0.5, metadata=_NONNEG)
    revolutions: float = field(default=1.0, metadata=_POS)
    dump_interval_s: float = field(default=0.01, metadata=_POS)
    restart_interval_s: float = field(default=0.5, metadata=_POS)
    seed: int = field(
        default=12345, metadata=_check(lambda v: isinstance(v, int) and 0 < v < 2**31, "a positive integer below 2^31")
    )
    skin_m: float | None = field(
        default=None,
        metadata=_check(
            lambda v: v is None or (v > 0 and math.isfinite(v)), "a positive neighbour skin (default: 0.2 d_p)"
        ),
    )
    vtk: bool = field(default=False, metadata=_check(lambda v: isinstance(v, bool), "true or false"))
    dump_mesh: bool = field(default=False, metadata=_check(lambda v: isinstance(v, bool), "true or false"))
    #: Opt-in: each grain's drum-wall force in the dumps (``f_force_drum[1..3]``, docs/analysis.md
    #: § Wall mechanics); at its default it is not part of the scene's identity (:data:`OPT_IN_DEFAULTS`).
    wall_forces: bool = field(
        default=False, metadata=_check(lambda v: isinstance(v, bool), "true or false (dump the drum-wall force)")
    )
    thermo_interval_steps: int = field(
        default=1000,
        metadata=_check(
            lambda v: isinstance(v, int) and 0 < v <= MAX_STEPS,
            f"a positive integer number of steps, at most {MAX_STEPS} (LIGGGHTS reads it as a 32-bit integer)",
        ),
    )


@dataclass(frozen=True)
class Engine:
    """Which code integrates the scene, and the numpy engine's model knobs.

    ``integrator`` and ``contact_law`` apply to the numpy engine; LIGGGHTS always uses velocity
    Verlet and its own ``hooke/stiffness`` law.
    """

    name: str = field(
        default="liggghts",
        metadata=_check(
            lambda v: v in ("liggghts", "numpy"), "'liggghts' (Debian binary) or 'numpy' (independent DEM)"
        ),
    )
    integrator: str = field(
        default="verlet",
        metadata=_check(
            lambda v: v in ("verlet", "ab3"),
            "'verlet' (velocity Verlet, as LIGGGHTS) or 'ab3' (Adams-Bashforth 3, the paper's)",
        ),
    )
    contact_law: str = field(
        default="liggghts",
        metadata=_check(
            lambda v: v in ("liggghts", "paper"), "'liggghts' (hooke/stiffness as LIGGGHTS 3.8) or 'paper' (eqs. 2-3)"
        ),
    )
    np: int = field(
        default=1, metadata=_check(lambda v: isinstance(v, int) and 1 <= v <= 4096, "a number of MPI ranks, 1..4096")
    )


@dataclass(frozen=True)
class Scene:
    """A whole simulation: drum, lifters, particles, contact model and run controls."""

    name: str = "scene"
    drum: Drum = field(default_factory=Drum)
    lifters: Lifters = field(default_factory=Lifters)
    particles: Particles = field(default_factory=Particles)
    contact: Contact = field(default_factory=Contact)
    run: Run = field(default_factory=Run)
    engine: Engine = field(default_factory=Engine)

    def to_dict(self) -> dict:
        """Plain nested dict (TOML/JSON ready; ``None`` values and opt-in keys at their default dropped)."""

        def clean(d):
            return {k: clean(v) if isinstance(v, dict) else v for k, v in d.items() if v is not None}

        return clean(_drop_opt_in_defaults(dataclasses.asdict(self)))

    def canonical_json(self) -> str:
        """Sorted, compact JSON of every parameter: the identity of a state point.

        Opt-in keys at their default (:data:`OPT_IN_DEFAULTS`) are left out, so a scene that does
        not set them has the digest it had before they existed.
        """
        return json.dumps(_drop_opt_in_defaults(dataclasses.asdict(self)), sort_keys=True, separators=(",", ":"))

    def digest(self, n: int = 12) -> str:
        """Hash of the canonical parameters (names a sweep's workspace folder)."""
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()[:n]

    def replace(self, **dotted: Any) -> Scene:
        """A copy with ``section.key`` values replaced, validated like a loaded file (:func:`set_dotted`).

        Examples
        --------
        >>> from_dict({"particles": {"count": 10}}).replace(**{"drum.rpm": 20.0}).drum.rpm
        20.0
        """
        return apply_overrides(self, dotted)

    def on_ranks(self, np: int) -> Scene:
        """This scene on ``np`` MPI ranks (itself when it has them already): the one spelling of a
        rank change, shared by ``sweep --np``, ``reproduce --np`` and the store's rank-free done rule."""
        return self if self.engine.np == int(np) else self.replace(**{"engine.np": int(np)})


#: Keys added after results were published (matched by scene digest), with their defaults. At its
#: default such a key is left out of :meth:`Scene.canonical_json` (the digest), :meth:`Scene.to_dict`
#: and :func:`dumps_toml`, so every scene that does not set it keeps its digest and its scene.toml.
OPT_IN_DEFAULTS = {"run": {"wall_forces": False}}


def _drop_opt_in_defaults(data: dict) -> dict:
    """``data`` (a scene as nested dicts) without the opt-in keys that hold their default."""
    for section, keys in OPT_IN_DEFAULTS.items():
        part = data.get(section)
        for key, default in keys.items():
            if isinstance(part, dict) and key in part and part[key] == default:
                del part[key]
    return data


_SECTIONS = {"drum": Drum, "lifters": Lifters, "particles": Particles, "contact": Contact, "run": Run, "engine": Engine}


def _suggest(key: str, options) -> str:
    close = difflib.get_close_matches(key, list(options), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


#: The particle amount is given by exactly one of these keys; an override of one removes the other.
AMOUNT_KEYS = ("particles.count", "particles.fill_level")


def set_dotted(data: dict, overrides: Mapping[str, Any]) -> dict:
    """A copy of the scene table ``data`` with dotted overrides: the one rule for every override.

    Every caller (``Scene.replace``, :func:`apply_overrides`, a sweep's points, a tradeoff
    variant, the command line's ``--engine``/``--np``) goes through here.

    * A key is ``name`` or ``section.key`` with a known key of that section; anything else is an
      :class:`~liggghts_drum.errors.InputError` naming the key.
    * A value of ``None`` removes the key, so its default applies.
    * ``particles.count`` and ``particles.fill_level`` (:data:`AMOUNT_KEYS`) replace each other:
      setting one removes the other. Setting both to values in one call is an error.

    The values themselves are checked when the table is turned into a scene (:func:`from_dict`).

    Examples
    --------
    >>> set_dotted({"particles": {"count": 10}}, {"particles.fill_level": 0.3})
    {'particles': {'fill_level': 0.3}}
    """
    given = [k for k in AMOUNT_KEYS if overrides.get(k) is not None]
    if len(given) > 1:
        raise InputError(given[1], overrides[given[1]], f"one of {' and '.join(AMOUNT_KEYS)}, not both")
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in data.items()}
    for key, value in overrides.items():
        section, _, leaf = key.partition(".")
        if key == "name":
            if value is None:
                out.pop("name", None)
            else:
                out["name"] = value
            continue
        cls = _SECTIONS.get(section)
        known = [f.name for f in fields(cls)] if cls else []
        if leaf not in known:
            options = [f"{s}.{f.name}" for s, c in _SECTIONS.items() for f in fields(c)]
            raise InputError(key, value, "a scene key 'section.key' or 'name'" + _suggest(key, options))
        table = out.setdefault(section, {})
        if not isinstance(table, dict):
            raise InputError(section, table, "a table of keys")
        if value is None:
            table.pop(leaf, None)
        else:
            table[leaf] = value
        if key in AMOUNT_KEYS and value is not None:
            table.pop(AMOUNT_KEYS[1 - AMOUNT_KEYS.index(key)].partition(".")[2], None)
    return out


def apply_overrides(scene: Scene, overrides: Mapping[str, Any]) -> Scene:
    """``scene`` with dotted overrides (the rule is :func:`set_dotted`'s), validated like a loaded file.

    Examples
    --------
    >>> s = apply_overrides(from_dict({"particles": {"fill_level": 0.3}}), {"particles.count": 12})
    >>> s.particles.count, s.particles.fill_level
    (12, None)
    """
    return from_dict(set_dotted(scene.to_dict(), overrides))


def _base_type(cls, name: str) -> type:
    """Declared type of a field with ``| None`` stripped (float, int, str or bool)."""
    hint = typing.get_type_hints(cls)[name]
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    return args[0] if args else hint


def _coerce(cls, section: str, raw: dict):
    if not isinstance(raw, dict):
        raise InputError(section, raw, "a table of keys")
    known = {f.name: f for f in fields(cls)}
    kwargs = {}
    for key, value in raw.items():
        dotted = f"{section}.{key}"
        if key not in known:
            raise InputError(dotted, value, "not a known key" + _suggest(key, known) + "; allowed: " + ", ".join(known))
        meta = known[key].metadata
        want = _base_type(cls, key)
        if want is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)  # TOML writes 10 for 10.0
        # bool is a subclass of int in Python; a TOML true is never a number here.
        if not isinstance(value, want) or (want is not bool and isinstance(value, bool)):
            raise InputError(dotted, value, meta.get("allowed", f"a {want.__name__}"))
        if "ok" in meta and not meta["ok"](value):
            raise InputError(dotted, value, meta["allowed"])
        kwargs[key] = value
    return cls(**kwargs)


def from_dict(data: dict) -> Scene:
    """Build and validate a :class:`Scene` from a nested dict (as read from TOML)."""
    if not isinstance(data, dict):
        raise InputError("scene", data, "a table")
    unknown = set(data) - set(_SECTIONS) - {"name"}
    for key in sorted(unknown):
        raise InputError(
            key,
            data[key],
            "not a known table"
            + _suggest(key, list(_SECTIONS) + ["name"])
            + "; allowed: name, "
            + ", ".join(_SECTIONS),
        )
    name = data.get("name", "scene")
    if not isinstance(name, str) or not name or any(c in name for c in "/\\\n"):
        raise InputError("name", name, "a non-empty string without slashes or newlines")
    parts = {sec: _coerce(cls, sec, data.get(sec, {})) for sec, cls in _SECTIONS.items()}
    scene = Scene(name=name, **parts)
    _cross_validate(scene)
    return scene


def load(path: str | Path) -> Scene:
    """Load and validate a scene TOML file.

    Raises
    ------
    InputError
        For a missing or unreadable file, a TOML syntax error or any invalid value.
    """
    p = Path(path)
    try:
        text = p.read_bytes().decode("utf-8")  # TOML is UTF-8, whatever the locale
    except OSError as exc:
        raise InputError("scene file", str(p), f"a readable TOML file ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise InputError("scene file", str(p), f"a UTF-8 text file (byte {exc.start}: {exc.reason})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError("scene file", str(p), f"valid TOML ({exc})") from None
    return from_dict(data)


def dumps_toml(scene: Scene) -> str:
    """Write a scene as TOML (the canonical form saved first in every run folder).

    A real TOML writer (``tomli-w``) escapes every string, so names with quotes, CR or any unicode
    read back as written.
    """
    import tomli_w

    data: dict = {"name": scene.name}
    for sec in _SECTIONS:
        part = getattr(scene, sec)
        data[sec] = {f.name: getattr(part, f.name) for f in fields(_SECTIONS[sec]) if getattr(part, f.name) is not None}
    return tomli_w.dumps(_drop_opt_in_defaults(data))


SCENE_FILE = "scene.toml"


def write_identity(folder: str | Path, scene: Scene) -> Path:
    """Write ``folder/scene.toml``, the folder's identity, before anything else goes in.

    Every run folder, sweep point and tradeoff variant starts with it: the folder is *this* scene's,
    and a resumed run or a second sweep checks it before touching anything. The text is parsed back
    before it is written and the file read back after: an identity that does not load as this very
    scene is never left behind. Atomic, and written only when absent or holding another scene, so a
    reader never sees a half-written identity.
    """
    from .io import atomic_write_text  # io is a leaf module; imported here to keep scene.py import-light

    path = Path(folder) / SCENE_FILE
    if path.exists():
        try:
            if load(path).digest() == scene.digest():
                return path
        except InputError:
            pass
    text = dumps_toml(scene)
    if from_dict(tomllib.loads(text)).digest() != scene.digest():  # pragma: no cover - a writer bug
        raise InputError("name", scene.name, "a scene that reads back from TOML as written")
    atomic_write_text(path, text)
    try:
        same = load(path).digest() == scene.digest()
    except InputError:
        same = False
    if not same:  # pragma: no cover - the file system changed it under us
        path.unlink(missing_ok=True)
        raise InputError("scene file", str(path), "an identity that reads back as written")
    return path


# --- derived values ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Derived:
    """Everything that follows from a scene. Pair values use the paper's per-particle → pair rule."""

    d_p_m: float  # big-sphere nominal diameter
    d_b_m: float  # small sphere of a clump (0 for spheres)
    d_min_m: float
    d_max_m: float
    particle_volume_m3: float  # nominal (scale 1) particle volume
    mean_particle_volume_m3: float
    particle_mass_kg: float  # nominal
    n_particles: int
    fill_level: float  # nominal, from count and packing fraction
    packing_fraction: float
    mu_wall: float
    omega_radps: float
    wall_speed_mps: float
    froude: float
    kn_pair_npm: float
    kt_pair_npm: float
    m_pp_kg: float  # nominal effective masses
    m_pw_kg: float
    gamman_pp: float  # LIGGGHTS gamma (1/s), multiplied by m_eff inside LIGGGHTS
    gammat_pp: float
    gamman_pw: float
    gammat_pw: float
    t_col_s: float  # nominal particle-particle
    t_col_min_s: float  # smallest particle pair: sets dt
    t_col_wall_s: float
    restitution: float  # of the simulated law, eq. (2) with max(0, .) (LIGGGHTS limitForce on)
    restitution_linear: float  # textbook linear spring-dashpot, exp(-pi eta / sqrt(1 - eta^2))
    t_col_no_attraction_s: float  # nominal pair, eq. (2) with max(0, .)
    dt_s: float
    settle_steps: int
    rotate_steps: int
    total_steps: int
    dump_every_steps: int
    restart_every_steps: int
    skin_m: float
    lifter_diameter_m: float
    n_lifter_lines: int
    n_lifter_per_line: int
    curvature_deg: float

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


DEFAULT_PACKING = {"sphere": 0.545, "clump": 0.473}


def _sizes(p: Particles) -> tuple[float, float]:
    if p.shape == "sphere":
        return p.diameter_m, 0.0
    d_p = p.diameter_m
    if p.equal_volume_diameter_m is not None:
        d_p = physics.equal_volume_big_diameter(p.equal_volume_diameter_m, p.db_ratio)
    return d_p, p.db_ratio * d_p


def _steps_of(interval_s: float, dt_s: float) -> int:
    """Whole timesteps in an interval (float, so a huge interval does not overflow before clamping)."""
    return int(min(round(interval_s / dt_s), 2.0**62))


def derive(scene: Scene) -> Derived:
    """The derived quantities of a scene (see :class:`Derived`), computed once per scene.

    A :class:`Scene` is frozen and hashable and :class:`Derived` is frozen, so equal scenes share
    one :class:`Derived` (:func:`_derived_of`, a bounded cache): callers ask for it where they need
    it rather than passing it through. A scene that does not derive raises each time (not cached).
    """
    return _derived_of(scene)


@functools.lru_cache(maxsize=4096)
def _derived_of(scene: Scene) -> Derived:
    return _derive(scene)


def _derive(scene: Scene) -> Derived:
    """Compute the derived quantities of a scene (uncached; :func:`derive` is the entry)."""
    p, c, r, dr = scene.particles, scene.contact, scene.run, scene.drum
    d_p, d_b = _sizes(p)
    vol = physics.sphere_volume(d_p) + (physics.sphere_volume(d_b) if d_b else 0.0)
    s3 = physics.size_moment(3, p.d_min_ratio, p.d_max_ratio)
    mean_vol = vol * s3
    mass = p.density_kgpm3 * vol
    phi = p.packing_fraction or DEFAULT_PACKING[p.shape]
    radius = 0.5 * dr.diameter_m
    drum_vol = math.pi * radius**2 * dr.length_m
    if p.count is not None:
        n = p.count
        fill = n * mean_vol / (phi * drum_vol)
    else:
        fill = p.fill_level
        n = int(round(fill * phi * drum_vol / mean_vol))
    omega = physics.rpm_to_radps(dr.rpm)
    kn = physics.pair_stiffness(c.kn_npm)
    kt = physics.pair_stiffness(c.kt_npm)
    m_pp = physics.effective_mass(mass, mass)
    m_pw = physics.effective_mass(mass)
    m_min = mass * p.d_min_ratio**3
    t_col = physics.collision_time(kn, m_pp, c.eta_n)
    t_min = physics.collision_time(kn, physics.effective_mass(m_min, m_min), c.eta_n)
    t_wall = physics.collision_time(kn, m_pw, c.eta_n)
    dt = r.dt_fraction * t_min
    e_clip, tau_clip = physics.no_attraction_contact(c.eta_n)
    steps = lambda seconds: int(math.ceil(seconds / dt - 1e-9))  # noqa: E731
    settle = steps(r.settle_s)
    rotate = steps(r.revolutions * 60.0 / abs(dr.rpm))
    # An interval longer than the run is clamped to it (one frame or restart at its end), which
    # also keeps it within LIGGGHTS' 32-bit step counts; interval_notes() says so.
    dump_every = min(max(1, _steps_of(r.dump_interval_s, dt)), max(1, settle + rotate))
    restart_every = min(max(1, _steps_of(r.restart_interval_s, dt)), max(1, settle + rotate))
    lifter_d = scene.lifters.diameter_m or d_p
    # The nearest whole number of lines to the asked spacing (paper: 5 d_p -> 21 lines in 100 mm).
    n_lines = max(1, int(round(math.pi * dr.diameter_m / (scene.lifters.spacing_dp * d_p))))
    n_per_line = max(1, int(round(dr.length_m / lifter_d)))
    facet_angle = 360.0 / dr.facets
    return Derived(
        d_p_m=d_p,
        d_b_m=d_b,
        d_min_m=d_p * p.d_min_ratio,
        d_max_m=d_p * p.d_max_ratio,
        particle_volume_m3=vol,
        mean_particle_volume_m3=mean_vol,
        particle_mass_kg=mass,
        n_particles=n,
        fill_level=fill,
        packing_fraction=phi,
        mu_wall=c.mu_p if dr.mu_wall is None else dr.mu_wall,
        omega_radps=omega,
        wall_speed_mps=abs(omega) * radius,
        froude=physics.froude_number(omega, dr.diameter_m, r.gravity_mps2),
        kn_pair_npm=kn,
        kt_pair_npm=kt,
        m_pp_kg=m_pp,
        m_pw_kg=m_pw,
        gamman_pp=physics.gamma_per_mass(c.eta_n, m_pp, kn),
        gammat_pp=physics.gamma_per_mass(c.eta_t, m_pp, kt),
        gamman_pw=physics.gamma_per_mass(c.eta_n, m_pw, kn),
        gammat_pw=physics.gamma_per_mass(c.eta_t, m_pw, kt),
        t_col_s=t_col,
        t_col_min_s=t_min,
        t_col_wall_s=t_wall,
        restitution=e_clip,
        restitution_linear=physics.restitution(c.eta_n),
        t_col_no_attraction_s=tau_clip * math.sqrt(m_pp / kn),
        dt_s=dt,
        settle_steps=settle,
        rotate_steps=rotate,
        total_steps=settle + rotate,
        dump_every_steps=dump_every,
        restart_every_steps=restart_every,
        skin_m=r.skin_m or SKIN_DP * d_p,
        lifter_diameter_m=lifter_d,
        n_lifter_lines=n_lines,
        n_lifter_per_line=n_per_line,
        curvature_deg=dr.curvature_deg or min(60.0, 1.5 * facet_angle),
    )


def _cross_validate(scene: Scene) -> None:
    """Checks that involve more than one key."""
    p, dr = scene.particles, scene.drum
    if (p.count is None) == (p.fill_level is None):
        raise InputError("particles.count", p.count, "give exactly one of particles.count and particles.fill_level")
    if p.shape == "sphere" and p.equal_volume_diameter_m is not None:
        raise InputError("particles.equal_volume_diameter_m", p.equal_volume_diameter_m, "only for shape = 'clump'")
    if p.d_min_ratio > p.d_max_ratio:
        raise InputError("particles.d_min_ratio", p.d_min_ratio, f"at most d_max_ratio = {p.d_max_ratio}")
    if dr.curvature_deg is not None and dr.wall == "mesh" and dr.curvature_deg <= 360.0 / dr.facets:
        raise InputError(
            "drum.curvature_deg",
            dr.curvature_deg,
            f"above the facet angle 360/{dr.facets} = {360.0 / dr.facets:.3g} deg, or LIGGGHTS "
            "treats facet edges as sharp corners",
        )
    d = _derive_finite(scene)
    if d.d_max_m * (1 + p.db_ratio * (p.shape == "clump")) * 4 > dr.diameter_m:
        raise InputError(
            "particles.diameter_m",
            p.diameter_m,
            f"a particle well below the drum diameter {dr.diameter_m} m (at most D/4)",
        )
    if dr.end_caps == "periodic" and dr.length_m < 3 * d.d_max_m:
        raise InputError(
            "drum.length_m",
            dr.length_m,
            f"a periodic slice at least 3 particle diameters long (>= {3 * d.d_max_m:.4g} m)",
        )
    _check_static_overlap(scene, d)
    if scene.run.dump_interval_s < d.dt_s:
        raise InputError("run.dump_interval_s", scene.run.dump_interval_s, f"at least one timestep ({d.dt_s:.3g} s)")
    if d.n_particles < 1:
        raise InputError("particles.fill_level", p.fill_level, "a fill level that gives at least one particle")
    _check_steps(scene, d)


#: The largest overlap, as a fraction of the particle diameter, that a bed's own weight may press
#: into a contact at the bottom of the drum: the linear spring of eqs. (2)-(3) stands for small
#: elastic overlaps (the paper's bed: 0.2 %), and beyond a tenth of d spheres sink into each other.
MAX_STATIC_OVERLAP = 0.1


def static_overlap(scene: Scene, d: Derived) -> float:
    """Overlap over d_max of a contact under a bed one drum diameter deep: ``rho phi g D d_max / k_n``.

    The pressure there is ``rho phi g D``, carried by about one contact per ``d_max**2``.
    """
    p = scene.particles
    return (
        p.density_kgpm3
        * d.packing_fraction
        * scene.run.gravity_mps2
        * scene.drum.diameter_m
        * d.d_max_m
        / (d.kn_pair_npm)
    )


def _check_static_overlap(scene: Scene, d: Derived) -> None:
    """Refuse a gravity (or a softness) under which the bed's weight overlaps contacts by > 10 % of d."""
    sag = static_overlap(scene, d)
    if sag <= MAX_STATIC_OVERLAP:
        return
    g, kn = scene.run.gravity_mps2, scene.contact.kn_npm
    limit = MAX_STATIC_OVERLAP / sag
    if g != Run.gravity_mps2:  # the key the user moved from its default is the one to name
        raise InputError(
            "run.gravity_mps2",
            g,
            f"at most {g * limit:.3g} m/s^2 with contact.kn_npm = {kn:g} (the bed's weight would overlap "
            f"contacts by {sag:.3g} d, more than {MAX_STATIC_OVERLAP:g} d)",
        )
    raise InputError(
        "contact.kn_npm",
        kn,
        f"at least {kn / limit:.3g} N/m for this drum and particle (the bed's weight would overlap contacts "
        f"by {sag:.3g} d, more than {MAX_STATIC_OVERLAP:g} d)",
    )


#: Derived values that are divisors or scales downstream (timestep, masses, collision times): > 0.
_POSITIVE_DERIVED = (
    "d_p_m",
    "particle_volume_m3",
    "particle_mass_kg",
    "m_pp_kg",
    "m_pw_kg",
    "kn_pair_npm",
    "t_col_s",
    "t_col_min_s",
    "t_col_wall_s",
    "dt_s",
)


def _derive_finite(scene: Scene) -> Derived:
    """:func:`derive`, refusing a scene whose derived values overflow, vanish or cannot be computed.

    The validation's owner of "the numbers work": each key is range-checked on its own, but values
    far from any drum (a diameter of 1e-300 m, 1e300 m) pass those checks and then divide by zero or
    overflow in the derived masses, collision times and step counts. The key named is the one that,
    put back to its default, makes the scene derive (else the value farthest from 1 in magnitude).
    """
    why = _underivable(scene)
    if why is None:
        return derive(scene)
    key, value = _culprit(scene)
    raise InputError(key, value, f"a value whose derived quantities are finite and non-zero (here {why})")


def _underivable(scene: Scene) -> str | None:
    """Why ``scene`` does not derive to finite, positive values, or None when it does."""
    try:
        d = derive(scene)
    except (ArithmeticError, ValueError) as exc:  # ZeroDivisionError, OverflowError; int(nan)
        return f"{type(exc).__name__}: {exc}"
    for k, v in d.to_dict().items():
        if isinstance(v, float) and not math.isfinite(v) or (k in _POSITIVE_DERIVED and not v > 0):
            return f"{k} = {v!r}"
    return None


def _culprit(scene: Scene) -> tuple[str, Any]:
    """The numeric key that breaks :func:`derive` (see :func:`_derive_finite`)."""
    numeric = []
    for sec in _SECTIONS:
        part = getattr(scene, sec)
        for f in dataclasses.fields(part):
            v = getattr(part, f.name)
            if isinstance(v, (int, float)) and not isinstance(v, bool) and v != 0:
                numeric.append((f"{sec}.{f.name}", v, sec, f))
    for key, v, sec, f in numeric:
        if f.default is dataclasses.MISSING or f.default is None or f.default == v:
            continue
        trial = dataclasses.replace(scene, **{sec: dataclasses.replace(getattr(scene, sec), **{f.name: f.default})})
        if _underivable(trial) is None:
            return key, v
    key, v, _, _ = max(numeric, key=lambda t: abs(math.log10(abs(t[1]))))
    return key, v


def _count(n: int) -> str:
    """A step count as written, or in three digits when it has more than twelve (1e300 steps)."""
    return str(n) if n < 10**12 else f"{float(n):.3g}"


def _check_steps(scene: Scene, d: Derived) -> None:
    """Step counts LIGGGHTS can parse, and restart intervals that do not flood the disk."""
    r = scene.run
    if d.total_steps > MAX_STEPS:
        key, value = (
            ("run.settle_s", r.settle_s) if d.settle_steps >= d.rotate_steps else ("run.revolutions", r.revolutions)
        )
        raise InputError(
            key,
            value,
            f"a run of at most {MAX_STEPS} steps (LIGGGHTS reads step counts as 32-bit "
            f"integers); this is {_count(d.settle_steps)} settling + {_count(d.rotate_steps)} rotating steps at "
            f"dt = {d.dt_s:.3g} s",
        )
    fewest = min(max(MIN_RESTART_STEPS, math.ceil(d.total_steps / MAX_RESTART_FILES)), d.total_steps)
    if _steps_of(r.restart_interval_s, d.dt_s) < fewest:
        raise InputError(
            "run.restart_interval_s",
            r.restart_interval_s,
            f"at least {fewest * d.dt_s:.3g} s ({fewest} steps at dt = {d.dt_s:.3g} s): restarts at "
            f"least {MIN_RESTART_STEPS} steps apart and at most {MAX_RESTART_FILES} in a run, since "
            "each holds the whole state and each is kept",
        )


def interval_notes(scene: Scene) -> list[str]:
    """One line per output interval longer than the run, and what it becomes (:func:`derive` clamps)."""
    r, d = scene.run, derive(scene)
    run_s = d.total_steps * d.dt_s
    notes = []
    for key, value in (("run.dump_interval_s", r.dump_interval_s), ("run.restart_interval_s", r.restart_interval_s)):
        if value > run_s:
            notes.append(
                f"{key} = {value:g} s is longer than the run ({run_s:.3g} s): clamped to it, so the "
                f"{'dumps are the first and the last frame' if 'dump' in key else 'one restart is at its end'}"
            )
    if r.thermo_interval_steps > d.total_steps:
        notes.append(
            f"run.thermo_interval_steps = {r.thermo_interval_steps} is longer than the run ({d.total_steps} "
            "steps): progress and the live NaN check see only its end"
        )
    return notes
