"""STL mesh of the drum's cylindrical wall, generated in Python.

The wall is a regular ``N``-gon prism along z. Its vertex radius is chosen so that the polygon has
the circle's area (:func:`liggghts_drum.physics.polygon_vertex_radius`): the faceted drum holds the
same bed as the smooth one. Vertex ``k`` sits at angle ``2 pi k / N`` at t = 0, the same convention
the numpy engine uses, so both engines see the same facets. Normals point inwards (towards the
axis), the side the particles are on.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import physics


def cylinder_triangles(radius_m: float, length_m: float, n_facets: int, n_axial: int = 1) -> np.ndarray:
    """Triangles of the faceted cylinder, shape ``(2 * n_facets * n_axial, 3, 3)``.

    Parameters
    ----------
    radius_m : float
        Radius of the smooth drum the polygon stands for.
    length_m : float
        Length along z; the wall spans ``-L/2 .. L/2``.
    n_facets : int
        Number of flat panels around the circumference.
    n_axial : int
        Panels along z (1 is enough for LIGGGHTS; more keeps triangles less elongated).
    """
    rv = physics.polygon_vertex_radius(radius_m, n_facets)
    ang = 2.0 * math.pi * np.arange(n_facets + 1) / n_facets
    x, y = rv * np.cos(ang), rv * np.sin(ang)
    z = np.linspace(-0.5 * length_m, 0.5 * length_m, n_axial + 1)
    tris = []
    for j in range(n_axial):
        z0, z1 = z[j], z[j + 1]
        for k in range(n_facets):
            a = (x[k], y[k], z0)
            b = (x[k + 1], y[k + 1], z0)
            c = (x[k + 1], y[k + 1], z1)
            d = (x[k], y[k], z1)
            # Counter-clockwise seen from inside: the right-hand normal points to the axis.
            tris.append((a, c, b))
            tris.append((a, d, c))
    return np.asarray(tris, dtype=float)


def write_ascii_stl(path: str | Path, triangles: np.ndarray, name: str = "drum") -> Path:
    """Write triangles as an ASCII STL (the format ``fix mesh/surface`` reads)."""
    path = Path(path)
    e1 = triangles[:, 1] - triangles[:, 0]
    e2 = triangles[:, 2] - triangles[:, 0]
    normals = np.cross(e1, e2)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    lines = [f"solid {name}"]
    for n, t in zip(normals, triangles):
        lines.append(f"  facet normal {n[0]:.9e} {n[1]:.9e} {n[2]:.9e}")
        lines.append("    outer loop")
        lines.extend(f"      vertex {v[0]:.9e} {v[1]:.9e} {v[2]:.9e}" for v in t)
        lines.append("    endloop")
        lines.append("  endfacet")
    lines.append(f"endsolid {name}")
    path.write_text("\n".join(lines) + "\n")
    return path
