"""The dimensionless groups of a drum scene: what a reduced model's bias may depend on.

One owner for the groups: the transfer study (:mod:`liggghts_drum.tradeoff.transfer`)
builds its scenes from them and fits the reduced models' bias as a function of them, and model
selection (:mod:`liggghts_drum.selection`) places a user's scene among the measured points by them.

=================  ==========================================================================
``d_over_dp``      drum diameter over the nominal particle diameter, D/d_p
``length_over_dp`` drum length over d_p, L/d_p (the end caps' share of the bed goes as d_p/L)
``froude``         Fr = Ω² D / (2 g), as in the paper's eq. (5)
``fill``           nominal fill level f (volume of the bed over the drum's)
``mu_p``           particle-particle friction
``mu_w``           particle-wall friction (``drum.mu_wall``, default μ_p)
``lifters``        1 with lifter lines, else 0
``clump``          1 for two-sphere clumps, else 0
``db_ratio``       d_b/d_p of a clump (1 for spheres: no second sphere to lock against)
``stiffness``      κ = k_n / (ρ g d_p²): contact stiffness over a grain's weight per diameter
``kt_over_kn``     tangential over normal stiffness
``eta_n``          normal damping ratio (sets the restitution)
``eta_t``          tangential damping ratio
=================  ==========================================================================

The last four are *held*: the transfer study keeps the paper's contact law, so its evidence holds
only at their measured values (:data:`HELD`); model selection refuses a scene outside them.

>>> from liggghts_drum.scene import from_dict
>>> g = of_scene(from_dict({"drum": {"diameter_m": 0.06, "length_m": 0.06, "rpm": 10.0},
...                         "particles": {"fill_level": 0.3, "diameter_m": 0.003}}))
>>> round(g["d_over_dp"], 6), round(g["length_over_dp"], 6), round(g["froude"], 5), g["mu_w"]
(20.0, 20.0, 0.00335, 0.7)
>>> scene_of("p", d_over_dp=20, froude=0.05, fill=0.3).drum.rpm
38.61
"""

from __future__ import annotations

import math

from . import physics
from .scene import Scene, derive, from_dict

#: Revolutions a transfer point runs by default: at three, the 60 mm drum as written at f = 0.15
#: (983 spheres, end caps) stick-slips (ω_bed ± 0.5 Ω) and its θ drifted 1.3° between the halves of
#: the kept frames (not averaged), while its slices were steady.
REVOLUTIONS = 5.0
#: ... and the rotating time it runs at least: at 54 rpm (Fr 0.1 in a 60 mm drum) three revolutions
#: (3.3 s) left θ still drifting in the second half of the scene as written.
MIN_ROTATING_S = 11.0

#: The groups, in the order tables and fits list them: the varied ones, then the held ones.
VARIED = ("d_over_dp", "length_over_dp", "froude", "fill", "mu_p", "mu_w", "lifters", "clump", "db_ratio")
HELD = ("stiffness", "kt_over_kn", "eta_n", "eta_t")
GROUPS = VARIED + HELD


def of_scene(scene: Scene) -> dict[str, float]:
    """The groups of ``scene`` (:data:`GROUPS`), as plain floats."""
    d = derive(scene)
    clump = scene.particles.shape == "clump"
    return {
        "d_over_dp": scene.drum.diameter_m / d.d_p_m,
        "length_over_dp": scene.drum.length_m / d.d_p_m,
        "froude": physics.froude_number(d.omega_radps, scene.drum.diameter_m, scene.run.gravity_mps2),
        "fill": float(d.fill_level),
        "mu_p": float(scene.contact.mu_p),
        "mu_w": float(d.mu_wall),
        "lifters": 1.0 if scene.lifters.enabled else 0.0,
        "clump": 1.0 if clump else 0.0,
        "db_ratio": float(scene.particles.db_ratio) if clump else 1.0,
        "stiffness": scene.contact.kn_npm / (scene.particles.density_kgpm3 * scene.run.gravity_mps2 * d.d_p_m**2),
        "kt_over_kn": scene.contact.kt_npm / scene.contact.kn_npm,
        "eta_n": float(scene.contact.eta_n),
        "eta_t": float(scene.contact.eta_t),
    }


def scene_of(
    name: str,
    *,
    d_over_dp: float,
    froude: float,
    fill: float,
    length_over_dp: float = 20.0,
    mu_p: float = 0.7,
    mu_w: float | None = None,
    lifters: bool = False,
    db_ratio: float | None = None,
    d_p_m: float = 0.003,
    revolutions: float | None = None,
) -> Scene:
    """A drum scene with the given groups and the paper's grains and contact law otherwise.

    The paper's glass beads (d_p = 3 mm, 2,500 kg/m³, Table 2's Hookean contact), a primitive wall
    and frictionless flat end caps, dt = t_col/30 (the scene as written of a transfer point);
    ``db_ratio`` makes two-sphere clumps of that d_b/d_p with the volume of a d_p sphere. The rpm
    is rounded to four significant figures (the scene file stays readable; :func:`of_scene` gives
    the Froude number it really has). ``revolutions`` (default): :data:`REVOLUTIONS`, or as many as
    make :data:`MIN_ROTATING_S` of rotation in a fast drum, in half revolutions.
    """
    diameter = d_over_dp * d_p_m
    omega = math.sqrt(2.0 * froude * 9.81 / diameter)
    rpm = float(f"{omega * 30.0 / math.pi:.4g}")
    if revolutions is None:
        revolutions = max(REVOLUTIONS, math.ceil(2.0 * MIN_ROTATING_S * rpm / 60.0) / 2.0)
    data: dict = {
        "name": name,
        "drum": {
            "diameter_m": diameter,
            "length_m": length_over_dp * d_p_m,
            "rpm": rpm,
            "wall": "primitive",
            "end_caps": "flat",
        },
        "particles": {"fill_level": fill, "diameter_m": d_p_m, "density_kgpm3": 2500.0},
        "contact": {"kn_npm": 2000.0, "kt_npm": 1000.0, "eta_n": 0.22, "eta_t": 0.20, "mu_p": mu_p},
        "run": {
            "dt_fraction": 1.0 / 30.0,
            "settle_s": 0.5,
            "revolutions": revolutions,
            "dump_interval_s": 0.02,
            "restart_interval_s": 1.0,
        },
    }
    if mu_w is not None:
        data["drum"]["mu_wall"] = mu_w
    if lifters:
        data["lifters"] = {"enabled": True}
    if db_ratio is not None:
        p = data["particles"]
        p.pop("diameter_m")
        p.update(shape="clump", db_ratio=db_ratio, equal_volume_diameter_m=d_p_m)
    return from_dict(data)
