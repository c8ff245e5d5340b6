"""Synthetic drum beds with known answers, for tests and the benchmark.

A bed is a set of sphere centres drawn uniformly in the circular segment below a flat
free surface at angle θ and distance ``r_s`` from the axis (canonical frame: drum
counter-clockwise about +z, gravity -y; see :mod:`.base`). Velocities and spins follow a
prescribed field, so the analysis must recover θ, ``r_s``, the profile, the fit
parameters and the wall ratios.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..frames import write_dump
from .base import surface_axes

__all__ = ["segment_bed", "rigid_fields", "rigid_beds", "nakagawa_fields", "write_bed_dump"]


def segment_bed(
    n: int,
    rng: np.random.Generator,
    *,
    radius_m: float = 0.05,
    length_m: float = 0.03,
    theta_deg: float = 25.0,
    r_s_m: float = 0.0075,
    particle_radius_m: float = 0.0015,
    wall_gap: float = 2.5,
) -> dict:
    """Centres of ``n`` particles uniform in the segment ``r ≥ r_s``, ``ρ ≤ R - wall_gap·a``.

    Returns a dict with ``x, y, z, radius`` arrays.
    """
    _, nrm = surface_axes(math.radians(theta_deg))
    rmax = radius_m - wall_gap * particle_radius_m
    xs, ys = [], []
    got = 0
    while got < n:
        m = 4 * (n - got) + 64
        px, py = rng.uniform(-rmax, rmax, m), rng.uniform(-rmax, rmax, m)
        ok = (px**2 + py**2 <= rmax**2) & (px * nrm[0] + py * nrm[1] >= r_s_m)
        xs.append(px[ok])
        ys.append(py[ok])
        got += int(ok.sum())
    x = np.concatenate(xs)[:n]
    y = np.concatenate(ys)[:n]
    z = rng.uniform(-0.5 * length_m, 0.5 * length_m, n)
    return {"x": x, "y": y, "z": z, "radius": np.full(n, particle_radius_m)}


def rigid_fields(bed: dict, omega_radps: float) -> dict:
    """Rigid rotation ``v = Ω ẑ × p``, spin ``Ω``."""
    n = len(bed["x"])
    return {
        "vx": -omega_radps * bed["y"],
        "vy": omega_radps * bed["x"],
        "vz": np.zeros(n),
        "omegaz": np.full(n, omega_radps),
    }


def rigid_beds(
    seed: int = 0, n: int = 600, *, omega_radps: float = math.pi / 3, theta_deg: float = 25.0, r_s_m: float = 0.0075
) -> Callable[[int], dict]:
    """A ``make(k)`` for :func:`write_bed_dump`: a new :func:`segment_bed` of ``n`` particles each
    frame, in rigid rotation at ``omega_radps`` (default 10 rpm), from a generator seeded ``seed``."""
    rng = np.random.default_rng(seed)

    def make(k: int) -> dict:
        bed = segment_bed(n, rng, theta_deg=theta_deg, r_s_m=r_s_m)
        bed.update(rigid_fields(bed, omega_radps))
        return bed

    return make


def nakagawa_fields(bed: dict, theta_deg: float, r0_m: float, vm_mps: float, omega_hat_radps: float) -> dict:
    """Velocity ``V(r) t`` with ``V`` from eq. (1), spin ``Ω̂``."""
    t, nrm = surface_axes(math.radians(theta_deg))
    r = bed["x"] * nrm[0] + bed["y"] * nrm[1]
    v = np.where(r < r0_m, vm_mps * (1 - r / r0_m) ** 2, 0.0) - omega_hat_radps * r
    n = len(r)
    return {"vx": v * t[0], "vy": v * t[1], "vz": np.zeros(n), "omegaz": np.full(n, omega_hat_radps)}


def write_bed_dump(
    path,
    frames: int,
    make: Callable[[int], dict],
    *,
    radius_m: float = 0.05,
    length_m: float = 0.03,
    periodic_z: bool = True,
    step0: int = 0,
    dstep: int = 1000,
    density: float = 2500.0,
) -> None:
    """Write ``frames`` frames to one dump file; ``make(k)`` returns the frame's columns
    (``x y z vx vy vz omegaz radius`` at least)."""
    box = [[-radius_m, radius_m], [-radius_m, radius_m], [-0.5 * length_m, 0.5 * length_m]]
    bnd = ("ff", "ff", "pp" if periodic_z else "ff")
    for k in range(frames):
        c = make(k)
        n = len(c["x"])
        zeros = np.zeros(n)
        cols = {
            "id": np.arange(1, n + 1),
            "type": np.ones(n, dtype=np.int64),
            "x": c["x"],
            "y": c["y"],
            "z": c["z"],
            "vx": c["vx"],
            "vy": c["vy"],
            "vz": c["vz"],
            "omegax": c.get("omegax", zeros),
            "omegay": c.get("omegay", zeros),
            "omegaz": c["omegaz"],
            "radius": c["radius"],
            "mass": density * 4.0 / 3.0 * math.pi * c["radius"] ** 3,
        }
        write_dump(path, step0 + k * dstep, cols, box, boundary=bnd, append=k > 0, float_format="%.8g")
