"""Physical bounds of the derived quantities: out of bounds is NaN with a reason, never a number.

A summary quantity that no bed can have (a fill level above 1, a solid fraction denser than any
packing of spheres, an inverted radius range) is not a measurement but a broken definition: the
quantity's recipe does not apply to this bed (typically a shallow or strongly slipping one, whose
passive region is thinner than the layers the recipe leaves out). :func:`guard` replaces each such
value by NaN (``null`` in ``summary.json``), and the values derived from it too, and records why
under the summary's ``undefined`` key (``{dotted key: reason}``), which also collects the NaNs the
recipes themselves give with a reason (:func:`note_undefined`). The pipeline applies it before it
writes ``summary.json`` and logs one warning per value; readers of older summaries (the results
store) apply it again on reading.

The bounds (:data:`BOUNDS`) and their arguments:

* fill levels (``fill_level``, ``fill_level_definitions.from_surface``, ``from_particle_volume``):
  a fraction of the drum, ``0 <= f <= 1``;
* solid fractions (``passive_solid_fraction``, ``solids_volume_fraction``): no packing of equal
  spheres is denser than Kepler's ``pi/sqrt(18) = 0.7405`` (Hales' proof). The paper's sizes span
  95-105 % of d_p: no sphere fits a hole of the others' packing (the largest, octahedral, admits
  0.41 of a radius), so the bound stands for them; for two-sphere clumps it is a physical argument,
  not a theorem (the committed clump beds read 0.53-0.61 in their passive regions);
* ``passive_r_range_m``: ``lo < hi`` (an inverted range means the deeper half of the bed ends
  before the three wall layers the recipe leaves out begin);
* ``segment_half_angle_deg`` in ``[0, 180]``; ``angle_of_repose_deg`` in ``[0, 90]``: a surface
  tilted beyond the vertical is no angle of repose;
* ``wall.velocity_ratio_rigid`` in ``(0, 1]``: wall contacts' centres lie inside the drum;
* ``mellmann_mu_w_crit`` >= 0: eq. (5) of a bed below the axis is positive.
"""

from __future__ import annotations

import copy
import logging
import math
from dataclasses import dataclass

log = logging.getLogger(__name__)

__all__ = ["BOUNDS", "KEPLER_PACKING", "Bound", "guard", "note_undefined", "UNDEFINED_KEY"]

#: The densest packing of equal spheres (Kepler's conjecture, Hales 2005).
KEPLER_PACKING = math.pi / math.sqrt(18.0)
#: The summary key holding ``{dotted key: reason}`` for every quantity reported as NaN.
UNDEFINED_KEY = "undefined"


@dataclass(frozen=True)
class Bound:
    """A quantity's physical range and why (``lo``/``hi`` None: unbounded on that side).

    ``dependents``: dotted keys computed from this quantity (its error included), made NaN with it.
    ``strict_lo``: the lower bound itself is impossible (``lo < value``).
    """

    key: str
    lo: float | None
    hi: float | None
    reason: str
    dependents: tuple[str, ...] = ()
    strict_lo: bool = False

    def violated(self, value: float) -> bool:
        """True when ``value`` lies outside the range."""
        if self.lo is not None and (value <= self.lo if self.strict_lo else value < self.lo):
            return True
        return self.hi is not None and value > self.hi


_FILL = "a fill level is a fraction of the drum's volume"
_PACK = (
    f"no packing of spheres of the paper's 95-105 % size range is denser than Kepler's pi/sqrt(18) = "
    f"{KEPLER_PACKING:.4f}; the recipe does not apply to this bed (its passive region is thinner than "
    "the slices it averages need: layering near the wall is counted as bulk)"
)
_FD = "fill_level_definitions."

#: Every guarded summary quantity, in the order the guard applies them.
BOUNDS: tuple[Bound, ...] = (
    Bound("fill_level", 0.0, 1.0, _FILL),
    Bound(_FD + "from_surface", 0.0, 1.0, _FILL),
    Bound(
        _FD + "passive_solid_fraction",
        0.0,
        KEPLER_PACKING,
        _PACK,
        dependents=(
            _FD + "passive_solid_fraction_err",
            _FD + "from_particle_volume",
            _FD + "from_particle_volume_err",
        ),
        strict_lo=True,
    ),
    Bound(_FD + "solids_volume_fraction", 0.0, KEPLER_PACKING, _PACK, dependents=(_FD + "solids_volume_fraction_err",)),
    Bound(_FD + "from_particle_volume", 0.0, 1.0, _FILL, dependents=(_FD + "from_particle_volume_err",)),
    Bound("segment_half_angle_deg", 0.0, 180.0, "the half angle of a circular segment lies in [0°, 180°]"),
    Bound(
        "angle_of_repose_deg",
        0.0,
        90.0,
        "a free surface tilted beyond the vertical has no angle of repose",
        dependents=("angle_of_repose_err_deg",),
    ),
    Bound(
        "wall.velocity_ratio_rigid",
        0.0,
        1.0,
        "the centres of wall contacts lie inside the drum: rigid rotation reads (R - a)/R < 1",
        strict_lo=True,
    ),
    Bound("mellmann_mu_w_crit", 0.0, None, "eq. (5) of a bed below the axis is a positive friction coefficient"),
)

#: Ranges ``[lo, hi]`` that must not be inverted, with the quantities computed over them.
RANGES: tuple[Bound, ...] = (
    Bound(
        _FD + "passive_r_range_m",
        None,
        None,
        "the deeper half of the bed, r_s + (R - r_s)/2, ends before the three wall layers left out "
        "(R - 3 d) begin: a bed this shallow has no passive region to measure",
        dependents=(
            _FD + "passive_solid_fraction",
            _FD + "passive_solid_fraction_err",
            _FD + "from_particle_volume",
            _FD + "from_particle_volume_err",
        ),
    ),
)


def _parent(d: dict, dotted: str) -> tuple[dict | None, str]:
    *path, leaf = dotted.split(".")
    for k in path:
        d = d.get(k) if isinstance(d, dict) else None
        if d is None:
            return None, leaf
    return (d, leaf) if isinstance(d, dict) else (None, leaf)


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _undefine(s: dict, keys, reason: str, reasons: dict) -> None:
    for k in keys:
        parent, leaf = _parent(s, k)
        if parent is None or leaf not in parent:
            continue
        parent[leaf] = math.nan if not isinstance(parent[leaf], list) else None
        reasons.setdefault(k, reason)


def note_undefined(summary: dict, key: str, reason: str) -> None:
    """Record in ``summary`` why ``key`` is NaN (a recipe that gives NaN says why here)."""
    summary.setdefault(UNDEFINED_KEY, {})[key] = reason


def guard(summary: dict, *, where: str = "summary") -> tuple[dict, dict[str, str]]:
    """``summary`` with every out-of-bounds quantity NaN, and the reasons newly found.

    Parameters
    ----------
    summary : dict
        An analysis summary (``summary.json``), not modified.
    where : str
        What the summary is, for the warnings (a path or a point name).

    Returns
    -------
    (dict, dict)
        The guarded copy (its ``undefined`` key holds every reason, old and new) and
        ``{dotted key: reason}`` for the values this call made NaN (empty when none was out of
        bounds), each also logged as a warning.

    Examples
    --------
    >>> s, why = guard({"fill_level": 1.3, "segment_half_angle_deg": 40.0})
    >>> s["fill_level"], s["segment_half_angle_deg"], sorted(why)
    (nan, 40.0, ['fill_level'])
    """
    s = copy.deepcopy(summary)
    new: dict[str, str] = {}
    warnings: list[tuple[str, int, str]] = []
    for b in RANGES:
        parent, leaf = _parent(s, b.key)
        rng = parent.get(leaf) if parent else None
        if isinstance(rng, list) and len(rng) == 2 and all(_number(x) for x in rng) and rng[0] >= rng[1]:
            why = f"range [{rng[0]:.4g}, {rng[1]:.4g}] m is inverted: {b.reason}"
            _undefine(s, (b.key, *b.dependents), why, new)
            warnings.append((b.key, len(b.dependents), why))
    for b in BOUNDS:
        v = _value(s, b.key)
        if _number(v) and b.violated(v):
            lo = "-inf" if b.lo is None else f"{b.lo:g}"
            hi = "inf" if b.hi is None else f"{b.hi:.4g}"
            why = f"{v:.4g} outside [{lo}, {hi}]: {b.reason}"
            _undefine(s, (b.key,), why, new)
            deps = [k for k in b.dependents if _number(_value(s, k))]
            _undefine(s, deps, f"computed from {b.key}, which is out of bounds ({v:.4g})", new)
            warnings.append((b.key, len(deps), why))
    if new:
        s.setdefault(UNDEFINED_KEY, {}).update(new)
    for key, n_deps, why in warnings:  # one warning per broken quantity, its dependents counted
        also = f" (and {n_deps} value(s) computed from it)" if n_deps else ""
        log.warning("%s: %s reported as NaN%s: %s", where, key, also, why)
    return s, new


def _value(s: dict, dotted: str):
    parent, leaf = _parent(s, dotted)
    return parent.get(leaf) if parent else None
