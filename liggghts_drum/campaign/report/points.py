"""The published points as the figures and pages read them: a point's summary, profile, model and
scene (:class:`Point`), the paper's own scenes beside them, and a point's wall-contact cells."""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass
from typing import Any

from ...analysis.io import read_table
from ...physics import rpm_to_radps
from ...scene import derive
from .labels import fmt, model_label, num

log = logging.getLogger(__name__)


def lookup(d: dict | None, dotted: str) -> Any:
    """``d[a][b]...`` for ``"a.b..."``, or None when any level is missing."""
    for key in dotted.split("."):
        if not isinstance(d, dict) or key not in d:
            return None
        d = d[key]
    return d


@dataclass
class Point:
    """One published point as the figures use it."""

    name: str
    pub: Any  # liggghts_drum.campaign.store.Published
    profile: dict | None  # profile.csv as arrays (None when absent or unreadable)
    paper_scene: Any = None  # the paper's scene of this name (what the paper states), None: not the paper's

    @property
    def summary(self) -> dict:
        return self.pub.summary or {}

    @property
    def scene(self):
        return self.pub.scene

    @property
    def model(self) -> dict:
        rec = getattr(self.pub, "record", None) or {}
        return rec.get("model") or {"name": "as written"}

    @property
    def model_name(self) -> str:
        return self.model.get("name") or "as written"

    def label(self, base: str) -> str:
        """Legend text: ``base``, with the reduced model in brackets."""
        m = model_label(self.model_name)
        return f"{base} ({m})" if m else base

    @property
    def omega(self) -> float:
        return rpm_to_radps(abs(self.scene.drum.rpm))

    @property
    def radius_m(self) -> float:
        return 0.5 * self.scene.drum.diameter_m

    def s(self, key: str) -> float | None:
        return num(lookup(self.summary, key))


class Points(dict):
    """The published points by name (:class:`Point`), with the paper's scenes by name (``paper``):
    what the figures and pages read, once per report (or once for several, the campaign's)."""

    def __init__(self, points: dict[str, Point], paper: dict):
        super().__init__(points)
        self.paper = paper


def read_points(store_points: dict, paper: dict | None = None) -> Points:
    """The points of ``store_points`` (``name -> Published``) with their profiles read.

    ``paper``: the paper's scenes by point name (the campaign's catalogue,
    :attr:`~liggghts_drum.campaign.reproduce.Campaign.scenes`); default :func:`paper_scenes`.
    """
    if isinstance(store_points, Points):
        return store_points  # read already
    paper = paper_scenes() if paper is None else paper
    out = {}
    for name, pub in (store_points or {}).items():
        prof = None
        path = getattr(pub, "profile", None)
        if path is not None:
            try:
                prof = read_table(path)
                if "r_m" not in prof or not len(prof["r_m"]):
                    prof = None
            except (OSError, ValueError, IndexError) as exc:
                log.warning("%s: unreadable profile %s (%s)", name, path, exc)
        out[name] = Point(name, pub, prof, paper.get(name))
    return Points(out, paper)


@functools.cache
def paper_scenes() -> dict:
    """The package's paper's scenes by point name (``check.catalogue``), for points read without a campaign."""
    from ...check import catalogue

    return catalogue()


def paper_count(scene) -> int | None:
    """The paper's particle count of a point whose paper scene is ``scene`` (the full drum's), None without one."""
    return derive(scene).n_particles if scene is not None else None


def wall_cells(p: Point | None) -> dict[str, str]:
    if p is None:
        return {}
    return {
        "vr": fmt(p.s("wall.velocity_ratio"), p.s("wall.velocity_ratio_err")),
        "rigid": fmt(p.s("wall.velocity_ratio_rigid")),
        "sr": fmt(p.s("wall.spin_ratio"), p.s("wall.spin_ratio_err")),
        "so": fmt(p.s("wall.spin_over_omega"), p.s("wall.spin_over_omega_err")),
        "regime": str(lookup(p.summary, "regime") or "–"),
    }
