"""The slip map's figures (PNG + SVG through :mod:`liggghts_drum.figstyle`), from the table's rows only.

* ``regime_map``: the regime of every sphere point at the map's base rotation rate over fill and
  μ_w (marker by :data:`~.table.REGIME_CLASS`), Mellmann's μ_w* (eq. (5)) from each fill's measured
  θ and ε (solid) and from a flat surface's ε(f) at the mean measured θ (dashed), and the wall
  friction the contacts mobilise, μ_w·|F_t|/(μ_w F_n) = ⟨|F_t|/F_n⟩ (×, joined to its point).
* ``wall_vs_fill``: the wall-contact quantities of the same points against fill, one line per μ_w,
  block errors as bars.
* ``wall_along_arc``: the fill series' wall layer along the arc (each point's ``wall_arc.csv``,
  :mod:`liggghts_drum.analysis.wall_arc`, from where its row came: workspace or store): slip, spin
  and mobilised friction against the position on the wall, with φ_u = ε + θ and the measured arc end.
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np

from .. import figstyle as fs
from ..analysis.io import WALL_ARC_CSV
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


def _mu_alike(r: dict) -> bool:
    """μ_p = μ_w (the map before issue 23's friction series; a row without μ_p counts as alike)."""
    return math.isclose(r.get("mu_p", r["mu_w"]), r["mu_w"])


def _fill(r: dict) -> float:
    return r["fill"] if _fin(r["fill"]) else r["fill_nominal"]


def regime_map(path: Path, rows: list[dict]) -> list[Path]:
    """Regime over fill x μ_w with Mellmann's μ_w* line; returns the files written."""
    pts = map_points(rows)
    fig, ax = fs.subplots(figsize=(6.0, 4.4))
    seen, slides, apart = set(), None, []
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
        if not _mu_alike(r):  # the wall's friction apart from the grains' (issue 23)
            apart.append((x, y, f"μ_p {r['mu_p']:g}"))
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
        on_line = [r for r in crit_pts if r["mu_w"] == mu_line and _mu_alike(r)]
        line = sorted((_fill(r), r["mellmann_mu_w_crit"]) for r in on_line)
        xs, ys = [a for a, _ in line], [b for _, b in line]
        ax.plot(xs, ys, color="black", lw=1.4, zorder=3,
                label=f"Mellmann μ_w*, eq. (5), measured θ, ε (points at μ = {mu_line:g}; slip below)")  # fmt: skip
        others = [r for r in crit_pts if r not in on_line]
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
    ax.set_ylabel("wall friction $\\mu_w$ ($=\\mu_p$ unless marked)")
    ax.set_ylim(0, max([1.1] + [r["mu_w"] * 1.1 for r in pts]))
    if apart:  # once the limits are final: labels that do not overlap
        fs.annotate_apart(ax, *zip(*apart, strict=True), fontsize=6)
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
    """The wall-contact quantities against fill, one line per μ_w = μ_p (points of μ_p ≠ μ_w apart, unjoined);
    returns the files written."""
    pts = map_points(rows)
    fig, axes = fs.subplots(2, 3, figsize=(10.5, 6.4), sharex=True)
    same = [r for r in pts if _mu_alike(r)]
    apart = sorted((r for r in pts if r not in same), key=_fill)  # the friction series (issue 23): no line
    if apart:
        x = np.array([_fill(r) for r in apart])
        for ax, (key, _) in zip(axes.flat, PANELS, strict=True):
            label = "$\\mu_p \\neq \\mu_w$ (docs/slip.md § Prediction from inputs)" if key == "wall_slip" else None
            _errorbar(ax, x, apart, key, 1.0, color="0.55", marker="D", mfc="none", ls="none", label=label)
    mus = sorted({r["mu_w"] for r in same})
    for j, mu in enumerate(mus):
        sel = sorted((r for r in same if r["mu_w"] == mu), key=_fill)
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


#: (``wall_arc.csv`` column, label key of :data:`liggghts_drum.figstyle.LABELS`) of the along-the-arc panels.
ARC_PANELS = (
    ("slip", "wall_arc.slip"),
    ("spin_over_omega", "wall_arc.spin_over_omega"),
    ("mobilised_friction", "wall_arc.mobilised_friction"),
)
#: The series whose points :func:`wall_along_arc` draws (the map's fill series).
ARC_SERIES = "fill"


def _on_line(phi, y, at: float, reach: float = 2.5) -> float:
    """``y`` at ``phi = at``, linear between the finite points, the end value within ``reach`` (half a
    bin) past an end; NaN further off the line."""
    ok = np.isfinite(phi) & np.isfinite(y)
    if not ok.any() or not (phi[ok].min() - reach <= at <= phi[ok].max() + reach):
        return math.nan
    return float(np.interp(at, phi[ok], y[ok]))


def wall_along_arc(path: Path, rows: list[dict]) -> list[Path]:
    """The fill series' wall layer against the position on the wall φ; returns the files written.

    Three panels against φ (from the drum's bottom, positive toward the rising side): the wall slip
    s(φ) with the regime rule's 0.1, the wall layer's spin over Ω (log scale; symmetric log when an
    arc's end spins backwards) and the mobilised friction ⟨|F_t|/(μ_w F_n)⟩, one line per point of
    the fill series coloured by its measured fill, over the bins holding at least
    :data:`liggghts_drum.plots.ARC_MIN_FRACTION` of the peak contacts. On each line: φ_u = ε + θ
    (open diamond; on the panel's top edge where it lies past the drawn arc) and the measured upper
    end of the wetted arc (filled triangle). Points without ``wall_arc.csv`` (analysed before it)
    are left out; the title says how many of the series are shown.
    """
    from matplotlib import colormaps
    from matplotlib.colors import Normalize
    from matplotlib.ticker import NullLocator

    from ..analysis.io import read_table
    from ..plots import ARC_MIN_FRACTION

    series = [r for r in rows if ARC_SERIES in str(r.get("series", "")).split(";")]
    shown = sorted((r for r in series if r.get("wall_arc_csv")), key=_fill)
    fig, axes = fs.subplots(3, 1, figsize=(6.2, 7.6), sharex=True)
    fills = [_fill(r) for r in shown]
    norm = Normalize(min(fills, default=0.1) - 0.02, max(fills, default=0.5) + 0.02)
    cmap = colormaps["viridis"]
    lo_phi, hi_phi, spins = [], [], []
    for r in shown:
        A = read_table(r["wall_arc_csv"])
        n = A["contacts_per_frame"]
        if not np.isfinite(n).any() or np.nanmax(n) <= 0:
            continue
        keep = np.nan_to_num(n) >= ARC_MIN_FRACTION * np.nanmax(n)  # the wetted arc, not stray grains
        phi = np.where(keep, A["phi_deg"], np.nan)
        lo_phi.append(np.nanmin(phi))
        hi_phi.append(np.nanmax(phi))
        colour = cmap(norm(_fill(r)))
        marks = (r.get("eps_deg", math.nan) + r.get("theta_deg", math.nan), r.get("arc_upper_deg", math.nan))
        for ax, (key, _) in zip(axes, ARC_PANELS, strict=True):
            y = np.where(keep, A[key], np.nan)
            if key == "spin_over_omega":
                spins += list(y[np.isfinite(y)])
            ax.plot(phi, y, color=colour, lw=1.1, marker="o", ms=2.2)
            for at, style in zip(marks, (dict(marker="D", mfc="white"), dict(marker="^", mfc=colour)), strict=True):
                if not _fin(at):
                    continue
                v = _on_line(phi, y, at)
                if _fin(v):
                    ax.plot([at], [v], ls="none", ms=6.5, mec=colour, mew=1.2, zorder=5, **style)
                else:  # past the drawn arc (few grains there): on the panel's top edge, at its φ
                    ax.plot([at], [0.97], ls="none", ms=5.5, mec=colour, mew=1.2, zorder=5, clip_on=False,
                            transform=ax.get_xaxis_transform(), **style)  # fmt: skip
                hi_phi.append(at)
    a_s, a_w, a_f = axes
    a_s.axhline(0.1, color=fs.PAPER_COLOUR, lw=0.8, ls=":", label="regime rule: slip above 0.1")
    a_s.axhline(0, color="0.85", lw=0.6, zorder=0)
    a_w.axhline(1.0, color=fs.PAPER_COLOUR, lw=0.8, ls=":", label=r"rigid rotation, $\omega_z = \Omega$")
    if spins:  # the spin spans 1-20: a log axis shows both ends; the arc's ends may spin backwards
        if min(spins) > 0:
            a_w.set_yscale("log")
        else:
            a_w.set_yscale("symlog", linthresh=1.0, linscale=0.6)
            lo, hi = 1.5 * min(spins), 1.5 * max(spins)  # the ticks within the axis' padded range
            a_w.set_yticks([t for t in (-10, -3, -1, 0, 1, 3, 10, 20) if lo <= t <= hi or t in (0, 1)])
            a_w.yaxis.set_major_formatter("{x:g}")
            a_w.yaxis.set_minor_locator(NullLocator())
    a_f.set_ylim(0, 1.05)
    for ax, (_, key) in zip(axes, ARC_PANELS, strict=True):
        ax.set_ylabel(fs.axis_label(key))
    if lo_phi:
        a_f.set_xlim(min(lo_phi) - 5.0, max(hi_phi) + 5.0)
    a_f.set_xlabel(fs.axis_label("wall_arc.phi_deg"))
    # the markers' meaning, once, in the legend below the panels
    a_f.plot([], [], ls="none", marker="D", mfc="white", mec="0.3", ms=6,
             label=r"$\varphi_u = \varepsilon + \theta$ (on the top edge: past the drawn arc)")  # fmt: skip
    a_f.plot([], [], ls="none", marker="^", mfc="0.3", mec="0.3", ms=6, label="measured upper end of the wetted arc")
    sm = _scalar_mappable(cmap, norm)
    fig.colorbar(sm, ax=list(axes), label=fs.axis_label("fill_level") + " (measured)", shrink=0.5, pad=0.02)
    first = series[0] if series else {}
    what = (
        f"{first['shape']}s, {first['rpm']:g} rpm, $\\mu_p = \\mu_w$ = {first['mu_w']:g}, no lifters"
        if first
        else "no points in the map"
    )
    a_s.set_title(
        f"the wall layer along the arc, fill series ({what}):\n{len(shown)} of {len(series)} points shown "
        f"(those with {WALL_ARC_CSV})"
    )
    fs.legend_below([a_f, a_s, a_w], ncol=2, offset=-0.28)
    return fs.save(fig, path)


def _scalar_mappable(cmap, norm):
    """A colour scale for a colorbar with no image behind it."""
    from matplotlib.cm import ScalarMappable

    sm = ScalarMappable(norm=norm, cmap=cmap)
    sm.set_array([])
    return sm
