"""The study design: a reference (finest setting of every knob) and one-knob-at-a-time variants.

Every variant is a scene: the study scene with a few ``section.key`` overrides. Each runs as one
point of a sweep :class:`~liggghts_drum.sweep.Workspace` (folder = scene digest), so a study
resumes across sessions exactly like a sweep, and a variant shared by two studies runs once.

The reference differs from the variants in two deliberate ways besides its settings: another
``run.seed`` (an independent initial state, so no variant shares its trajectory) and a longer run
(``reference_revolutions``), so its error bars are the smaller ones in every comparison. The
variant ``replicate`` is the reference's settings at the variants' seed and length: the null test
of the metrics (it must agree within the error bars, or the error bars are too small).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from ..errors import InputError
from ..overrides import PARAMS, RESEED_SUFFIX, apply_overrides, knob_overrides
from ..scene import Scene, derive

#: The knob, and the variant, of a study's full model (the scene as written, converged).
REFERENCE = "reference"

#: A published study's folder of its variants' analyses (:func:`liggghts_drum.tradeoff.cli.publish`).
POINTS = "points"


def point_folder(variant: str) -> str:
    """A variant's folder under :data:`POINTS` (``dt_1/10`` is not a folder name)."""
    return variant.replace("/", "_")


KNOBS = (
    "reference",
    "replicate",
    "dt",
    "kn",
    "axial",
    "wall",
    "skin",
    "dump",
    "window",
    "engine",
    "ranks",
    "integrator",
    "combined",
)


@dataclass(frozen=True)
class Variant:
    """One state point of the study."""

    name: str  # unique within the study, e.g. "dt_1/20"
    knob: str  # one of KNOBS
    setting: str  # human-readable value of the knob
    params: dict[str, Any] = field(default_factory=dict)  # knob settings, see knob_overrides
    scene: Scene | None = None

    @property
    def digest(self) -> str:
        return self.scene.digest()


def _fraction(x: float) -> str:
    inv = 1.0 / x
    return f"1/{inv:.0f}" if abs(inv - round(inv)) < 1e-6 else f"{x:.3g}"


@dataclass(frozen=True)
class Design:
    """Which settings the study tries. ``quick`` is the subset that fits a session on two cores."""

    replicates: int = 2  # runs at the reference settings, other seeds (null tests)
    dt_fractions: tuple[float, ...] = (1 / 30, 1 / 20, 1 / 10)
    kn_factors: tuple[float, ...] = (0.25, 1 / 16)
    slices_dp: tuple[float, ...] = (8.0,)  # periodic slices of k diameters (axial model)
    facets: tuple[int, ...] = (120,)  # mesh wall against the primitive
    skins_dp: tuple[float, ...] = (0.2, 1.0)
    dump_intervals_s: tuple[float, ...] = (0.1,)
    window_factors: tuple[float, ...] = (2 / 3,)  # revolutions as a fraction of the study's
    engines: tuple[str, ...] = ()  # "numpy"
    integrators: tuple[str, ...] = ()  # numpy engine integrators ("ab3")
    ranks: tuple[int, ...] = ()  # MPI ranks
    combined: tuple[dict, ...] = (
        {"dt_fraction": 1 / 20, "kn_factor": 0.25},  # knobs changed together
        {"dt_fraction": 1 / 20, "kn_factor": 1 / 16},
    )
    reseeded: tuple[dict, ...] = ()  # combined settings run once more at another seed
    reference_dt_fraction: float = 1 / 50  # dt/t_col of the reference and of the working scene
    reference_revolutions_factor: float = 2.0  # reference length over the variants' length
    # The reference is the scene exactly as written (its own name and seed, so the campaign's run of
    # that paper point *is* the reference) and there is no separate replicate: the null test is the
    # reduced model at a second seed (``reseeded``).
    reference_as_written: bool = False


QUICK = Design()
# The 100 mm base case, sized for one session on two cores (~13,000 CPU s): the reference is the
# scene as written (the paper's t_col/30; t_col/50 at twice the length would be ~13,000 CPU s alone,
# and dt/30 against dt/50 was indistinguishable in the small-drum study), at the variants' length,
# so the finished base run (seed 12345) is the ``replicate`` and the reference differs by its seed
# only. Knobs: those that cut the particle-steps (dt, k_n, the axial slice); k_n only together with
# dt (dt/10 against dt/10 + k/4 isolates it at one dt/t_col; k/4 alone, 2,400 CPU s, was measured on
# the small drum). The candidate for a 5x saving is run at two seeds so its verdict is not one sample.
# (dt/20 + k/4, 1,600 CPU s, was dropped once dt/10 alone against dt/10 + k/4 had isolated k.)
BASE = Design(
    replicates=1,
    dt_fractions=(1 / 10, 1 / 5),
    kn_factors=(),
    slices_dp=(10.0,),
    facets=(),
    skins_dp=(),
    dump_intervals_s=(),
    window_factors=(),
    combined=(
        {"dt_fraction": 1 / 10, "kn_factor": 0.25},
        {"slice_dp": 10.0, "dt_fraction": 1 / 10, "kn_factor": 0.25},
        {"slice_dp": 10.0, "dt_fraction": 1 / 10},
        {"slice_dp": 20.0, "dt_fraction": 1 / 10},
    ),
    reseeded=({"dt_fraction": 1 / 10, "kn_factor": 0.25},),
    reference_dt_fraction=1 / 30,
    reference_revolutions_factor=1.0,
)
# The slipping f = 26 % case: the same reference rule (its finished run is the replicate) and only
# the settings that could give the 5x saving, since the wall ratios are where the small-drum study
# saw the coarse settings move.
SLIP = Design(
    replicates=1,
    dt_fractions=(),
    kn_factors=(),
    slices_dp=(),
    facets=(),
    skins_dp=(),
    dump_intervals_s=(),
    window_factors=(),
    combined=(
        {"dt_fraction": 1 / 10, "kn_factor": 0.25},
        {"slice_dp": 10.0, "dt_fraction": 1 / 10, "kn_factor": 0.25},
        {"slice_dp": 10.0, "dt_fraction": 1 / 10},
    ),
    reseeded=({"dt_fraction": 1 / 10, "kn_factor": 0.25},),
    reference_dt_fraction=1 / 30,
    reference_revolutions_factor=1.0,
)
# One family of scenes (a slipping bed, lifters, clumps of one shape): the campaign's reduced model
# against the paper point as written, at two seeds -- the least evidence that can show a bias on a
# claim's quantity and its scatter (issue 11). The paper point's own run is the reference.
FAMILY = Design(
    replicates=0,
    dt_fractions=(),
    kn_factors=(),
    slices_dp=(),
    facets=(),
    skins_dp=(),
    dump_intervals_s=(),
    window_factors=(),
    combined=({"slice_dp": 10.0, "dt_fraction": 1 / 10},),
    reseeded=({"slice_dp": 10.0, "dt_fraction": 1 / 10},),
    reference_dt_fraction=1 / 30,
    reference_revolutions_factor=1.0,
    reference_as_written=True,
)
FULL = Design(
    dt_fractions=(1 / 40, 1 / 30, 1 / 20, 1 / 10),
    kn_factors=(0.5, 0.25, 1 / 16),
    slices_dp=(5.0, 10.0, 20.0),
    facets=(60, 120, 240),
    skins_dp=(0.1, 0.2, 1.0),
    dump_intervals_s=(0.005, 0.05),
    window_factors=(1 / 3, 2 / 3),
    engines=("numpy",),
    integrators=("ab3",),
    ranks=(2, 4),
    combined=(
        {"dt_fraction": 1 / 20, "kn_factor": 0.25},
        {"dt_fraction": 1 / 20, "kn_factor": 1 / 16},
        {"dt_fraction": 1 / 10, "kn_factor": 0.25},
        {"slice_dp": 10.0, "dt_fraction": 1 / 30},
        {"slice_dp": 10.0, "dt_fraction": 1 / 20},
        {"slice_dp": 5.0, "dt_fraction": 1 / 20},
    ),
)
# The transfer study's point (issue 21, tradeoff/transfer.py): the family design, plus dt = t_col/10
# alone at full length, so the bias of each knob of the campaign's reduced model is measured apart.
TRANSFER = dataclasses.replace(FAMILY, dt_fractions=(1 / 10,))
DESIGNS = {"quick": QUICK, "base": BASE, "slip": SLIP, "family": FAMILY, "transfer": TRANSFER, "full": FULL}


def reference_of(
    scene: Scene,
    *,
    dt_fraction: float = 1 / 50,
    revolutions: float | None = None,
    reference_revolutions: float | None = None,
    revolutions_factor: float = 2.0,
) -> tuple[Scene, Scene]:
    """``(reference, working)``: the finest-setting scene and the variants' starting point.

    The working scene is ``scene`` at the finest dt (``dt_fraction``), the LIGGGHTS engine on one
    rank, the primitive wall, and ``revolutions`` (default: the scene's). The reference is the
    same with ``reference_revolutions`` (default ``revolutions_factor`` times as many) and another seed.
    """
    revs = revolutions or scene.run.revolutions
    working = apply_overrides(
        scene,
        {
            "run.dt_fraction": dt_fraction,
            "run.revolutions": revs,
            "engine.name": "liggghts",
            "engine.np": 1,
            "drum.wall": "primitive",
        },
    )
    seed = working.run.seed % (2**31 - 2) + 1
    reference = apply_overrides(
        working,
        {
            "run.revolutions": reference_revolutions or revolutions_factor * revs,
            "run.seed": seed,
            "name": f"{scene.name}_reference",
        },
    )
    return reference, working


def build_variants(
    scene: Scene,
    design: Design = QUICK,
    *,
    dt_fraction: float | None = None,
    revolutions: float | None = None,
    reference_revolutions: float | None = None,
) -> list[Variant]:
    """The study's points: the reference first, then ``replicate``, then one knob at a time.

    ``dt_fraction`` (default: the design's ``reference_dt_fraction``) is the reference's dt/t_col.
    """
    dt_fraction = design.reference_dt_fraction if dt_fraction is None else dt_fraction
    reference, work = reference_of(
        scene,
        dt_fraction=dt_fraction,
        revolutions=revolutions,
        reference_revolutions=reference_revolutions,
        revolutions_factor=design.reference_revolutions_factor,
    )
    base_name = scene.name
    if design.reference_as_written:
        if reference_revolutions is not None:
            raise InputError(
                "--reference-revolutions",
                reference_revolutions,
                "no value: this design's reference is the scene as written",
            )
        reference = work
        out: list[Variant] = [
            Variant(
                "reference",
                "reference",
                f"the scene as written, {work.run.revolutions:g} rev, seed {work.run.seed}",
                {},
                work,
            )
        ]
    else:
        out = [
            Variant(
                "reference",
                "reference",
                f"dt {_fraction(dt_fraction)}, {reference.run.revolutions:g} rev, seed {reference.run.seed}",
                {},
                reference,
            ),
            Variant("replicate", "replicate", f"reference settings, {work.run.revolutions:g} rev", {}, work),
        ]

    for k in range(2, design.replicates + 1):
        sc = apply_overrides(
            work, {"run.seed": (work.run.seed + 100 * k) % (2**31 - 2) + 1, "name": f"{base_name}_replicate_{k}"}
        )
        out.append(Variant(f"replicate_{k}", "replicate", f"reference settings, seed {sc.run.seed}", {}, sc))

    def add(name, knob, setting, params, extra=None):
        sc = apply_overrides(
            work, {**knob_overrides(work, params), "name": f"{base_name}_{name.replace('/', '_')}", **(extra or {})}
        )
        out.append(Variant(name, knob, setting, dict(params), sc))

    fr = _fraction
    single = [  # (values, knob, param, name, setting)
        (design.dt_fractions, "dt", "dt_fraction", lambda v: f"dt_{fr(v)}", lambda v: f"dt = t_col x {fr(v)}"),
        (
            design.kn_factors,
            "kn",
            "kn_factor",
            lambda v: f"kn_x{fr(v)}",
            lambda v: f"k_n, k_t x {fr(v)} (dt/t_col fixed)",
        ),
        (design.slices_dp, "axial", "slice_dp", lambda v: f"slice_{v:g}dp", lambda v: f"periodic slice of {v:g} d_p"),
        (design.facets, "wall", "facets", lambda v: f"mesh_{v}", lambda v: f"STL mesh, {v} facets"),
        (design.skins_dp, "skin", "skin_dp", lambda v: f"skin_{v:g}dp", lambda v: f"neighbour skin {v:g} d_p"),
        (design.dump_intervals_s, "dump", "dump_interval_s", lambda v: f"dump_{v:g}s", lambda v: f"dump every {v:g} s"),
        (
            tuple(work.run.revolutions * w for w in design.window_factors),
            "window",
            "revolutions",
            lambda v: f"window_{v:.3g}rev",
            lambda v: f"{v:.3g} revolutions",
        ),
        (design.engines, "engine", "engine", lambda v: f"engine_{v}", lambda v: f"{v} engine"),
    ]
    for values, knob, param, name, setting in single:
        for v in values:
            add(name(v), knob, setting(v), {param: v})
    for i in design.integrators:
        add(f"integrator_{i}", "integrator", f"numpy engine, {i}", {"engine": "numpy", "integrator": i})
    for n in design.ranks:
        add(f"np_{n}", "ranks", f"{n} MPI ranks", {"np": n})
    labels = {param: (name, setting) for _, _, param, name, setting in single}
    for combo in design.combined:
        add(
            "+".join(labels[k][0](v) for k, v in combo.items()),
            "combined",
            ", ".join(labels[k][1](v) for k, v in combo.items()),
            dict(combo),
        )
    for combo in design.reseeded:
        seed = (work.run.seed + 200) % (2**31 - 2) + 1
        add(
            "+".join(labels[k][0](v) for k, v in combo.items()) + RESEED_SUFFIX,
            "combined",
            ", ".join(labels[k][1](v) for k, v in combo.items()) + f", seed {seed}",
            dict(combo),
            {"run.seed": seed},
        )
    names = [v.name for v in out]
    assert len(set(names)) == len(names), names
    return out


def simulated_s(scene: Scene) -> float:
    """Simulated time of a whole run (settling included), from the step counts."""
    d = derive(scene)
    return d.total_steps * d.dt_s


def predicted_particle_steps(scene: Scene) -> float:
    d = derive(scene)
    return float(d.total_steps) * d.n_particles


def describe(v: Variant) -> str:
    d = derive(v.scene)
    return (
        f"{v.name:<22} {v.knob:<10} N={d.n_particles:<6d} dt={d.dt_s:.3g}s steps={d.total_steps:<8d}"
        f" {predicted_particle_steps(v.scene):.3g} particle-steps"
    )


__all__ = [
    "BASE",
    "DESIGNS",
    "FAMILY",
    "SLIP",
    "Design",
    "FULL",
    "KNOBS",
    "PARAMS",
    "QUICK",
    "Variant",
    "apply_overrides",
    "build_variants",
    "describe",
    "knob_overrides",
    "predicted_particle_steps",
    "reference_of",
    "simulated_s",
]
