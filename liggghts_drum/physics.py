"""Closed forms of the contact model and of the drum geometry.

Everything here is a pure function of numbers, so each can be unit-tested against a hand
calculation. Notation follows Third et al. (2010), §2: a per-particle stiffness ``k_n`` becomes the
pair stiffness ``k_nij = k_n / 2`` between equal particles (and against the wall, which has the
particles' properties); the damping factor ``eta`` is the damping ratio of the damped linear spring
of eq. (2), i.e. the dashpot coefficient is ``c = 2 eta sqrt(m_ij k_ij)``.
"""

from __future__ import annotations

import math

import numpy as np


def pair_stiffness(k_i: float, k_j: float | None = None) -> float:
    """Series stiffness ``1/k_ij = 1/k_i + 1/k_j`` (eq. 2); equal particles give ``k_i / 2``."""
    k_j = k_i if k_j is None else k_j
    return k_i * k_j / (k_i + k_j)


def effective_mass(m_i: float, m_j: float | None = None) -> float:
    """Reduced mass ``1/m_ij = 1/m_i + 1/m_j``; ``m_j=None`` means a wall (infinite mass)."""
    if m_j is None or math.isinf(m_j):
        return m_i
    return m_i * m_j / (m_i + m_j)


def dashpot_coefficient(eta: float, m_ij: float, k_ij: float) -> float:
    """Dashpot coefficient ``c = 2 eta sqrt(m_ij k_ij)`` in N s/m, so that ``eta`` is the damping ratio."""
    return 2.0 * eta * math.sqrt(m_ij * k_ij)


def gamma_per_mass(eta: float, m_ij: float, k_ij: float) -> float:
    """LIGGGHTS ``gamman``/``gammat`` for ``hooke/stiffness`` without ``absolute_damping``.

    LIGGGHTS multiplies gamma by the pair's effective mass, so ``gamma = c / m_ij
    = 2 eta sqrt(k_ij / m_ij)`` in 1/s reproduces the dashpot ``c`` for that effective mass.
    """
    return dashpot_coefficient(eta, m_ij, k_ij) / m_ij


def collision_time(k_ij: float, m_ij: float, eta: float) -> float:
    """Duration of a damped linear-spring contact, ``pi / (omega_0 sqrt(1 - eta^2))``.

    The contact ends when the overlap returns to zero; for eta < 1 that is half a damped period.
    (With the no-attraction cap of eq. (2) the force reaches zero slightly earlier; this is the
    textbook value the paper's ``dt <= t_col / 30`` refers to.)
    """
    if not 0.0 <= eta < 1.0:
        raise ValueError(f"eta must be in [0, 1) for a finite collision time, got {eta}")
    omega0 = math.sqrt(k_ij / m_ij)
    return math.pi / (omega0 * math.sqrt(1.0 - eta * eta))


def restitution(eta: float) -> float:
    """Normal coefficient of restitution of the damped linear spring, ``exp(-pi eta / sqrt(1 - eta^2))``."""
    if not 0.0 <= eta < 1.0:
        raise ValueError(f"eta must be in [0, 1), got {eta}")
    return math.exp(-math.pi * eta / math.sqrt(1.0 - eta * eta))


def no_attraction_contact(eta: float) -> tuple[float, float]:
    """Restitution and duration of a contact under eq. (2)'s ``max(0, ...)``, in closed form.

    With the force never attractive, the spring-dashpot force reaches zero while the overlap is
    still positive, at ``omega_d t* = pi - atan2(2 eta omega_d, 1 - 2 eta^2)`` (``omega_0 = 1``).
    From then on the particles separate freely at the velocity they had, so the restitution is
    ``-x'(t*) / v0`` and the contact lasts ``t* + x(t*) / |x'(t*)|``. This is the model LIGGGHTS
    runs with ``limitForce on`` (measured e = 0.543 at eta = 0.22, against 0.492 for the
    textbook linear spring).

    Returns
    -------
    (e, tau)
        Restitution coefficient and contact duration in units of ``1 / omega_0 = sqrt(m/k)``.
    """
    if not 0.0 <= eta < 1.0:
        raise ValueError(f"eta must be in [0, 1), got {eta}")
    if eta == 0.0:
        return 1.0, math.pi
    wd = math.sqrt(1.0 - eta * eta)
    phase = math.pi - math.atan2(2.0 * eta * wd, 1.0 - 2.0 * eta * eta)
    t = phase / wd
    decay = math.exp(-eta * t)
    x = decay * math.sin(phase) / wd
    v = decay * (math.cos(phase) - eta / wd * math.sin(phase))
    return -v, t + x / -v


def sphere_volume(d: float | np.ndarray) -> float | np.ndarray:
    """Volume of a sphere of diameter ``d``."""
    return math.pi / 6.0 * np.asarray(d) ** 3 if isinstance(d, np.ndarray) else math.pi / 6.0 * d**3


# --- eq. (4): p(d) = dmin dmax / (dmax - dmin) / d^2 on [dmin, dmax] -------------------------------


def size_distribution_pdf(d: np.ndarray, d_min: float, d_max: float) -> np.ndarray:
    """Probability density of eq. (4); zero outside the bounds."""
    d = np.asarray(d, dtype=float)
    c = d_min * d_max / (d_max - d_min)
    return np.where((d >= d_min) & (d <= d_max), c / np.maximum(d, 1e-300) ** 2, 0.0)


def size_distribution_cdf(d: np.ndarray, d_min: float, d_max: float) -> np.ndarray:
    """Cumulative distribution of eq. (4): ``C (1/d_min - 1/d)``, clipped to [0, 1]."""
    d = np.clip(np.asarray(d, dtype=float), d_min, d_max)
    c = d_min * d_max / (d_max - d_min)
    return np.clip(c * (1.0 / d_min - 1.0 / d), 0.0, 1.0)


def sample_sizes(n: int, d_min: float, d_max: float, rng: np.random.Generator) -> np.ndarray:
    """Draw ``n`` diameters from eq. (4) by inversion: ``1/d`` is uniform on [1/d_max, 1/d_min]."""
    if d_min == d_max:
        return np.full(n, d_min)
    inv = rng.uniform(1.0 / d_max, 1.0 / d_min, size=n)
    return 1.0 / inv


def size_moment(k: int, d_min: float, d_max: float) -> float:
    """``E[d^k]`` under eq. (4), closed form (k = 1 is a logarithm)."""
    if d_min == d_max:
        return d_min**k
    c = d_min * d_max / (d_max - d_min)
    if k == 1:
        return c * math.log(d_max / d_min)
    return c * (d_max ** (k - 1) - d_min ** (k - 1)) / (k - 1)


# --- two-sphere clumps ------------------------------------------------------------------------------


def clump_properties(d_p: float, d_b: float, density: float) -> dict:
    """Exact mass, centre of mass and inertia of two touching spheres (no overlap).

    The big sphere (diameter ``d_p``) sits at the origin and the small one (``d_b``) at
    ``(a + b) e_x`` with ``a = d_p/2``, ``b = d_b/2``; the clump axis is x.

    Returns
    -------
    dict
        ``mass_kg``, ``volume_m3``, ``com_m`` (x offset of the centre of mass from the big
        sphere's centre), ``inertia_kgm2`` = (I_axial, I_transverse, I_transverse) about the
        centre of mass, principal axes x, y, z; ``offsets_m``: the two sphere centres relative to
        the centre of mass along x.
    """
    a, b = 0.5 * d_p, 0.5 * d_b
    m1 = density * 4.0 / 3.0 * math.pi * a**3
    m2 = density * 4.0 / 3.0 * math.pi * b**3
    m = m1 + m2
    sep = a + b
    xc = m2 * sep / m
    i_axial = 0.4 * (m1 * a * a + m2 * b * b)
    i_trans = i_axial + m1 * xc * xc + m2 * (sep - xc) ** 2
    return {
        "mass_kg": m,
        "volume_m3": m / density,
        "com_m": xc,
        "inertia_kgm2": (i_axial, i_trans, i_trans),
        "offsets_m": (-xc, sep - xc),
    }


def equal_volume_big_diameter(d_equiv: float, db_ratio: float) -> float:
    """Big-sphere diameter ``d_p`` of a clump (``d_b = db_ratio d_p``) with the volume of a sphere ``d_equiv``."""
    return d_equiv / (1.0 + db_ratio**3) ** (1.0 / 3.0)


# --- drum geometry ----------------------------------------------------------------------------------


def segment_fill_fraction(eps_rad: float) -> float:
    """Fraction of a circle's area in a segment of half-angle ``eps``: ``(eps - sin eps cos eps) / pi``."""
    return (eps_rad - math.sin(eps_rad) * math.cos(eps_rad)) / math.pi


def segment_half_angle(fill: float) -> float:
    """Inverse of :func:`segment_fill_fraction` (bisection; monotone on [0, pi])."""
    if not 0.0 <= fill <= 1.0:
        raise ValueError(f"fill must be in [0, 1], got {fill}")
    lo, hi = 0.0, math.pi
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if segment_fill_fraction(mid) < fill:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def froude_number(omega_radps: float, diameter_m: float, g: float) -> float:
    """``Fr = omega^2 D / (2 g)`` as in the paper's eq. (5)."""
    return omega_radps**2 * diameter_m / (2.0 * g)


def mellmann_critical_wall_friction(eps_rad: float, theta_rad: float, fill: float, froude: float) -> float:
    """Mellmann's critical wall friction, eq. (5): ``2 sin^3(eps) sin(theta) / (3 pi f (1 + Fr))``."""
    return 2.0 * math.sin(eps_rad) ** 3 * math.sin(theta_rad) / (3.0 * math.pi * fill * (1.0 + froude))


def rpm_to_radps(rpm: float) -> float:
    """Revolutions per minute to rad/s."""
    return rpm * 2.0 * math.pi / 60.0


def polygon_vertex_radius(radius_m: float, n_facets: int) -> float:
    """Vertex radius of an ``n``-gon with the same area as the circle of ``radius_m``.

    A faceted wall of this polygon encloses the same cross-section as the smooth drum, so the
    fill level of a given particle count is unchanged by the facet count.
    """
    n = n_facets
    return radius_m * math.sqrt(2.0 * math.pi / (n * math.sin(2.0 * math.pi / n)))
