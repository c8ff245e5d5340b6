"""The slip map's figures (PNG + SVG through :mod:`liggghts_drum.figstyle`), from the table's rows only.

* ``regime_map``: the regime of every sphere point at the map's base rotation rate over fill and
  μ_w (marker by :data:`~.table.REGIME_CLASS`), Mellmann's μ_w* (eq. (5)) from each fill's measured
  θ and ε (solid) and from a flat surface's ε(f) at the mean measured θ (dashed), and the wall
  friction the contacts mobilise, μ_w·|F_t|/(μ_w F_n) = ⟨|F_t|/F_n⟩ (×, joined to its point).
* ``wall_vs_fill``: the wall-contact quantities of the same points against fill, one line per μ_w,
  block errors as bars.
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np

from .. import figstyle as fs
from ..physics import mellmann_critical_wall_friction, segment_half_angle

#: Marker and colour per regime class (others: grey).
STYLE = {
    "no slip": dict(marker="o", color="tab:blue"),
    "wall-layer slip": dict(marker="^", color="tab:orange"),
    "bulk slide": dict(marker="s", color="tab:red"),
}
OTHER = dict(marker="D", color="0.6")
#: Height (μ_w) of the centre of the label of the region where Mellmann's rule has the bed slide.
SLIDES_Y = 0.045


def _fin(v) -> bool:
    return isinstance(v, float) and math.isfinite(v)


def map_points(rows: list[dict]) -> list[dict]:
    """The spheres at the most common rotation rate (the fill x mu plane of the map)."""
    spheres = [r for r in rows if r["shape"] == "sphere"]
    if not spheres:
        return []
    rpm = Counter(r["rpm"] for r in spheres).most_common(1)[0][0]
    return [r for r in spheres if r["rpm"] == rpm]


def _fill(r: dict) -> float:
    return r["fill"] if _fin(r["fill"]) else r["fill_nominal"]


def regime_map(path: Path, rows: list[dict]) -> list[Path]:
    """Regime over fill x μ_w with Mellmann's μ_w* line; returns the files written."""
    pts = map_points(rows)
    fig, ax = fs.subplots(figsize=(6.0, 4.4))
    seen, slides = set(), None
    for r in pts:
        cls = r["regime_class"] if r["regime"] else "not run yet"
        st = STYLE.get(cls, OTHER)
        x, y = _fill(r), r["mu_w"]
        label = cls if cls not in seen else None
        seen.add(cls)
        filled = bool(r["regime"])
        ax.plot(
            [x],
            [y],
            ls="none",
            ms=8,
            marker=st["marker"],
            mec=st["color"],
            mfc=st["color"] if filled else "none",
            label=label,
            zorder=4,
        )
        m = r.get("mobilised_wall_friction", math.nan)
        if _fin(m):
            ax.plot([x, x], [y, m], color=st["color"], lw=0.6, zorder=2)
            ax.plot(
                [x],
                [m],
                ls="none",
                marker="x",
                ms=5,
                color="black",
                zorder=5,
                label="mobilised ⟨|F_t|/F_n⟩ of the wall contacts" if "mob" not in seen else None,
            )
            seen.add("mob")
    # Mellmann's line: mu_w* from each point's measured theta, eps and f, through the points of the
    # most common mu (the fill series); the other points' own mu_w* as short dashes
    crit_pts = [r for r in pts if _fin(r["mellmann_mu_w_crit"])]
    if crit_pts:
        mu_line = Counter(r["mu_w"] for r in crit_pts).most_common(1)[0][0]
        line = sorted((_fill(r), r["mellmann_mu_w_crit"]) for r in crit_pts if r["mu_w"] == mu_line)
        xs, ys = [a for a, _ in line], [b for _, b in line]
        ax.plot(xs, ys, color="black", lw=1.4, zorder=3,
                label=f"Mellmann μ_w*, eq. (5), measured θ, ε (points at μ = {mu_line:g}; slip below)")  # fmt: skip
        others = [r for r in crit_pts if r["mu_w"] != mu_line]
        if others:
            ax.plot([_fill(r) for r in others], [r["mellmann_mu_w_crit"] for r in others], ls="none", marker="_",
                    ms=14, mew=1.4, color="black", zorder=3, label="μ_w* of the points at other μ")  # fmt: skip
        thetas = [r["theta_deg"] for r in crit_pts]
        froude = pts[0]["froude"]
        f = np.linspace(min(xs + [0.1]) - 0.02, max(xs + [0.5]) + 0.02, 100)
        f = f[(f > 0.02) & (f < 0.98)]
        crit = [
            mellmann_critical_wall_friction(segment_half_angle(v), math.radians(np.mean(thetas)), v, froude) for v in f
        ]
        ax.plot(f, crit, color="black", lw=0.9, ls="--", label=f"eq. (5), flat surface, θ = {np.mean(thetas):.1f}°")
        ax.fill_between(f, 0, crit, color="0.9", zorder=0)
        # the label goes where the shading is tall enough for it (else under the whole curve), once the limits are final
        tall = f[np.asarray(crit) >= 2 * SLIDES_Y]
        slides = (tall.min(), tall.max()) if tall.size else (f.min(), f.max())
    ax.set_xlabel("fill level $f$ (measured)")
    ax.set_ylabel("wall friction $\\mu_w$ ($=\\mu_p$)")
    ax.set_ylim(0, max([1.1] + [r["mu_w"] * 1.1 for r in pts]))
    if slides is not None:  # inside the shaded region and the axes, wrapped to its width
        fs.label_region(ax, *slides, SLIDES_Y, "Mellmann: the bed slides ($\\mu_w < \\mu_w^*$)", fontsize=8)
    rpm = pts[0]["rpm"] if pts else math.nan
    ax.set_title(
        f"regime of the wall layer, spheres at {rpm:g} rpm (Fr = {pts[0]['froude']:.2g})" if pts else "no points"
    )
    fs.legend_below([ax], ncol=2, offset=-0.14)
    return fs.save(fig, path)


#: (column, axis label) of the wall-vs-fill panels.
PANELS = (
    ("wall_slip", "wall slip $s = 1 - v/v_{rigid}$"),
    ("layer_slip", "layer slip $(\\Omega_1 - \\Omega_2)/\\omega$"),
    ("spin_over_omega", "wall-layer spin / $\\Omega$"),
    ("mobilised_friction", "mobilised friction $|F_t|/(\\mu_w F_n)$"),
    ("sliding_fraction", "sliding fraction of wall contacts"),
    ("layer_wall_torque_nm_per_m", "wall layer's wall torque (N m / m)"),
)


def _errorbar(ax, x, sel: list[dict], key: str, sign: float, **style) -> None:
    """``sign`` x column ``key`` of the rows ``sel`` at ``x`` with its ``_err`` bars (finite values only)."""
    y = sign * np.array([r.get(key, math.nan) for r in sel], float)
    e = np.array([r.get(key + "_err", math.nan) for r in sel], float)
    ok = np.isfinite(y)
    if ok.any():
        ax.errorbar(x[ok], y[ok], yerr=np.where(np.isfinite(e), e, 0)[ok], ms=4, lw=1, capsize=2, **style)


def wall_vs_fill(path: Path, rows: list[dict]) -> list[Path]:
    """The wall-contact quantities against fill, one line per μ_w; returns the files written."""
    pts = map_points(rows)
    fig, axes = fs.subplots(2, 3, figsize=(10.5, 6.4), sharex=True)
    mus = sorted({r["mu_w"] for r in pts})
    for j, mu in enumerate(mus):
        sel = sorted((r for r in pts if r["mu_w"] == mu), key=_fill)
        colour, marker = fs.COLOURS[j % len(fs.COLOURS)], fs.MARKERS[j % len(fs.MARKERS)]
        x = np.array([_fill(r) for r in sel])
        for ax, (key, _) in zip(axes.flat, PANELS, strict=True):
            label = f"$\\mu_w = \\mu_p$ = {mu:g}" if key == "wall_slip" else None
            _errorbar(ax, x, sel, key, 1.0, color=colour, marker=marker, label=label)
            if key == "layer_wall_torque_nm_per_m":  # what the layer passes on: -T_bed, open markers
                _errorbar(ax, x, sel, "layer_torque_from_bed_nm_per_m", -1.0, color=colour, marker=marker,
                          mfc="none", ls="--")  # fmt: skip
    axes.flat[-1].plot(
        [], [], color="0.3", marker="o", mfc="none", ls="--", label="passed to the bed above, $-T_{bed}$"
    )
    for ax, (key, label) in zip(axes.flat, PANELS, strict=True):
        ax.set_ylabel(label, fontsize=8)
        if key in ("wall_slip", "layer_slip"):
            ax.axhline(0, color=fs.PAPER_COLOUR, lw=0.8)
        if key == "wall_slip":
            ax.axhline(0.1, color=fs.PAPER_COLOUR, lw=0.8, ls=":", label="regime rule: slip above 0.1")
        if key == "spin_over_omega":
            ax.axhline(1, color=fs.PAPER_COLOUR, lw=0.8, ls=":", label="rigid rotation (spin = Ω)")
        if key in ("mobilised_friction", "sliding_fraction"):
            ax.set_ylim(0, 1.05)
    for ax in axes[-1]:
        ax.set_xlabel("fill level $f$ (measured)")
    rpm = pts[0]["rpm"] if pts else math.nan
    fig.suptitle(f"wall contacts against fill, spheres at {rpm:g} rpm (± block errors)", fontsize=10)
    handles, labels = {}, []
    for ax in axes.flat:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in handles:
                handles[lab] = h
                labels.append(lab)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    if labels:  # one legend below every panel, where it hides no data
        fig.legend([handles[k] for k in labels], labels, loc="lower center", ncol=4, frameon=False, fontsize=8)
    return fs.save(fig, path)
