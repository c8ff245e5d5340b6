"""A reduced model's bias as a function of the drum's groups, with a prediction interval.

A family study measures a reduced model's bias on one scene: its value of each quantity minus the
scene as written, at two seeds. Whether that bias *transfers* to a drum nobody studied is a physical
question, so it is measured over many such points (:mod:`liggghts_drum.tradeoff.transfer`: other
D/d_p, Froude numbers, μ_p apart from μ_w, fills, lifters, clumps) and fitted here:

    b_i = x(g_i) · β + ε_i,   ε_i ~ N(0, s_i² + τ²)

``b_i`` is point i's measured bias (the mean over its twins), ``s_i`` its measurement error (the
twins' and the reference's block errors), ``x(g)`` a few features of the groups (:data:`FEATURES`)
and ``τ`` the scatter between points that the features do not explain (fitted by restricted
maximum likelihood). The prediction for a new scene is ``x·β`` with the interval
``± t(0.95, n − p) · sqrt(x C xᵀ + τ²)``: where the true bias of *that* scene's reduced model lies,
with 90 % confidence. The features are chosen per quantity among :data:`FORMS` by leave-one-out
predictive density on the fitting points only; :func:`validate` repeats that choice inside every
leave-one-out fold (nested), so its coverage is honest.

Why scipy (``optimize.minimize_scalar``, ``stats.t``) and hand-written weighted least squares: the
fit has known per-point errors *plus* an unknown extra variance, a meta-regression; statsmodels' WLS
takes weights known up to one scale factor, and scikit-learn's regressors give no prediction
interval of this kind. scipy is a dependency already.

Only points whose ``role`` is ``fit`` are fitted; ``test`` points (the proof benchmark's drums) are
kept apart, so a claim about them is a claim about cases the model was not fitted to.

Compute only: nothing here writes a file (the study's report does, :mod:`liggghts_drum.tradeoff.transfer`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import groups as groups_mod

#: The reduced models whose transfer is measured, by name: the campaign's periodic slice of 10 d_p
#: at t_col/10 (~14x fewer particle-steps in the paper's drum), and t_col/10 alone at full length (3x).
#: Cheapest first: selection offers the first adequate one.
KNOBS = {
    "slice_10dp+dt_1/10": {"slice_dp": 10.0, "dt_fraction": 0.1},
    "dt_1/10": {"dt_fraction": 0.1},
}
KNOB = KNOBS["slice_10dp+dt_1/10"]
#: Designs whose studies are measured points (the transfer design adds dt_1/10 alone to the family's).
DESIGNS = ("family", "transfer")
#: Quantities modelled (the ``--accuracy`` keys' quantities): value minus the reference's, except
#: the TVP's, ``tvp_bias_rel``: the RMS TVP difference over ω R with the two runs' own noise taken
#: out, ``sqrt(max(0, rms² − σ²))`` (σ the median combined block error over ω R). The raw RMS of a
#: short study run is mostly that noise (~0.02 ω R in a 3-revolution slice), which is a property of
#: the run's length, not of the reduced model.
QUANTITIES = (
    "tvp_bias_rel",
    "summary.angle_of_repose_deg",
    "summary.wall.velocity_ratio",
    "summary.wall.spin_over_omega",
    "summary.fill_level",
)
CONFIDENCE = 0.90
ROLES = ("fit", "test")


@dataclass(frozen=True)
class Feature:
    """One column of the fit: a function of a scene's groups, the group it moves with, and why."""

    value: Callable[[dict], float]
    group: str
    why: str


#: Features of the groups a bias may depend on, each with the physical reason it might.
FEATURES: dict[str, Feature] = {
    "end": Feature(lambda g: 1.0 / g["length_over_dp"], "length_over_dp", "d_p/L: the end caps' share of the bed"),
    "size": Feature(lambda g: math.log(g["d_over_dp"]), "d_over_dp", "ln D/d_p: fewer grains across the drum"),
    "froude": Feature(lambda g: math.log(g["froude"]), "froude", "ln Fr: faster rotation, thicker flowing layer"),
    "fill": Feature(lambda g: g["fill"], "fill", "f: bed depth against the flowing layer"),
    "mu_p": Feature(lambda g: g["mu_p"], "mu_p", "μ_p: grain friction"),
    "mu_w": Feature(lambda g: g["mu_w"], "mu_w", "μ_w: wall friction (does the bed slide on the wall?)"),
    "lifters": Feature(lambda g: g["lifters"], "lifters", "lifters: no wall slip"),
    "clump": Feature(lambda g: g["clump"], "clump", "clumps: interlocking"),
}
#: Candidate feature sets: the mean alone, one feature, or any two. Any two, not only the end term
#: with one more (session 8): test set 1's worst theta miss sat where a fast drum meets a slippery
#: wall (ln Fr with μ_w), a pair that form could not express. The choice is made per quantity by
#: leave-one-out on the fitting points, and again inside every fold of :func:`validate`.
FORMS: tuple[tuple[str, ...], ...] = ((),) + tuple((f,) for f in FEATURES) + tuple(itertools.combinations(FEATURES, 2))


@dataclass(frozen=True)
class Point:
    """One measured point: a family study's groups and, per quantity, its bias ``(b, s)``."""

    name: str
    source: str
    role: str
    groups: dict[str, float]
    bias: dict[str, tuple[float, float]]
    cpu_per_particle_step: float = math.nan  # the reduced model's, relative to the scene as written
    twins: int = 0


def tvp_bias(row: dict) -> float | None:
    """A study row's RMS TVP difference over ω R with the runs' own noise out: ``sqrt(max(0, rms² − σ²))``.

    The one definition of ``--accuracy tvp`` (:data:`liggghts_drum.selection.ACCURACY_KEYS`), for the
    family rule and the bias model alike. None when the row has no TVP comparison.

    >>> tvp_bias({"tvp_rms_rel": 0.025, "tvp_sigma_rel": 0.015})
    0.02
    """
    rms, sig = row.get("tvp_rms_rel"), row.get("tvp_sigma_rel")
    if not (_num(rms) and _num(sig)):
        return None
    return round(math.sqrt(max(0.0, float(rms) ** 2 - float(sig) ** 2)), 15)


def _close(a: dict, b: dict) -> bool:
    return set(a) == set(b) and all(math.isclose(float(a[k]), float(b[k]), rel_tol=1e-9) for k in a)


def is_knob(params: dict, knob: dict = KNOB) -> bool:
    """True when a variant's ``params`` are ``knob``'s (the same keys, the same numbers)."""
    return _close(params or {}, knob)


def _pair(v) -> tuple[Any, float]:
    if isinstance(v, (list, tuple)):
        return v[0], (float(v[1]) if len(v) > 1 and v[1] is not None else math.nan)
    return v, math.nan


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def point_of(
    study: dict, knob: dict = KNOB, quantities: Sequence[str] = QUANTITIES, max_rel_err: dict | None = None
) -> Point | None:
    """The study as a :class:`Point` (None: not a family study with groups, a reference and the knob's twins).

    ``quantities``: those whose bias it carries (default :data:`QUANTITIES`); ``max_rel_err``: per
    quantity, the largest relative block error of the reference for the study to count for it
    (:data:`POOLED`).
    """
    rows = study.get("rows") or []
    g = study.get("groups")
    ref = next((r for r in rows if r.get("knob") == "reference" and r.get("status") == "done"), None)
    twins = [r for r in rows if r.get("status") == "done" and _close(r.get("params") or {}, knob)]
    if not g or ref is None or not twins or study.get("design") not in DESIGNS:
        return None
    ref_q = ref.get("quantities") or {}
    bias: dict[str, tuple[float, float]] = {}
    for q in quantities:
        if q == "tvp_bias_rel":
            vals = [v for v in (tvp_bias(r) for r in twins) if v is not None]
            if vals:  # a difference already: its scatter over the twins is the only error there is
                err = float(np.std(vals, ddof=1) / math.sqrt(len(vals))) if len(vals) > 1 else math.nan
                bias[q] = (float(np.mean(vals)), err)
            continue
        rv, re_ = _pair(ref_q.get(q, (math.nan, math.nan)))
        got = [_pair((r.get("quantities") or {}).get(q, (math.nan, math.nan))) for r in twins]
        got = [(float(v), e) for v, e in got if _num(v)]
        if not got or not _num(rv):
            continue
        lim = (max_rel_err or {}).get(q)
        if lim is not None and not (_num(re_) and re_ <= lim * abs(float(rv))):
            continue  # the reference does not measure it well enough to bound a bias with
        n = len(got)
        mean = sum(v for v, _ in got) / n
        var = sum((e if _num(e) else 0.0) ** 2 for _, e in got) / n**2 + (re_ if _num(re_) else 0.0) ** 2
        bias[q] = (mean - float(rv), math.sqrt(var))
    rel = []
    for r in twins:
        try:
            rel.append((r["cpu_s"] / r["particle_steps"]) / (ref["cpu_s"] / ref["particle_steps"]))
        except (KeyError, TypeError, ZeroDivisionError):
            pass
    role = study.get("transfer_role", "fit")
    return Point(
        name=str(study.get("scene", "?")),
        source=str(study.get("source", "?")),
        role=role if role in ROLES else "fit",
        groups={k: float(v) for k, v in g.items()},
        bias=bias,
        cpu_per_particle_step=float(np.median(rel)) if rel else math.nan,
        twins=len(twins),
    )


def points_of(
    studies: Iterable[dict], knob: dict = KNOB, quantities: Sequence[str] = QUANTITIES, max_rel_err: dict | None = None
) -> list[Point]:
    """Every study that is a measured point of ``knob`` (:func:`point_of`), in the given order."""
    return [p for p in (point_of(s, knob, quantities, max_rel_err) for s in studies) if p is not None]


# --- the fit ------------------------------------------------------------------------------------------


def _design(points: Sequence[Point], form: Sequence[str]) -> np.ndarray:
    return np.array([[1.0] + [FEATURES[f].value(p.groups) for f in form] for p in points])


@dataclass
class Fit:
    """``β``, its covariance, ``τ`` and the degrees of freedom of one quantity's fit."""

    quantity: str
    form: tuple[str, ...]
    beta: np.ndarray
    cov: np.ndarray
    tau: float
    n: int
    names: tuple[str, ...] = ()
    #: The interval's widening measured by leave-one-out (:func:`calibrate`; >= 1).
    scale: float = 1.0

    @property
    def dof(self) -> int:
        return self.n - len(self.beta)

    def predict(self, g: dict) -> tuple[float, float]:
        """Mean bias at groups ``g`` and the standard deviation of the true bias there."""
        x = np.array([1.0] + [FEATURES[f].value(g) for f in self.form])
        return float(x @ self.beta), math.sqrt(max(0.0, float(x @ self.cov @ x)) + self.tau**2)

    def half_width(self, sd: float, extra_var: float = 0.0) -> float:
        """Half the :data:`CONFIDENCE` interval of a prediction of standard deviation ``sd``."""
        from scipy import stats  # here: scipy.stats costs seconds, and selection imports this module

        return float(self.scale * stats.t.ppf(0.5 + CONFIDENCE / 2, max(1, self.dof)) * math.sqrt(sd**2 + extra_var))

    def to_dict(self) -> dict:
        return {
            "quantity": self.quantity,
            "form": list(self.form),
            "beta": self.beta.tolist(),
            "cov": self.cov.tolist(),
            "tau": self.tau,
            "scale": self.scale,
            "n": self.n,
            "dof": self.dof,
            "points": list(self.names),
        }


def fit(points: Sequence[Point], quantity: str, form: Sequence[str] = ()) -> Fit | None:
    """The REML fit of ``quantity``'s bias on ``points`` with features ``form`` (None: too few points)."""
    from scipy.optimize import minimize_scalar

    pts = [p for p in points if quantity in p.bias and math.isfinite(p.bias[quantity][0])]
    form = tuple(form)
    if len(pts) < len(form) + 2:
        return None
    X = _design(pts, form)
    y = np.array([p.bias[quantity][0] for p in pts])
    s2 = np.array([p.bias[quantity][1] ** 2 if math.isfinite(p.bias[quantity][1]) else 0.0 for p in pts])
    if np.linalg.matrix_rank(X) < X.shape[1]:
        return None

    def solve(tau: float):
        w = 1.0 / (s2 + tau**2)
        A = X.T @ (X * w[:, None])
        try:  # a feature constant over the points left (a fold without lifters) makes A singular
            beta = np.linalg.solve(A, X.T @ (w * y))
        except np.linalg.LinAlgError:
            return math.inf, None, None
        r = y - X @ beta
        sign, logdet = np.linalg.slogdet(A)
        if sign <= 0:
            return math.inf, None, None
        nll = 0.5 * (np.sum(np.log(s2 + tau**2)) + logdet + np.sum(w * r * r))
        return nll, beta, A

    scale = float(np.std(y)) + float(np.sqrt(s2.max())) + 1e-12
    lo = math.log(1e-4 * scale)
    with np.errstate(all="ignore"):  # an infinite score (a singular fold) is a valid "worse", not a warning
        res = minimize_scalar(lambda u: solve(math.exp(u))[0], bounds=(lo, math.log(10 * scale)), method="bounded")
    tau = math.exp(res.x)
    if np.all(s2 > 0) and solve(0.0)[0] <= res.fun:  # τ = 0 is the boundary the search cannot reach
        tau = 0.0
    _, beta, A = solve(tau)
    if beta is None or not math.isfinite(res.fun):
        return None
    return Fit(quantity, form, beta, np.linalg.inv(A), tau, len(pts), tuple(p.name for p in pts))


def _loo_score(points: Sequence[Point], quantity: str, form: Sequence[str]) -> float:
    """Leave-one-out negative log predictive density of ``form`` (inf: cannot be fitted)."""
    total = 0.0
    for j, p in enumerate(points):
        if quantity not in p.bias:
            continue
        f = fit([q for k, q in enumerate(points) if k != j], quantity, form)
        if f is None:
            return math.inf
        b, s = p.bias[quantity]
        mean, sd = f.predict(p.groups)
        var = sd**2 + (s**2 if math.isfinite(s) else 0.0)
        total += 0.5 * (math.log(2 * math.pi * var) + (b - mean) ** 2 / var)
    return total


#: Leave-one-out score (nats) a form must gain per feature it adds: with a dozen or two points, a
#: feature that explains one point's scatter wins on the raw score as often as one that is real.
FORM_PENALTY = 1.0


def best_form(points: Sequence[Point], quantity: str, forms: Iterable[Sequence[str]] = FORMS) -> tuple[str, ...]:
    """The form of lowest leave-one-out score on ``points``, :data:`FORM_PENALTY` per feature (ties: simpler)."""
    scored = [(_loo_score(points, quantity, f) + FORM_PENALTY * len(f), i, tuple(f)) for i, f in enumerate(forms)]
    scored = [s for s in scored if math.isfinite(s[0])]
    return min(scored)[2] if scored else ()


def ranges_of(points: Sequence[Point]) -> dict[str, tuple[float, float]]:
    """Measured ``(min, max)`` of every group over ``points`` (``db_ratio``: over the clumps)."""
    out = {}
    for g in groups_mod.GROUPS:
        vals = [p.groups[g] for p in points if g in p.groups and (g != "db_ratio" or p.groups.get("clump"))]
        if vals:
            out[g] = (min(vals), max(vals))
    return out


def outside_of(rng: dict[str, tuple[float, float]], g: dict, rel_tol: float = 1e-6) -> list[str]:
    """Every group of ``g`` outside ``rng``, as ``'name = v (measured a..b)'`` (``db_ratio`` for clumps only)."""
    bad = []
    for name, (lo, hi) in rng.items():
        if name == "db_ratio" and not g.get("clump"):
            continue
        v = g.get(name)
        if v is None:
            continue
        slack = rel_tol * max(abs(lo), abs(hi), 1.0)
        if not (lo - slack <= v <= hi + slack):
            bad.append(f"{name} = {v:.4g} (measured {lo:.4g}..{hi:.4g})")
    return bad


def calibrate(points: Sequence[Point], quantity: str, form: Sequence[str]) -> float:
    """How much the model's own interval must widen to hold for :data:`CONFIDENCE` of unseen points.

    Leave-one-out with ``form``: each point's miss over its interval's half width,
    ``|b_j − mean_j| / half_j``; the widening is the ``⌈CONFIDENCE (n + 1)⌉``-th smallest of them
    (the split-conformal rank, so the widened interval covers a new exchangeable point with at least
    that probability), never below 1. A normal scatter with one τ cannot describe drums whose biases
    differ by an order of magnitude; this makes the interval honest about it without a model of it.
    Only points inside the others' measured range count: the interval is for the scenes selection
    uses it on, which are inside (an extrapolated point's miss would widen every interval).
    """
    ratios = []
    for j, p in enumerate(points):
        if quantity not in p.bias:
            continue
        rest = [q for k, q in enumerate(points) if k != j]
        if outside_of(ranges_of(rest), p.groups):
            continue  # an extrapolation: selection refuses those, so they do not set the interval
        f = fit(rest, quantity, form)
        if f is None:
            continue
        h = held_out(f, p, quantity)
        ratios.append(abs(h["measured"] - h["predicted"]) / h["half_width"] if h["half_width"] > 0 else math.inf)
    if not ratios:
        return 1.0
    rank = min(len(ratios), math.ceil(CONFIDENCE * (len(ratios) + 1)))
    return max(1.0, sorted(ratios)[rank - 1])


def fit_calibrated(points: Sequence[Point], quantity: str, forms: Iterable[Sequence[str]] = FORMS) -> Fit | None:
    """The deployed fit of ``quantity``: form by :func:`best_form`, interval widened by :func:`calibrate`."""
    form = best_form(points, quantity, forms)
    f = fit(points, quantity, form)
    if f is not None:
        f.scale = calibrate(points, quantity, form)
    return f


def validate(points: Sequence[Point], quantity: str, forms: Iterable[Sequence[str]] = FORMS) -> list[dict]:
    """Nested leave-one-out: for each point, choose the form, fit and calibrate on the others, then
    predict it (:func:`held_out`: what can be checked of a prediction of the true bias). ``inside``:
    the point lies inside the others' measured range (selection would use the model there)."""
    forms = list(forms)
    out = []
    for j, p in enumerate(points):
        if quantity not in p.bias:
            continue
        rest = [q for k, q in enumerate(points) if k != j]
        f = fit_calibrated(rest, quantity, forms)
        if f is not None:
            out.append({**held_out(f, p, quantity), "inside": not outside_of(ranges_of(rest), p.groups)})
    return out


def held_out(f: Fit, p: Point, quantity: str) -> dict:
    """``f``'s prediction of a point it was not fitted on, against the point's measured bias.

    ``covered``: the measured bias lies within the :data:`CONFIDENCE` interval widened by the
    point's own measurement error.
    """
    b, s = p.bias[quantity]
    mean, sd = f.predict(p.groups)
    s2 = s**2 if math.isfinite(s) else 0.0
    half = f.half_width(sd, s2)
    return {
        "point": p.name,
        "measured": b,
        "measured_err": s,
        "predicted": mean,
        "half_width": half,
        "form": list(f.form),
        "covered": abs(b - mean) <= half,
        "z": (b - mean) / math.sqrt(sd**2 + s2) if sd**2 + s2 > 0 else math.nan,
    }


# --- the model a scene is judged with --------------------------------------------------------------------


@dataclass(frozen=True)
class Prediction:
    """The predicted bias of one quantity at a scene's groups, with its interval and what it rests on."""

    quantity: str
    mean: float
    lo: float
    hi: float
    form: tuple[str, ...]
    tau: float
    n: int = 0  # the points it rests on (0: not said)

    @property
    def bound(self) -> float:
        """The largest |bias| the interval allows (what an accuracy is compared with)."""
        return max(abs(self.lo), abs(self.hi))

    def to_dict(self) -> dict:
        return {
            "quantity": self.quantity,
            "bias": self.mean,
            "interval": [self.lo, self.hi],
            "confidence": CONFIDENCE,
            "bound": self.bound,
            "features": list(self.form),
            "tau": self.tau,
        }


_MODELS: dict[str, BiasModel] = {}

#: Quantities whose reduced-model bias ``--adequacy-rule pooled`` takes from every measured drum at
#: once (the mean-only fit: one bias and a between-drum scatter tau, its interval widened by the
#: split-conformal factor), each with the largest relative block error of a study's reference for
#: the study to count (the gradient ratio's slope below r_s can vanish: ratios of 10-100 +- 1000 in
#: slipping beds bound nothing). Only quantities whose held-out coverage was shown are here
#: (``benchmarks/results/issue26_bias_rule.md``: fitted on the transfer drums, the 90 % interval
#: held for 8/9 of the paper's family studies and the test set in the gradient ratio, 12/12 in the
#: negative spin; fitted on the family studies, for 14/15 and 17/19 of the transfer drums). Not the
#: wall ratios (9/19 held out: the paper's drums are more alike than the transfer drums), nor where
#: drums differ more than a resolution (wall spin, θ, the negative-spin share).
POOLED = {
    "profile.gradient_ratio_at_r_s": 0.25,
    "profile.negative_spin_min_over_omega": None,
}
_POOLED: dict[str, Prediction | None] = {}


def pooled(studies: Iterable[dict], quantity: str, knob: dict = KNOB) -> Prediction | None:
    """The bias of ``knob`` on ``quantity`` pooled over the studies' ``fit`` points, with its interval.

    The mean-only fit (form ``()``) of :func:`fit`, widened by :func:`calibrate`: where a new drum's
    bias lies with :data:`CONFIDENCE`. None for a quantity outside :data:`POOLED` or too few points.
    Cached by the points it rests on.
    """
    if quantity not in POOLED:
        return None
    pts = [p for p in points_of(studies, knob, (quantity,), POOLED) if p.role == "fit" and quantity in p.bias]
    key = repr((quantity, sorted(knob.items()), [(p.name, p.bias[quantity]) for p in pts]))
    if key not in _POOLED:
        f = fit(pts, quantity, ())
        pred = None
        if f is not None:
            f.scale = calibrate(pts, quantity, ())
            mean, sd = f.predict({})
            half = f.half_width(sd)
            pred = Prediction(quantity, mean, mean - half, mean + half, (), f.tau, f.n)
        _POOLED[key] = pred
    return _POOLED[key]


@dataclass
class BiasModel:
    """The fitted bias of one reduced model (``knob``, one of :data:`KNOBS`) per quantity, on the ``fit`` points."""

    points: list[Point]
    fits: dict[str, Fit] = field(default_factory=dict)
    knob: dict = field(default_factory=lambda: dict(KNOB))

    @classmethod
    def from_studies(cls, studies: Iterable[dict], knob: dict = KNOB) -> BiasModel:
        """Fitted on the studies' ``fit`` points; the same points give the same model (cached: a sweep
        asks once a point, and a fit with its form choice and calibration takes a second or two)."""
        pts = [p for p in points_of(studies, knob) if p.role == "fit"]
        key = repr((sorted(knob.items()), [(p.name, sorted(p.groups.items()), sorted(p.bias.items())) for p in pts]))
        if key not in _MODELS:
            model = cls(pts, knob=dict(knob))
            for q in QUANTITIES:
                f = fit_calibrated(pts, q)
                if f is not None:
                    model.fits[q] = f
            _MODELS[key] = model
        return _MODELS[key]

    def ranges(self) -> dict[str, tuple[float, float]]:
        """Measured ``(min, max)`` of every group over the fitting points (:func:`ranges_of`)."""
        return ranges_of(self.points)

    def outside(self, g: dict) -> list[str]:
        """Every group of ``g`` outside its measured range (:func:`outside_of`)."""
        return outside_of(self.ranges(), g)

    def predict(self, g: dict) -> dict[str, Prediction]:
        """Per quantity, the predicted bias at groups ``g`` and its :data:`CONFIDENCE` interval."""
        out = {}
        for q, f in self.fits.items():
            mean, sd = f.predict(g)
            half = f.half_width(sd)
            out[q] = Prediction(q, mean, mean - half, mean + half, f.form, f.tau)
        return out

    def interpolated(self, g: dict) -> list[str]:
        """The groups a prediction at ``g`` moves with (the features' groups of every fit)."""
        return sorted({FEATURES[f].group for fit_ in self.fits.values() for f in fit_.form})

    def distance(self, a: dict, b: dict) -> float:
        """Distance between two scenes' groups: each varied group scaled by its measured range
        (D/d_p, L/d_p and Fr on a log scale)."""
        rng = self.ranges()
        tot = 0.0
        for name in groups_mod.VARIED:
            lo, hi = rng.get(name, (0.0, 0.0))
            span = (hi - lo) or 1.0
            x, y = a.get(name, 0.0), b.get(name, 0.0)
            if name in ("d_over_dp", "froude", "length_over_dp") and x > 0 and y > 0:
                x, y, span = math.log(x), math.log(y), (math.log(hi / lo) if lo > 0 and hi > lo else 1.0)
            tot += ((x - y) / span) ** 2
        return math.sqrt(tot)

    def nearest(self, g: dict, k: int = 3) -> list[dict]:
        """The ``k`` measured points closest to ``g`` (:meth:`distance`)."""
        ranked = sorted(self.points, key=lambda p: self.distance(p.groups, g))[:k]
        return [
            {
                "point": p.name,
                "study": p.source,
                "distance": self.distance(p.groups, g),
                "bias": {q: list(v) for q, v in p.bias.items()},
            }
            for p in ranked
        ]

    def cpu_per_particle_step(self) -> float:
        """Median over the points of the reduced model's CPU per particle-step relative to as written."""
        vals = [p.cpu_per_particle_step for p in self.points if math.isfinite(p.cpu_per_particle_step)]
        return float(np.median(vals)) if vals else 1.0

    def to_dict(self) -> dict:
        return {
            "knob": dict(self.knob),
            "confidence": CONFIDENCE,
            "fitting_set": [p.name for p in self.points],
            "ranges": {k: list(v) for k, v in self.ranges().items()},
            "fits": {q: f.to_dict() for q, f in self.fits.items()},
        }


__all__ = [
    "CONFIDENCE",
    "FEATURES",
    "FORMS",
    "KNOB",
    "KNOBS",
    "QUANTITIES",
    "BiasModel",
    "Feature",
    "Fit",
    "Point",
    "Prediction",
    "best_form",
    "calibrate",
    "fit",
    "fit_calibrated",
    "held_out",
    "is_knob",
    "outside_of",
    "POOLED",
    "point_of",
    "points_of",
    "pooled",
    "ranges_of",
    "validate",
]
