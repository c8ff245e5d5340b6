"""Knob settings as dotted scene overrides: what a tradeoff variant changes, re-applicable to any scene.

Below the sweep layer: the tradeoff study builds its variants with these, and model selection
(:mod:`liggghts_drum.selection`) re-applies a studied variant to another scene of its kind.
Overrides are applied by :func:`liggghts_drum.scene.apply_overrides` (re-exported here), the one
override rule (``count`` ↔ ``fill_level`` included).
"""

from __future__ import annotations

from typing import Any

from .errors import InputError
from .scene import Scene, apply_overrides, derive

__all__ = ["PARAMS", "RESEED_SUFFIX", "apply_overrides", "knob_overrides"]

#: Name suffix of a tradeoff variant run again at another seed (the twin of the variant without it).
RESEED_SUFFIX = "_seed2"


def _slice(scene: Scene, k: float) -> dict[str, Any]:
    """Overrides for a periodic slice of ``k`` nominal diameters at the scene's fill level."""
    d = derive(scene)
    length = k * d.d_p_m
    count = max(1, int(round(d.n_particles * length / scene.drum.length_m)))
    return {
        "drum.length_m": length,
        "drum.end_caps": "periodic",
        "particles.count": count,
        # Redundant under scene.set_dotted (count replaces fill_level), kept: the committed model
        # records (reference/third2010/results/*/record.json) list it among their overrides.
        "particles.fill_level": None,
    }


PARAMS = (
    "dt_fraction",
    "kn_factor",
    "slice_dp",
    "facets",
    "skin_dp",
    "dump_interval_s",
    "revolutions",
    "engine",
    "integrator",
    "np",
)


def knob_overrides(scene: Scene, params: dict[str, Any]) -> dict[str, Any]:
    """Dotted overrides that put ``scene`` at the knob settings ``params``.

    Settings are relative where the scene sets the scale, so the same variant applies to another
    scene of its kind (:func:`~liggghts_drum.selection.choose_model`): ``kn_factor`` scales
    k_n and k_t, ``slice_dp`` is a periodic slice of k nominal diameters at the scene's fill,
    ``skin_dp`` a skin in diameters; ``dt_fraction``, ``facets``, ``dump_interval_s``,
    ``revolutions``, ``engine``, ``integrator`` and ``np`` are absolute.
    """
    unknown = set(params) - set(PARAMS)
    if unknown:
        raise InputError("tradeoff variant", sorted(unknown), "knob settings among " + ", ".join(PARAMS))
    o: dict[str, Any] = {}
    if "dt_fraction" in params:
        o["run.dt_fraction"] = float(params["dt_fraction"])
    if "kn_factor" in params:
        k = float(params["kn_factor"])
        o["contact.kn_npm"] = scene.contact.kn_npm * k
        o["contact.kt_npm"] = scene.contact.kt_npm * k
    if "slice_dp" in params:
        o.update(_slice(scene, float(params["slice_dp"])))
    if "facets" in params:
        o["drum.wall"] = "mesh"
        o["drum.facets"] = int(params["facets"])
    if "skin_dp" in params:
        o["run.skin_m"] = float(params["skin_dp"]) * derive(scene).d_p_m
    if "dump_interval_s" in params:
        o["run.dump_interval_s"] = float(params["dump_interval_s"])
    if "revolutions" in params:
        o["run.revolutions"] = float(params["revolutions"])
    if "engine" in params:
        o["engine.name"] = params["engine"]
    if "integrator" in params:
        o["engine.integrator"] = params["integrator"]
    if "np" in params:
        o["engine.np"] = int(params["np"])
    return o
