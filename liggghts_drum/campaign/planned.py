"""A planned point and its predicted cost: the one class the campaign's and the slip map's plans share.

A plan pairs each point's scene *as written* with the scene it runs (a reduced model of it, or the
same scene) and the model record that says why (:func:`liggghts_drum.selection.choose`'s record;
:data:`~liggghts_drum.selection.AS_WRITTEN` and :func:`~liggghts_drum.selection.model_name` are its
rules). Its cost is predicted from particle-steps at a CPU rate per shape (:data:`RATE`, or the
rates a results store's records measured, :func:`rates_of`).

The two plans count a reduced model's cost by two rules, kept as they were so both plans print and
write the same numbers; :attr:`PlannedPoint.per_step_cpu` names the difference:

* the campaign (``per_step_cpu=False``): the particle-steps of the scene it runs;
* the slip map (``per_step_cpu=True``): the scene as written over the model's ``predicted_speedup``,
  which also counts the model's CPU per particle-step relative to the scene as written (1.0-1.24 in
  the shipped studies: a periodic slice costs more per particle-step).
"""

from __future__ import annotations

import statistics
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from ..scene import Scene
from ..selection import AS_WRITTEN, model_name, predicted_cost

#: Measured CPU rates on this project's 2-core machine (particle-steps per CPU second, one rank):
#: spheres ~5e6 (README), two-sphere clumps ~2.2e6 bodies (4.5e6 spheres) measured on clumps_mu0.7.
RATE = {"sphere": 5.0e6, "clump": 2.2e6}


def rates_of(published: Iterable) -> dict[str, float]:
    """Particle-steps (as the planner counts them) per CPU s, median over published points by shape.

    ``published``: :class:`~liggghts_drum.campaign.store.Published` entries. The planner's
    :data:`RATE` is a round guess; the store's records say what this machine did. A shape with no
    published point keeps the guess.
    """
    got: dict[str, list[float]] = {}
    for pub in published:
        cpu = ((pub.record or {}).get("cost") or {}).get("cpu_s")
        if not (isinstance(cpu, (int, float)) and cpu > 0):
            continue
        got.setdefault(pub.scene.particles.shape, []).append(predicted_cost(pub.scene) / cpu)
    return {**RATE, **{k: statistics.median(v) for k, v in got.items()}}


@dataclass(frozen=True)
class PlannedPoint:
    """One planned point: the scene as written, the scene to run, the model record, done or not, its cost.

    Attributes
    ----------
    name : str
        The point's name (the scene as written's).
    written : Scene
        The point as written (the paper's scene, the map's point).
    scene : Scene
        The scene to run: ``written`` or a reduced model of it.
    model : dict
        The model record (``name``, ``why``, ``adequacy``, ``predicted_speedup``, ...).
    done : bool
        Published in the results store with ``scene`` (the campaign's plan says; the slip map asks
        its store apart, with the model too).
    series : tuple of str
        The sweep series the point belongs to (the slip map's; empty for the campaign).
    rates : dict, optional
        Particle-steps per CPU s by shape (default :data:`RATE`).
    per_step_cpu : bool
        The cost rule (module docstring): count the model's CPU per particle-step through its
        ``predicted_speedup`` (the slip map) or the particle-steps of ``scene`` alone (the campaign).
    """

    name: str
    written: Scene
    scene: Scene
    model: dict
    done: bool = False
    series: tuple[str, ...] = ()
    rates: dict | None = None
    per_step_cpu: bool = False

    @property
    def digest(self) -> str:
        return self.scene.digest()

    @property
    def model_name(self) -> str:
        return model_name(self.model)

    @property
    def as_written(self) -> bool:
        """The point runs no reduced model."""
        return self.model_name == AS_WRITTEN

    def cpu_s(self, rates: dict | None = None, *, as_written: bool = False) -> float:
        """Predicted CPU s at ``rates`` (default: the point's, else :data:`RATE`); ``as_written``: of ``written``."""
        rates = rates or self.rates or RATE
        full = predicted_cost(self.written) / rates.get(
            self.written.particles.shape, RATE[self.written.particles.shape]
        )
        if as_written:
            return full
        if self.per_step_cpu:
            speedup = (self.model or {}).get("predicted_speedup")
            return full / speedup if not self.as_written and speedup else full
        return predicted_cost(self.scene) / rates.get(self.scene.particles.shape, RATE[self.scene.particles.shape])

    @property
    def predicted_cpu_s(self) -> float:
        """:meth:`cpu_s` at the point's rates."""
        return self.cpu_s()

    @property
    def full_cpu_s(self) -> float:
        """:meth:`cpu_s` of the scene as written at the point's rates."""
        return self.cpu_s(as_written=True)

    @property
    def study(self) -> str:
        """The folder name of the study behind the model ("" as written)."""
        return Path(self.model.get("study", "")).parent.name


__all__ = ["RATE", "PlannedPoint", "rates_of"]
