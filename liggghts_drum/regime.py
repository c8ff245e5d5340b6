"""A drum's regime from its scene's inputs alone: the fitted predictor.

The predictor (what ``slipmap --predict``, ``run --dry-run`` and ``sweep --dry-run`` show) reads
only what a scene file says (:class:`Inputs`: μ_p, μ_w, the nominal fill, Fr, D/d_p, shape,
lifters) and the committed fit, ``reference/slipmap/prediction.json``. How it is fitted and
tested, on which named sets, is :mod:`liggghts_drum.slipmap.predict`'s (and docs/slip.md
§ Prediction from inputs):

1. θ̂, the dynamic angle of repose of the same grains in a *rolling* bed (:class:`ThetaModel`,
   linear in up to three features of the inputs; its leave-one-out RMS error σ_θ is this step's);
2. ε from the nominal fill, f = (ε − sin ε cos ε)/π;
3. *bulk slide* when μ_w < μ_w*(ε, θ̂, f, Fr) (Mellmann's eq. 5 with θ̂); *no slip* with lifters
   (the map's declared rule); *wall-layer slip* when ``ε + θ̂ + k ln(μ_w/0.7) < φ_c``; each with a
   probability from σ_θ and the threshold's gap;
4. a scene with an input outside the fitted points' range is flagged ``outside the mapped range``.
"""

from __future__ import annotations

import functools
import itertools
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from . import data
from .errors import InputError
from .physics import mellmann_critical_wall_friction, segment_half_angle
from .scene import Scene, derive

__all__ = [
    "Inputs",
    "Prediction",
    "Predictor",
    "ThetaModel",
    "default_model",
    "load_model",
    "plan_note",
    "predict_scene",
]

#: The committed predictor (fitted by ``slipmap --criterion``), beside the map's sweep file.
MODEL_FILE = "prediction.json"
#: μ_w of the map's fill series: the wall term's reference (ln(μ_w/0.7) = 0 there).
MU_W_REF = 0.7
NO_SLIP, WALL_SLIP, BULK = "no slip", "wall-layer slip", "bulk slide"
OUTSIDE = "outside the mapped range"


# ---- inputs -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Inputs:
    """What a scene file says that the prediction uses (nothing measured)."""

    mu_p: float
    mu_w: float
    fill: float  # nominal, from the particle count and the packing fraction
    froude: float
    d_over_dp: float
    shape: str
    db_ratio: float  # a clump's bond over its sphere diameter; 0 for spheres
    lifters: bool

    @classmethod
    def of_scene(cls, scene: Scene, derived=None) -> Inputs:
        """The inputs of ``scene`` (``derived``: its :func:`~liggghts_drum.scene.derive`, if the caller has it)."""
        d = derive(scene) if derived is None else derived
        return cls(
            mu_p=float(scene.contact.mu_p),
            mu_w=float(d.mu_wall),
            fill=float(d.fill_level),
            froude=float(d.froude),
            d_over_dp=float(scene.drum.diameter_m / d.d_p_m),
            shape=scene.particles.shape,
            db_ratio=float(scene.particles.db_ratio) if scene.particles.shape == "clump" else 0.0,
            lifters=bool(scene.lifters.enabled),
        )

    @property
    def eps_deg(self) -> float:
        """The segment half-angle of the nominal fill (degrees)."""
        return math.degrees(segment_half_angle(min(max(self.fill, 0.0), 1.0)))


#: Continuous inputs whose fitted range bounds the prediction (:meth:`Predictor.outside`).
RANGED = ("mu_p", "mu_w", "fill", "froude", "d_over_dp")


# ---- θ of a rolling bed from inputs ----------------------------------------------------------------

#: Candidate features of the rolling θ (degrees): each a function of the inputs.
THETA_FEATURES: dict[str, Callable[[Inputs], float]] = {
    "ln_mu_p": lambda i: math.log(i.mu_p),
    "clump": lambda i: 1.0 if i.shape == "clump" else 0.0,
    "clump_db": lambda i: i.db_ratio,
    "dp_over_d": lambda i: 1.0 / i.d_over_dp,
    "ln_froude": lambda i: math.log(i.froude),
    "fill": lambda i: i.fill,
}
MAX_THETA_FEATURES = 3


def _design(inputs: Sequence[Inputs], names: Sequence[str]) -> np.ndarray:
    return np.array([[1.0] + [THETA_FEATURES[n](i) for n in names] for i in inputs])


def _loo_residuals(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Leave-one-out residuals of least squares, from the hat matrix (exact)."""
    coef, *_ = np.linalg.lstsq(x, y, rcond=None)
    hat = x @ np.linalg.pinv(x.T @ x) @ x.T
    h = np.clip(np.diag(hat), 0.0, 1.0 - 1e-9)
    return (y - x @ coef) / (1.0 - h)


@dataclass(frozen=True)
class ThetaModel:
    """θ (degrees) of a rolling bed: ``coef · [1, features]``, with its leave-one-out RMS error."""

    features: tuple[str, ...]
    coef: tuple[float, ...]
    sigma_deg: float
    n: int
    names: tuple[str, ...] = ()

    @classmethod
    def fit(cls, points: Sequence[tuple[str, Inputs, float]]) -> ThetaModel:
        """The feature subset (up to :data:`MAX_THETA_FEATURES`) of least leave-one-out RMS error.

        A feature constant over the points (e.g. ``clump`` among spheres only) is not offered.
        """
        if len(points) < 3:
            raise ValueError(f"{len(points)} rolling points: too few to fit θ")
        names_, inputs, y = zip(*points, strict=True)
        y = np.asarray(y, float)
        varying = [f for f in THETA_FEATURES if np.ptp(_design(inputs, [f])[:, 1]) > 0]
        best = None
        for k in range(0, MAX_THETA_FEATURES + 1):
            for combo in itertools.combinations(varying, k):
                if len(combo) + 2 > len(y):
                    continue
                x = _design(inputs, combo)
                rms = float(np.sqrt(np.mean(_loo_residuals(x, y) ** 2)))
                if best is None or rms < best[0] - 1e-9:
                    best = (rms, combo, x)
        rms, combo, x = best
        coef, *_ = np.linalg.lstsq(x, y, rcond=None)
        return cls(tuple(combo), tuple(float(c) for c in coef), rms, len(y), tuple(names_))

    def predict(self, i: Inputs) -> float:
        return float(_design([i], self.features)[0] @ np.asarray(self.coef))

    def formula(self) -> str:
        terms = [f"{self.coef[0]:.2f}"] + [f"{c:+.2f} {n}" for c, n in zip(self.coef[1:], self.features, strict=True)]
        return "θ = " + " ".join(terms) + f" (deg; leave-one-out RMS {self.sigma_deg:.2f}°, {self.n} rolling points)"


# ---- the prediction ---------------------------------------------------------------------------------


def _phi(x: float) -> float:
    """The standard normal CDF."""
    return 0.5 * (1.0 + math.erf(x / math.sqrt(2.0)))


@dataclass(frozen=True)
class Prediction:
    """A scene's predicted regime, its probability, the margin and what it was computed from."""

    regime: str
    probability: float
    margin: str
    theta_deg: float
    eps_deg: float
    upper_arc_deg: float
    mu_w_crit: float
    outside: tuple[str, ...] = ()

    @property
    def trusted(self) -> bool:
        return not self.outside

    def line(self) -> str:
        head = f"{self.regime} (p = {self.probability:.2f}; {self.margin})"
        if self.outside:
            return f"{OUTSIDE}: {'; '.join(self.outside)} — uncalibrated guess: {head}"
        return head


@dataclass(frozen=True)
class Predictor:
    """θ from inputs, Mellmann's bulk slide, the lifter rule and the wall-layer threshold, fitted."""

    theta: ThetaModel
    phi_c_deg: float
    k_deg: float
    gap_deg: tuple[float, float]
    hits: tuple[int, int]
    ranges: dict[str, tuple[float, float]]
    shapes: tuple[str, ...]
    fitting_set: tuple[str, ...]
    notes: dict = field(default_factory=dict)
    #: RMS of (measured θ − θ̂) over the fitting set's slipping beds: how far a bed's own θ falls
    #: below the rolling θ̂ when it slips, the error of Mellmann's μ_w* taken at θ̂ (0: θ̂'s alone)
    slip_theta_deg: float = 0.0
    #: RMS shift of the wall-layer margin when a series is left out of the fit (0: not measured)
    threshold_spread_deg: float = 0.0

    # -- predict
    def outside(self, i: Inputs) -> tuple[str, ...]:
        out = [f"shape {i.shape!r} (mapped: {', '.join(self.shapes)})"] if i.shape not in self.shapes else []
        for key in RANGED:
            lo, hi = self.ranges[key]
            v = getattr(i, key)
            pad = 1e-9 * max(abs(lo), abs(hi), 1.0)
            if not (lo - pad <= v <= hi + pad):
                out.append(f"{key} = {v:.4g} (mapped {lo:.4g}..{hi:.4g})")
        return tuple(out)

    def score_deg(self, i: Inputs) -> float:
        """``φ̂_u + k ln(μ_w/0.7)``: the wall-layer criterion's value (degrees)."""
        return i.eps_deg + self.theta.predict(i) + self.k_deg * math.log(i.mu_w / MU_W_REF)

    def predict(self, i: Inputs) -> Prediction:
        theta = self.theta.predict(i)
        eps = i.eps_deg
        crit = mellmann_critical_wall_friction(math.radians(eps), math.radians(theta), i.fill, i.froude)
        s_theta = math.radians(math.hypot(self.theta.sigma_deg, self.slip_theta_deg))
        s_crit = abs(crit / math.tan(math.radians(theta))) * s_theta if theta > 0 else math.inf
        p_bulk = _phi((crit - i.mu_w) / s_crit) if s_crit > 0 else float(i.mu_w < crit)
        half_gap = 0.5 * (self.gap_deg[1] - self.gap_deg[0])
        sigma = math.hypot(self.theta.sigma_deg, half_gap, self.threshold_spread_deg)
        score = self.score_deg(i)
        p_wall = _phi((self.phi_c_deg - score) / sigma)
        common = dict(theta_deg=theta, eps_deg=eps, upper_arc_deg=eps + theta, mu_w_crit=crit, outside=self.outside(i))
        mellmann = f"μ_w {i.mu_w:.3g} against μ_w* {crit:.3g} ± {s_crit:.2g}"
        if i.mu_w < crit:
            return Prediction(BULK, p_bulk, mellmann, **common)
        if i.lifters:
            return Prediction(
                NO_SLIP, 1.0 - p_bulk, f"lifters hold the wall layer (declared rule); {mellmann}", **common
            )
        margin = f"φ_u + k ln(μ_w/0.7) = {score:.1f}° against φ_c {self.phi_c_deg:.1f}° ± {sigma:.1f}°; {mellmann}"
        if score < self.phi_c_deg:
            return Prediction(WALL_SLIP, p_wall * (1.0 - p_bulk), margin, **common)
        return Prediction(NO_SLIP, (1.0 - p_wall) * (1.0 - p_bulk), margin, **common)

    # -- records
    def to_json(self) -> dict:
        d = asdict(self)
        d["theta"]["formula"] = self.theta.formula()
        return d

    @classmethod
    def from_json(cls, d: dict) -> Predictor:
        t = {k: v for k, v in d["theta"].items() if k != "formula"}
        theta = ThetaModel(**{k: tuple(v) if isinstance(v, list) else v for k, v in t.items()})
        return cls(
            theta=theta,
            phi_c_deg=d["phi_c_deg"],
            k_deg=d["k_deg"],
            gap_deg=tuple(d["gap_deg"]),
            hits=tuple(d["hits"]),
            ranges={k: tuple(v) for k, v in d["ranges"].items()},
            shapes=tuple(d["shapes"]),
            fitting_set=tuple(d["fitting_set"]),
            notes=d.get("notes", {}),
            slip_theta_deg=float(d.get("slip_theta_deg", 0.0)),
            threshold_spread_deg=float(d.get("threshold_spread_deg", 0.0)),
        )

    def formula(self) -> str:
        return (
            f"bulk slide if μ_w < μ_w*(θ̂); no slip with lifters; wall-layer slip if ε + θ̂ + {self.k_deg:.2f}° "
            f"ln(μ_w/0.7) < {self.phi_c_deg:.1f}° (gap {self.gap_deg[0]:.1f}–{self.gap_deg[1]:.1f}°); "
            f"{self.theta.formula()}; μ_w*'s error from θ̂'s and the slipping beds' θ below θ̂ "
            f"(RMS {self.slip_theta_deg:.1f}°); the threshold's leave-out spread {self.threshold_spread_deg:.1f}°"
        )


def default_model() -> Path:
    """The committed predictor, ``reference/slipmap/prediction.json``."""
    return Path(data.slipmap_sweep(False)).parent / MODEL_FILE


def load_model(path: str | Path | None = None) -> Predictor:
    """The fitted predictor at ``path`` (default :func:`default_model`); a missing file is an InputError."""
    p = Path(path) if path else default_model()
    return _load(str(p.resolve()), p.stat().st_mtime_ns if p.exists() else 0)


@functools.lru_cache(maxsize=4)
def _load(path: str, _mtime: int) -> Predictor:  # a plan of many points reads the file once
    try:
        return Predictor.from_json(json.loads(Path(path).read_text()))
    except FileNotFoundError:
        raise InputError(
            "--predict", path, "a fitted predictor (python -m liggghts_drum slipmap --criterion)"
        ) from None


def predict_scene(scene: Scene, predictor: Predictor | None = None) -> Prediction:
    """The predicted regime of ``scene`` (the committed predictor unless one is given)."""
    return (predictor or load_model()).predict(Inputs.of_scene(scene))


def plan_note(scene: Scene) -> str:
    """One line for a plan (``run --dry-run``, ``sweep --dry-run``): the predicted regime, or why none."""
    try:
        return predict_scene(scene).line()
    except (InputError, OSError, ValueError, KeyError) as exc:  # no fit shipped (a wheel), or a fit of older code
        return f"no prediction ({exc})"
