"""Where a valid scene gives a wrong answer, by the project's own evidence: the timestep limits.

:mod:`liggghts_drum.scene` accepts every dt/t_col in (0, 1], because studies must be able to
run coarse timesteps to find where they fail. But a timestep can be stable and still wrong: on
the paper's base case t_col/5 runs to the end, "ok", with the bed slipping on the wall and the
angle of repose 2° low. :data:`DT_LIMITS` is the coarsest dt/t_col the evidence shows right, per
integrator, with the study that shows it — the one place these thresholds live.

``run`` and ``sweep`` refuse a scene beyond them (exit 2, :func:`require_accurate`) unless
``--allow-inaccurate``; whatever runs such a scene (that flag, a tradeoff study's coarse variant,
the crosscheck's stability scan) gets the warnings in ``run.json`` (``warnings``) and in the
analysis summary (``warnings``, ``inaccurate``).
"""

from __future__ import annotations

from dataclasses import dataclass

from .errors import InputError
from .scene import Scene

ALLOW = "--allow-inaccurate"


@dataclass(frozen=True)
class DtLimit:
    """The coarsest ``run.dt_fraction`` the evidence shows right for some integrators.

    Parameters
    ----------
    integrators : tuple of str
        The integrators it applies to (``verlet``: LIGGGHTS and the numpy engine's default;
        ``ab3``: the numpy engine's Adams-Bashforth 3).
    max_dt_fraction : float
        The coarsest dt/t_col shown right.
    scope : str
        Whom it applies to, in words.
    evidence : str
        What goes wrong beyond it, and where that was measured.
    min_eta_n : float
        It applies from this normal damping ratio up.
    """

    integrators: tuple[str, ...]
    max_dt_fraction: float
    scope: str
    evidence: str
    min_eta_n: float = 0.0

    def broken_by(self, scene: Scene, integrator: str) -> bool:
        # 1e-9: a dt_fraction written as 0.1 for 1/10 is at the limit, not beyond it.
        return (
            integrator in self.integrators
            and scene.contact.eta_n >= self.min_eta_n
            and scene.run.dt_fraction > self.max_dt_fraction * (1 + 1e-9)
        )

    def allowed(self) -> str:
        return f"at most {self.max_dt_fraction:.4g} (t_col/{1 / self.max_dt_fraction:.3g}) {self.scope}"


#: Strictest first; a scene is held to every limit that applies to it.
DT_LIMITS: tuple[DtLimit, ...] = (
    # docs/crosscheck.md, "Stability" (head-on collision): at eta_n = 0.9 the restitution is off by
    # -7.3 % at t_col/30 and +302 % at t_col/10 (-2.4 % at t_col/100); at eta_n = 0.98 by 48 % at
    # t_col/30 and 6 % at t_col/100. Near critical damping the no-attraction cap ends the contact
    # long before t_col, so the dt rule must be finer.
    DtLimit(
        ("verlet", "ab3"),
        1 / 100,
        "near critical damping (contact.eta_n >= 0.9)",
        "the restitution is off by 7-48 % at t_col/30 there (docs/crosscheck.md, stability)",
        min_eta_n=0.9,
    ),
    # docs/crosscheck.md, "Stability", full set: the drum TVP of AB3 at t_col/10 is 0.70 omega R RMS
    # away from its own t_col/30 run (Verlet: 0.15); t_col/30 is within the stated error for every
    # integrator, and AB3 fails outright from t_col/3.
    DtLimit(
        ("ab3",),
        1 / 30,
        "for Adams-Bashforth 3 (engine.integrator = 'ab3')",
        "its drum TVP is off by 0.7 omega R at t_col/10 (docs/crosscheck.md, stability)",
    ),
    # docs/tradeoff.md, base-case study (docs/tradeoff/base/, 19,380 spheres): t_col/10 keeps TVP,
    # spin, theta and wall slip within the block errors of the paper's t_col/30; t_col/5 is stable
    # but wrong: theta 26.75 against 28.79 deg, wall velocity ratio 0.839 against 0.920 (the bed
    # slips, regime "slipping"), TVP 37x its error bars. LIGGGHTS loses atoms from t_col/3.
    DtLimit(
        ("verlet",),
        1 / 10,
        "for velocity Verlet (LIGGGHTS, numpy 'verlet')",
        "at t_col/5 the base case's bed slips on the wall and its angle of repose is 2 deg low "
        "(docs/tradeoff.md, base-case study)",
    ),
)


def broken_limits(scene: Scene, integrator: str) -> list[DtLimit]:
    """The limits of :data:`DT_LIMITS` that ``scene``, run with ``integrator``, is beyond."""
    return [lim for lim in DT_LIMITS if lim.broken_by(scene, integrator)]


def accuracy_warnings(scene: Scene, integrator: str) -> list[str]:
    """One line per limit ``scene`` is beyond (empty: within the evidence)."""
    v = scene.run.dt_fraction
    return [
        f"run.dt_fraction = {v:.4g} (t_col/{1 / v:.3g}) is outside the evidence, which allows {lim.allowed()}: "
        f"{lim.evidence}"
        for lim in broken_limits(scene, integrator)
    ]


def require_accurate(scene: Scene, integrator: str, allow_inaccurate: bool, *, where: str = "") -> list[str]:
    """Refuse ``scene`` beyond a limit unless ``allow_inaccurate``; return its warnings.

    Parameters
    ----------
    scene : Scene
    integrator : str
        The integrator its engine uses (:meth:`liggghts_drum.engines.Engine.integrator`).
    allow_inaccurate : bool
        The user's ``--allow-inaccurate``.
    where : str
        Prefix of the key in the message (e.g. the sweep point's name).

    Raises
    ------
    InputError
        Naming ``run.dt_fraction``, its value, the limit and the evidence (exit 2).
    """
    broken = broken_limits(scene, integrator)
    if broken and not allow_inaccurate:
        lim = broken[0]
        raise InputError(
            f"{where}run.dt_fraction",
            scene.run.dt_fraction,
            f"{lim.allowed()}: {lim.evidence}; or {ALLOW} to run it with a warning in run.json",
        )
    return accuracy_warnings(scene, integrator)
