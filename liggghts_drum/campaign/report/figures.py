"""The report's figures, Third et al. (2010) Figs. 3-12: one :class:`FigureSpec` per figure (:data:`FIGURES`).

Each figure has the paper's axes and quantities (TVP: ``v_t`` in m/s against ``r`` in mm; spin in
rad/s against ``r``; Figs. 9 and 12: wall-contact velocity and spin over the wall speed ``ωR``
against the fill fraction or ``d_b/d_p``), our curves with their block-averaged errors, and the
values the paper states drawn on them (the rigid-rotation line ``-Ωr``, ``r_s ≈ 7.5 mm``, eq. (1)
with ``r0 = 29 mm`` and ``V_m = 0.302 m/s``, the 0.97 rigid-rotation ratio, ``Ω = π/3 rad/s``, ...).
A curve from a reduced model is labelled with that model in the legend. A point missing from the
store is written as "not run" on the plot.

Colours are fixed across pages: one per friction coefficient (0.3 blue, 0.5 orange, 0.7 green,
1.0 red), black for the f ≈ 42 % base case; open circles without lifters, filled triangles with
lifters, squares for clumps. A figure's ``draw`` returns the figure and its :class:`Page` (the
page's own text and table); it only reads the points.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from matplotlib.patches import Circle, Polygon

from ... import figstyle as fs
from ...analysis.fits import nakagawa
from ...scene import derive
from .labels import fmt, model_label, num
from .points import Point, Points, lookup, paper_count, wall_cells

# ---- what the paper states -------------------------------------------------------------------------

#: Every number the paper states for Figs. 3-12 (SI units); those with a claim come from values.toml.
PAPER: dict[str, Any] = {
    "omega_radps": fs.paper_value("T2.Omega"),  # 10 rpm, Table 2 and Fig. 8
    "radius_m": fs.paper_value("T2.D") / 2,  # D = 100 mm
    "length_m": fs.paper_value("T2.L"),
    "d_p_m": fs.paper_value("T2.d_p"),
    "n_base": fs.paper_value("T2.N"),
    "n_low": 11220,
    "fill_base": fs.paper_value("S2.fill"),  # §2 "approximately 42 %"
    "fill_low": "25-26 %",  # §4 says both 25 % and 26 %
    "r_s_m": fs.paper_value("F3.r_s"),  # Fig. 3 "r_s ≈ 7.5 mm"
    "r0_m": fs.paper_value("F4.r0"),  # Fig. 4, set by hand
    "vm_mps": fs.paper_value("F4.V_m"),  # Fig. 4
    "fit_range_m": (0.0075, 0.029),  # Fig. 4: 7.5 mm <= r <= r0
    "good_fit_m": (0.0075, 0.023),  # "fits the data well ... for 7.5 mm < r < 23 mm"
    "epsilon_deg": fs.paper_value("M.epsilon"),  # eq. (5), mu = 0.7, f = 26 %
    "theta_low_deg": fs.paper_value("M.theta"),
    "mu_w_crit": fs.paper_value("M.mu_w_crit"),
    "lifter_spacing_dp": fs.paper_value("S4.lifters"),  # Fig. 6 / §4
    "rigid_ratio": fs.paper_value("F9.rolling_0.97"),  # Fig. 9: outermost centres at r ≈ 48.5 mm
    "r_outer_m": 0.0485,
    "theta_base_deg": fs.paper_value("F10.theta"),  # Fig. 10, with and without lifters
    "clump_d_p_m": fs.paper_value("F11.d_p"),  # Fig. 11
    "clump_db_ratio": 0.5,
    "fill_clumps": fs.paper_value("F11.fill"),
    "db_spin_below": 0.3,  # Fig. 12: significant spin for d_b/d_p < 0.3
    "db_roll_above": 0.4,  # little rotation for d_b/d_p > 0.4
}

MU_VALUES = (0.3, 0.5, 0.7, 1.0)
MU_COLOURS = {0.3: "tab:blue", 0.5: "tab:orange", 0.7: "tab:green", 1.0: "tab:red"}
BASE_COLOUR = "black"  # f ≈ 42 %
VELOCITY_COLOUR = "black"  # Figs. 9, 12: wall-contact velocity ratio
SPIN_COLOUR = "tab:purple"  # Figs. 9, 12: wall-contact spin ratio
PAPER_COLOUR = fs.PAPER_COLOUR  # lines of the paper's stated values
RIGID_STYLE = fs.RIGID_STYLE

FIG_W, FIG_H = 6.4, 4.0
FIG_DIR = "figures"

F26 = tuple(f"f26_mu{m}" for m in MU_VALUES)
F26_LIFTERS = tuple(f"f26_mu{m}_lifters" for m in MU_VALUES)
FILL_SERIES = ("fill_n4500", "fill_n8000", "f26_mu0.7", "fill_n14000", "fill_n16500", "base")
CLUMPS = tuple(f"clumps_mu{m}" for m in MU_VALUES)
DB_SERIES = (
    "clumps_db0.1",
    "clumps_db0.2",
    "clumps_db0.3",
    "clumps_db0.4",
    "clumps_mu0.7",
    "clumps_db0.6",
    "clumps_db0.8",
    "clumps_db1.0",
)


@dataclass
class Page:
    """What a figure function returns besides the plot: the page's own text."""

    here: str = ""
    table_head: list[str] = field(default_factory=list)
    table: list[list[Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class FigureSpec:
    """One paper figure: its number, title, the paper's caption and text, the points it needs."""

    number: int
    title: str
    paper: str
    points: tuple[str, ...]
    draw: Callable[[dict[str, Point], list[str]], tuple[Any, Page]]  # a recipe's spec, or a function
    extra_points: tuple[str, ...] = ()  # shown when present, never reported "not run"
    claim_ids: tuple[str, ...] = ()  # claim id prefixes that belong here beside "Fig. N" sources


def new_fig():
    fig, ax = fs.subplots(figsize=(FIG_W, FIG_H))
    return fig, ax


def _legend_below(fig, axes, ncol: int = 2) -> None:
    """One legend for ``axes`` below the plot, where it cannot hide data (:func:`figstyle.legend_below`)."""
    fs.legend_below(axes, ncol)


def _title(ax, text: str, missing: list[str], n_needed: int) -> None:
    """Title, with the missing points in red above the axes; a centred notice when nothing ran."""
    if missing:
        note = textwrap.fill("not run: " + ", ".join(missing), 95)
        ax.annotate(
            note,
            xy=(0.5, 1.0),
            xycoords="axes fraction",
            xytext=(0, 3),
            textcoords="offset points",
            ha="center",
            va="bottom",
            fontsize=6.5,
            color="tab:red",
        )
        ax.set_title(text, fontsize=9, pad=6 + 8.5 * (note.count("\n") + 1))
    else:
        ax.set_title(text, fontsize=9)
    if missing and len(missing) >= n_needed:
        ax.text(
            0.5,
            0.5,
            "not run",
            transform=ax.transAxes,
            ha="center",
            va="center",
            fontsize=20,
            color="tab:red",
            alpha=0.35,
            zorder=0,
        )


#: A profile quantity: its column in profile.csv, its error's, and its axis label's key.
_PROFILE = {"v_t": ("v_t_mps", "v_t_err_mps"), "spin": ("spin_radps", "spin_err_radps")}


def _profile_axes(ax, radius_mm: float = 50.0, quantity: str = "v_t") -> None:
    """Axes of a profile against ``r`` in mm (``quantity``: ``"v_t"`` the TVP, ``"spin"``), and the zero line."""
    ax.set_xlabel(fs.axis_label("r_mm"))
    ax.set_ylabel(fs.axis_label(_PROFILE[quantity][0]))
    ax.set_xlim(0, radius_mm)
    ax.axhline(0, color="0.85", lw=0.6, zorder=0)


def _plot_profile(
    ax, p: Point, quantity: str = "v_t", *, colour: str, marker: str = "o", filled: bool = False, label: str = ""
) -> None:
    P = p.profile
    value, err = _PROFILE[quantity]
    fs.profile_errorbar(ax, P["r_m"], P[value], P[err], colour=colour, marker=marker, filled=filled, label=label)


def _rigid(ax, omega: float, radius_m: float, label: str | None = None) -> None:
    fs.rigid_rotation(ax, omega, radius_m, label=label)


def _geometry(pts: dict[str, Point], names) -> tuple[float, float]:
    """Ω and R of the first present point (the paper's 10 rpm and 50 mm otherwise)."""
    for n in names:
        if n in pts:
            return pts[n].omega, pts[n].radius_m
    return PAPER["omega_radps"], PAPER["radius_m"]


# ---- the recipes -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Curve:
    """One point's profile on a figure: its legend text (the model is added), marker, fill, colour."""

    point: str
    label: str | Callable[[Point], str]
    marker: str = "o"
    filled: bool = False
    colour: str | Callable[[Point], str] = BASE_COLOUR


@dataclass(frozen=True)
class Column:
    """One column of a figure's table of points: its head, a published point's cell, a missing one's."""

    head: str
    cell: Callable[[Point], Any]
    absent: str | Callable[[str, Points], Any] = "–"  # a callable gets the name and the points


def _rows(columns: tuple[Column, ...], names, pts: Points) -> list[list[Any]]:
    """One row per point name: the name, then each column's cell ("not run" rows for missing points)."""
    rows = []
    for n in names:
        p = pts.get(n)
        if p is None:
            rows.append([n] + [c.absent(n, pts) if callable(c.absent) else c.absent for c in columns])
        else:
            rows.append([n] + [c.cell(p) for c in columns])
    return rows


@dataclass(frozen=True)
class Profiles:
    """The recipe of Figs. 5, 7, 8, 10 and 11: the profiles of a figure's points against ``r``, and a
    table of those points.

    The TVP (``quantity="v_t"``) is drawn with the rigid-rotation line ``-Ωr``, the spin with the
    paper's Ω; Ω and R are the first present point's of ``points``, which also name the points the
    figure needs (all missing: "not run" across the plot). Called as a figure's ``draw``.
    """

    points: tuple[str, ...]
    curves: tuple[Curve, ...]  # drawn in this order
    title: str
    columns: tuple[Column, ...]  # the table, after the point's name
    here: str
    quantity: str = "v_t"
    legend_ncol: int = 2
    corner: str = ""  # a note of the paper's, top right in the axes
    paper_rows: tuple[tuple[Any, ...], ...] = ()  # the table's first rows
    table_points: tuple[str, ...] | None = None  # default: ``points``
    notes: tuple[str, ...] = ()

    def __call__(self, pts: dict[str, Point], missing: list[str]) -> tuple[Any, Page]:
        fig, ax = new_fig()
        om, R = _geometry(pts, self.points)
        if self.quantity == "spin":
            ax.axhline(PAPER["omega_radps"], **RIGID_STYLE, label=r"paper: $\Omega$ = 10 rpm = $\pi/3$ rad/s")
        _profile_axes(ax, R * 1e3, self.quantity)
        if self.quantity == "v_t":
            _rigid(ax, om, R)
        for c in self.curves:
            p = pts.get(c.point)
            if p is None or p.profile is None:
                continue
            colour = c.colour(p) if callable(c.colour) else c.colour
            label = p.label(c.label(p) if callable(c.label) else c.label)
            _plot_profile(ax, p, self.quantity, colour=colour, marker=c.marker, filled=c.filled, label=label)
        if self.corner:
            ax.text(
                0.98,
                0.96,
                self.corner,
                transform=ax.transAxes,
                ha="right",
                va="top",
                fontsize=7.5,
                color=PAPER_COLOUR,
                bbox=dict(fc="white", ec="0.8", lw=0.5),
            )
        _title(ax, self.title, missing, len(self.points))
        _legend_below(fig, [ax], ncol=self.legend_ncol)
        table = [list(r) for r in self.paper_rows] + _rows(self.columns, self.table_points or self.points, pts)
        page = Page(self.here, ["point"] + [c.head for c in self.columns], table, list(self.notes))
        return fig, page


@dataclass(frozen=True)
class Ratios:
    """The recipe of Figs. 9 and 12: wall-contact velocity and spin over ωR against ``x(point)``, with
    the paper's 0.97 line and our wall layer's rigid rotation, and a table of the points."""

    points: tuple[str, ...]
    x: Callable[[Point], float | None]
    xlabel: str
    xlim: tuple[float, float]
    title: str
    columns: tuple[Column, ...]
    here: str
    decorate: Callable[[Any], None] | None = None  # the paper's regions (Fig. 12)

    def __call__(self, pts: dict[str, Point], missing: list[str]) -> tuple[Any, Page]:
        fig, ax = new_fig()
        ax.axhline(
            PAPER["rigid_ratio"],
            color=PAPER_COLOUR,
            lw=1.2,
            ls="--",
            label=f"paper: rigid rotation of the wall layer, {PAPER['rigid_ratio']:g}",
        )
        series = {"v": ([], [], []), "s": ([], [], []), "rig": ([], [], [])}
        reduced = []
        for n in self.points:
            p = pts.get(n)
            if p is None:
                continue
            x = self.x(p)
            if x is None:
                continue
            for key, q in (
                ("v", "wall.velocity_ratio"),
                ("s", "wall.spin_ratio"),
                ("rig", "wall.velocity_ratio_rigid"),
            ):
                y = p.s(q)
                if y is not None:
                    series[key][0].append(x)
                    series[key][1].append(y)
                    series[key][2].append(p.s(q + "_err") or 0.0)
            if model_label(p.model_name):
                reduced.append(f"{n}: {model_label(p.model_name)}")
        for key, colour, marker, lab in (
            ("v", VELOCITY_COLOUR, "o", r"tangential velocity $v/\omega R$"),
            ("s", SPIN_COLOUR, "s", r"spin $\omega_z a/\omega R$"),
        ):
            xs, ys, es = (np.array(a, float) for a in series[key])
            if len(xs):
                o = np.argsort(xs)
                ax.errorbar(
                    xs[o],
                    ys[o],
                    yerr=es[o],
                    fmt=marker + "-",
                    ms=4.5,
                    lw=0.9,
                    capsize=2,
                    color=colour,
                    mfc="none",
                    mew=1.0,
                    label="ours: " + lab,
                )
        xs, ys, _ = series["rig"]
        if xs:
            ax.plot(xs, ys, "x", color="0.45", ms=6, mew=1.0, zorder=5, label="ours: rigid rotation of our wall layer")
        ax.set_ylim(-0.02, 1.15)
        ax.set_xlabel(self.xlabel)
        ax.set_ylabel(r"wall contacts: $v/\omega R$, $\omega_z a/\omega R$")
        _title(ax, self.title, missing, len(self.points))
        _legend_below(fig, [ax])
        ax.set_xlim(*self.xlim)
        if self.decorate is not None:
            self.decorate(ax)
        page = Page(self.here, ["point"] + [c.head for c in self.columns], _rows(self.columns, self.points, pts))
        if reduced:
            page.notes.append("Reduced models: " + "; ".join(reduced) + ".")
        return fig, page


# ---- the table columns the figures share -------------------------------------------------------------


def _wall_column(head: str, key: str) -> Column:
    return Column(head, lambda p: wall_cells(p)[key])


MODEL = Column("model", lambda p: p.model_name, absent="not run")
V_WALL = _wall_column("v_wall/ωR", "vr")
RIGID = _wall_column("rigid", "rigid")
SPIN_A = _wall_column("spin·a/ωR", "sr")
SPIN = _wall_column("spin/Ω", "so")
REGIME = _wall_column("regime", "regime")


def _theta(head: str = "θ") -> Column:
    return Column(head, lambda p: fmt(p.s("angle_of_repose_deg"), p.s("angle_of_repose_err_deg"), unit="°"))


def _fill(head: str) -> Column:
    return Column(head, lambda p: fmt(p.s("fill_level"), scale=100, unit="%"))


D_P = Column("d_p", lambda p: fmt(derive(p.scene).d_p_m, scale=1e3, unit="mm"))


def _slip(p: Point) -> str:
    vr, rig = p.s("wall.velocity_ratio"), p.s("wall.velocity_ratio_rigid")
    return fmt(1 - vr / rig) if vr is not None and rig else "–"


def _mu(p: Point) -> float:
    return float(p.scene.contact.mu_p)


def _mu_colour(p: Point) -> str:
    return MU_COLOURS.get(round(_mu(p), 2), "tab:gray")


def _n_paper(scene) -> str:
    n = paper_count(scene)
    return f"{n:,}" if n else "–"


def _fill_x(p: Point) -> float | None:
    # the nominal fill from the paper's particle count, as the paper labels its points (11,220 -> ~26 %):
    # the surface-derived fill of a shallow slipping bed reads low (6 % for 4,500 spheres, nominal 10 %)
    scene = p.paper_scene or p.scene
    return derive(scene).fill_level


def _db_x(p: Point) -> float | None:
    return float(p.scene.particles.db_ratio) if p.scene.particles.shape == "clump" else None


def _db_regions(ax) -> None:
    """Fig. 12: the paper's two regions of d_b/d_p, shaded and labelled."""
    ax.axvspan(0, PAPER["db_spin_below"], color="tab:purple", alpha=0.06, zorder=0)
    ax.axvspan(PAPER["db_roll_above"], 1.05, color="0.5", alpha=0.06, zorder=0)
    # above the 0.97 line: no ratio of ours reaches there; each label inside its region
    fs.label_region(ax, 0, PAPER["db_spin_below"], 1.07, "paper: significant spin (< 0.3)", color="tab:purple")
    fs.label_region(ax, PAPER["db_roll_above"], 1.05, 1.07, "paper: little rotation, rolling (> 0.4)", color="0.3")


# ---- the figures drawn by hand -----------------------------------------------------------------------------------


def _fig3(pts, missing):
    fig, ax = new_fig()
    om, R = _geometry(pts, ["base"])
    _profile_axes(ax, R * 1e3)
    _rigid(ax, om, R)
    ax.axvline(PAPER["r_s_m"] * 1e3, color=PAPER_COLOUR, ls="--", lw=1.0, label=r"paper: $r_s \approx 7.5$ mm")
    page = Page(table_head=["quantity", "paper", "ours"])
    axes = [ax]
    p = pts.get("base")
    if p is not None and p.profile is not None:
        _plot_profile(ax, p, colour=BASE_COLOUR, label=p.label("DEM, base (f ≈ 42 %)"))
        rs = p.s("r_s_m")
        if rs is not None:
            ax.axvline(rs * 1e3, color=BASE_COLOUR, ls=":", lw=1.0, label=rf"ours: $r_s$ = {rs * 1e3:.1f} mm")
        ax2 = ax.twinx()
        ax2.plot(
            p.profile["r_m"] * 1e3,
            p.profile["count"],
            color="0.55",
            ls="--",
            lw=0.8,
            label="number of particles (right axis)",
        )
        ax2.set_ylabel("particles per slice (samples)", color="0.4")
        ax2.set_ylim(bottom=0)
        ax2.tick_params(axis="y", colors="0.4")
        ax.set_zorder(ax2.get_zorder() + 1)
        ax.patch.set_visible(False)
        axes.append(ax2)
    _title(ax, "Fig. 3: tangential velocity profile, base case (19,380 spheres, f ≈ 42 %)", missing, 1)
    _legend_below(fig, axes)
    if p is not None:
        page.table = [
            ["free surface r_s", "≈ 7.5 mm", fmt(p.s("r_s_m"), scale=1e3, unit="mm")],
            [
                "wall-contact velocity / ωR",
                "slightly below rigid rotation",
                f"{wall_cells(p)['vr']} (rigid rotation of the wall layer: {wall_cells(p)['rigid']})",
            ],
            ["fill level", "≈ 42 %", fmt(p.s("fill_level"), scale=100, unit="%")],
            ["particles", f"{PAPER['n_base']:,}", f"{derive(p.scene).n_particles:,}"],
        ]
    page.here = (
        "Our TVP of the base point with its block-averaged standard errors, the rigid-rotation line "
        "−Ωr (solid grey), the paper's r_s ≈ 7.5 mm (dashed) and our r_s (dotted), and the number of "
        "particle samples per 0.5 mm slice (dashed, right axis)."
    )
    return fig, page


def _eq1(r, r0, vm, om):
    return nakagawa(r, r0, vm, om)


def _fig4(pts, missing):
    fig, ax = new_fig()
    om, R = _geometry(pts, ["base"])
    _profile_axes(ax, R * 1e3)
    rr = np.linspace(0, R, 400)
    lo, hi = PAPER["fit_range_m"]
    ax.axvspan(lo * 1e3, hi * 1e3, color="0.93", zorder=0, label="paper's fit range 7.5 mm ≤ r ≤ r0")
    ax.plot(
        rr * 1e3,
        _eq1(rr, PAPER["r0_m"], PAPER["vm_mps"], PAPER["omega_radps"]),
        color=PAPER_COLOUR,
        lw=1.6,
        zorder=4,
        label=rf"paper: eq. (1), $r_0$ = {PAPER['r0_m'] * 1e3:g} mm, $V_m$ = {PAPER['vm_mps']:g} m/s, "
        r"$\hat\Omega$ = 10 rpm",
    )
    page = Page(table_head=["eq. (1)", "r0 (mm)", "V_m (m/s)", "Ω̂ (rad/s)", "fit range (mm)"])
    page.table.append(
        [
            "paper (r0 by hand, V_m least squares, Ω̂ = 10 rpm)",
            "29",
            "0.302",
            fmt(PAPER["omega_radps"], digits=4),
            "7.5 – 29",
        ]
    )
    p = pts.get("base")
    if p is not None and p.profile is not None:
        _plot_profile(ax, p, colour=BASE_COLOUR, label=p.label("DEM, base"))
    if p is not None:
        pp = lookup(p.summary, "nakagawa.paper_procedure")
        if isinstance(pp, dict) and num(pp.get("vm_mps")) is not None:
            r0 = num(pp.get("r0_m")) or PAPER["r0_m"]
            oh = num(pp.get("omega_hat_radps")) or p.omega
            ax.plot(
                rr * 1e3,
                _eq1(rr, r0, pp["vm_mps"], oh),
                color="tab:blue",
                ls="--",
                lw=1.3,
                label=rf"ours, paper's procedure: $r_0$ = {r0 * 1e3:.0f} mm, $V_m$ = {pp['vm_mps']:.3f} m/s",
            )
            rng = pp.get("r_range_m") or [lo, r0]
            page.table.append(
                [
                    "ours, the paper's procedure",
                    fmt(r0, scale=1e3),
                    fmt(pp["vm_mps"], pp.get("vm_err_mps")),
                    fmt(oh, digits=4),
                    f"{fmt(rng[0], scale=1e3)} – {fmt(rng[1], scale=1e3)}",
                ]
            )
        else:
            page.notes.append(
                "The summary has no `nakagawa.paper_procedure` fit (an analysis older than that "
                "fit): only the optimised fit is shown."
            )
        for key, style, text in (("omega_fixed", "-.", r"$\hat\Omega$ = Ω"), ("omega_free", ":", r"$\hat\Omega$ free")):
            f = lookup(p.summary, f"nakagawa.{key}")
            if not isinstance(f, dict) or num(f.get("r0_m")) is None or num(f.get("vm_mps")) is None:
                continue
            oh = num(f.get("omega_hat_radps")) or p.omega
            rng = f.get("r_range_m") or [None, None]
            page.table.append(
                [
                    f"ours, optimised r0 ({'Ω̂ = Ω' if key == 'omega_fixed' else 'Ω̂ free'})",
                    fmt(f["r0_m"], f.get("r0_err_m"), scale=1e3),
                    fmt(f["vm_mps"], f.get("vm_err_mps")),
                    fmt(oh, f.get("omega_hat_err_radps"), digits=4),
                    f"{fmt(rng[0], scale=1e3)} – {fmt(rng[1], scale=1e3)}",
                ]
            )
            if key == "omega_fixed":
                ax.plot(
                    rr * 1e3,
                    _eq1(rr, f["r0_m"], f["vm_mps"], oh),
                    color="tab:orange",
                    ls=style,
                    lw=1.3,
                    label=rf"ours, optimised {text}: $r_0$ = {f['r0_m'] * 1e3:.1f} mm, "
                    rf"$V_m$ = {f['vm_mps']:.3f} m/s",
                )
    _title(ax, "Fig. 4: eq. (1) of Nakagawa et al. on the base-case TVP", missing, 1)
    _legend_below(fig, [ax], ncol=1)
    page.here = (
        "Our base-case TVP (points with errors), the paper's curve eq. (1) with r0 = 29 mm, "
        "V_m = 0.302 m/s and Ω̂ = 10 rpm (solid grey), our fit by the paper's procedure (r0 = 29 mm "
        "fixed, V_m by unweighted least squares on 7.5 mm ≤ r ≤ r0; dashed blue, when the summary "
        "has it) and our fit with r0 optimised and Ω̂ = Ω (dash-dot orange). The shaded band is the "
        "paper's fit range; the paper says eq. (1) fits well for 7.5 mm < r < 23 mm."
    )
    return fig, page


def _fig6(pts, missing):
    fig, ax = fs.subplots(figsize=(5.2, 5.2))
    names = ("f26_mu0.7_lifters", "base_lifters") + F26_LIFTERS
    p = next((pts[n] for n in names if n in pts), None)
    R = p.radius_m if p is not None else PAPER["radius_m"]
    if p is not None:
        d = derive(p.scene)
        n_lines, d_l = d.n_lifter_lines, d.lifter_diameter_m
    else:
        d = None
        d_l = PAPER["d_p_m"]
        n_lines = int(round(2 * math.pi * PAPER["radius_m"] / (PAPER["lifter_spacing_dp"] * d_l)))
    phi = np.linspace(0, 2 * np.pi, 400)
    ax.plot(R * np.cos(phi) * 1e3, R * np.sin(phi) * 1e3, "k-", lw=1.0, label=f"drum wall, D = {2 * R * 1e3:g} mm")
    for i in range(n_lines):
        a = 2 * math.pi * i / n_lines
        ax.add_patch(
            Circle(
                (R * math.cos(a) * 1e3, R * math.sin(a) * 1e3),
                0.5 * d_l * 1e3,
                fc="tab:brown" if p is not None else "none",
                ec="tab:brown",
                lw=0.8,
                label=(f"lifter lines ({n_lines}), d = {d_l * 1e3:g} mm, centres at D/2" if i == 0 else None),
            )
        )
    if p is not None:
        rs, th = p.s("r_s_m"), p.s("angle_of_repose_deg")
        if rs is not None and th is not None and abs(rs) < R:
            t = math.radians(th)
            nvec = np.array([math.sin(t), -math.cos(t)])
            pts_xy = np.column_stack([R * np.cos(phi), R * np.sin(phi)])
            inside = pts_xy @ nvec >= rs
            if inside.any():
                # the arc of the bed (contiguous after rolling the array to start outside it)
                k = int(np.argmin(inside))
                arc = np.roll(pts_xy, -k, axis=0)[np.roll(inside, -k)]
                ax.add_patch(
                    Polygon(
                        arc * 1e3,
                        closed=True,
                        fc="wheat",
                        ec="none",
                        zorder=0.5,
                        label=f"bed of {p.name} (r_s, θ = {th:.1f}°)",
                    )
                )
    ax.set_aspect("equal")
    lim = R * 1e3 * 1.1
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_xlabel(r"$x$ (mm)")
    ax.set_ylabel(r"$y$ (mm)")
    used = f" ({p.name})" if p is not None else " (paper's geometry)"
    _title(ax, "Fig. 6: drum cross-section with lifters" + used, [m for m in missing if p is None], 1)
    _legend_below(fig, [ax], ncol=1)
    page = Page(table_head=["quantity", "paper", "ours"])
    spacing = 2 * math.pi * R / n_lines / (d.d_p_m if d else PAPER["d_p_m"])
    page.table = [
        ["drum diameter D", "100 mm", fmt(2 * R, scale=1e3, unit="mm")],
        ["drum length L", "152 mm", fmt(p.scene.drum.length_m, scale=1e3, unit="mm") if p else "–"],
        ["lifter particle diameter", "the nominal d_p (3 mm)", fmt(d_l, scale=1e3, unit="mm") if p else "–"],
        ["spacing, centre to centre", "5 d_p", f"{spacing:.3g} d_p ({n_lines} lines)" if p else "–"],
        ["lifter centres", "at D/2 (half protrudes)", "at D/2" if p else "–"],
        ["lifter spheres per line", "–", str(d.n_lifter_per_line) if d else "–"],
    ]
    page.here = (
        "The paper's Fig. 6 is a rendering of the drum with lifters. We draw the cross-section of the "
        "lifter geometry of our scene as run (the whole-number count of lines nearest the paper's "
        "5 d_p spacing) with the bed of that point (its free surface at r_s and angle θ). "
        + ("" if p is not None else "No lifter point is published: the drawing is the paper's geometry.")
    )
    return fig, page


# ---- the figures drawn by a recipe: one spec each ------------------------------------------------------

_LOW_FILL = (
    MODEL,
    _fill("fill f"),
    _theta(),
    Column("ε", lambda p: fmt(p.s("segment_half_angle_deg"), unit="°")),
    Column("μ_w* (eq. 5)", lambda p: fmt(p.s("mellmann_mu_w_crit"))),
    V_WALL,
    SPIN,
    REGIME,
)

_FIG5 = Profiles(
    F26,
    tuple(Curve(n, lambda p: f"μ = {_mu(p):.1f}", colour=_mu_colour) for n in F26),
    "Fig. 5: TVPs at f ≈ 26 %, μ_p = μ_w = μ (11,220 spheres)",
    _LOW_FILL,
    "Our TVPs for μ = 0.3, 0.5, 0.7, 1.0 (one colour each, the same on every page) with errors, and "
    "the rigid-rotation line −Ωr. The table gives the quantities of the paper's Mellmann estimate: "
    "the paper states ε = 67°, θ = 25° and μ_w* = 0.27 for μ = 0.7.",
    paper_rows=(
        ("paper (μ = 0.7)", "", "≈ 25–26 %", "25°", "67°", "0.27", "considerable slip", "", "slipping (Third et al.)"),
    ),
    notes=(
        "The paper: for μ = 1.0 the profile is like Fig. 3 but the outermost particles move slower "
        "than the wall (slip) with a kink; the slip grows as μ falls; for μ = 0.5 and 0.3 a central "
        "core is almost stationary.",
    ),
)

_FIG7 = Profiles(
    F26_LIFTERS,
    tuple(Curve(n, lambda p: f"μ = {_mu(p):.1f}, lifters", "^", True, _mu_colour) for n in F26_LIFTERS),
    "Fig. 7: TVPs at f ≈ 26 % with lifters, μ_p = μ_w = μ",
    (
        MODEL,
        V_WALL,
        _wall_column("rigid rotation of the wall layer", "rigid"),
        Column("slip 1 − v/v_rigid", _slip),
        SPIN,
        REGIME,
    ),
    "Our TVPs with lifters for the four μ (filled triangles, the μ colours of Fig. 5) and −Ωr. The "
    "paper: the profiles are similar for all μ, like Fig. 3, with little or no slip at the wall.",
    paper_rows=(("paper", "", "little or no slip", "0.97 (Fig. 9)", "≈ 0", "", "rolling"),),
)

_FIG8_SAID = {"f26_mu0.7": "significantly faster than Ω", "f26_mu0.7_lifters": "slightly above Ω"}
_FIG8 = Profiles(
    ("f26_mu0.7", "f26_mu0.7_lifters"),
    # filled markers first, open ones over them: two similar curves both stay visible
    (
        Curve("f26_mu0.7_lifters", "μ = 0.7, lifters", "^", True, "darkgreen"),
        Curve("f26_mu0.7", "μ = 0.7, no lifters", "o", False, MU_COLOURS[0.7]),
    ),
    "Fig. 8: spin profiles with and without lifters, f ≈ 26 %, μ = 0.7",
    (
        MODEL,
        _wall_column("wall-contact spin/Ω", "so"),
        Column("paper", lambda p: _FIG8_SAID[p.name], lambda n, pts: _FIG8_SAID.get(n)),
    ),
    "Our spin profiles (the component along the drum axis, rad/s, with errors) without lifters (open "
    "circles) and with lifters (filled triangles, darker green), and the paper's line Ω = π/3 rad/s. "
    "The paper notes the negative spins fall between the discrete wall layers (few particles).",
    quantity="spin",
)

_FIG9 = Ratios(
    FILL_SERIES,
    _fill_x,
    r"fill fraction $f$ (nominal, from the particle count)",
    (0.0, 0.5),
    "Fig. 9: wall-contact velocity and spin against fill, μ = 0.7, no lifters",
    (
        Column("N (paper, full drum)", lambda p: _n_paper(p.paper_scene), lambda n, pts: _n_paper(pts.paper.get(n))),
        Column("N (as run)", lambda p: f"{derive(p.scene).n_particles:,}"),
        MODEL,
        Column("fill f (nominal: the plot's axis)", lambda p: fmt(_fill_x(p), scale=100, unit="%")),
        _fill("fill f (measured, from r_s)"),
        V_WALL,
        RIGID,
        SPIN_A,
        SPIN,
        REGIME,
    ),
    "Our wall-contact tangential velocity and spin (the particle's surface speed ω_z·a), both over the "
    "wall speed ωR, against the nominal fill fraction (particle count and packing), with errors; "
    "the paper's 0.97 line (rolling: outermost centres at r ≈ 48.5 mm) and, as grey dashes, "
    "the rigid-rotation ratio of our own wall layer. "
    "The paper: a smooth transition from slipping to rolling as the fill rises. In the table, N (paper) "
    "is the full drum's particle count the paper states or implies for the point, N (as run) the count "
    "the model ran (a periodic slice holds its share); the nominal fill (the plot's x axis) comes from "
    "the paper's count, the measured one from our free surface r_s, which reads low in slipping beds "
    "(docs/analysis.md, where r_s and the fill definition break down).",
)

_FIG10 = Profiles(
    ("base", "base_lifters"),
    tuple(
        Curve(
            n,
            lambda p, lab=lab: f"f ≈ 42 %, {lab}, θ = {_theta().cell(p)}",
            marker,
            filled,
            BASE_COLOUR if n == "base" else "0.45",
        )
        for n, marker, filled, lab in (("base_lifters", "^", True, "lifters"), ("base", "o", False, "no lifters"))
    ),
    "Fig. 10: TVPs with and without lifters, f ≈ 42 %",
    (MODEL, _theta("θ (paper 27.4°)"), V_WALL, REGIME),
    "Our base-case TVPs without lifters (open circles, black) and with lifters (filled triangles, "
    "grey), −Ωr, and the paper's θ = 27.4° for both as a note (our θ in the legend and the table). "
    "The paper: the profiles are similar; lifters do not change a high-fill bed.",
    legend_ncol=1,
    corner=f"paper: θ = {PAPER['theta_base_deg']:g}° with and without lifters",
)

_FIG11 = Profiles(
    CLUMPS,
    tuple(Curve(n, lambda p: f"clumps, μ_p = {_mu(p):.1f}", "s", False, _mu_colour) for n in CLUMPS)
    + (Curve("clumps_muw0.3", "clumps, μ_p = 0.7, μ_w = 0.3 (§4 text)", "x", False, "0.6"),),
    "Fig. 11: TVPs of 11,220 clumps, d_b = d_p/2, μ_w = 0.7, μ_p varied",
    (
        MODEL,
        D_P,
        _fill("fill f (paper ≈ 28 %)"),
        Column("r_s", lambda p: fmt(p.s("r_s_m"), scale=1e3, unit="mm")),
        _theta(),
        V_WALL,
        SPIN,
        REGIME,
    ),
    "Our clump TVPs for μ_p = 0.3, 0.5, 0.7, 1.0 (squares, μ colours) with μ_w = 0.7, and −Ωr; the "
    "§4 case μ_w = 0.3 (grey crosses) when it is published. The paper states d_p = 2.88 mm, "
    "d_b = d_p/2 (the caption misprints d_b = 2.88 mm), f ≈ 28 % depending noticeably on μ_p, no "
    "slip, eq. (1) holding for r > r_s and a steeper gradient at r_s; with μ_w = 0.3 the bed slides "
    "on the wall as a rigid body.",
    table_points=CLUMPS + ("clumps_muw0.3",),
)

_FIG12 = Ratios(
    DB_SERIES,
    _db_x,
    r"$d_b/d_p$",
    (0, 1.05),
    "Fig. 12: wall-contact velocity and spin against d_b/d_p, μ = 0.7",
    (Column("d_b/d_p", lambda p: fmt(_db_x(p))), D_P, MODEL, V_WALL, RIGID, SPIN_A, SPIN, REGIME),
    "Our wall-contact velocity and spin over ωR against d_b/d_p (equal-volume clumps, μ_p = μ_w = 0.7; "
    "d_b/d_p = 0.5 is the clumps_mu0.7 point), with errors, the paper's 0.97 line and the paper's two "
    "regions: significant spin below 0.3, little rotation (rolling) above 0.4.",
    decorate=_db_regions,
)


FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec(
        3,
        "Tangential velocity profile of the base case",
        (
            "“Points: tangential velocity profile for 19,380, 3 mm particles in a cylinder of diameter 100 mm and "
            "length 152 mm. The cylinder is rotated at 10 rpm. Solid line: rigid body rotation at cylinder rotation "
            "speed. Dashed line: number of particles contributing to the average velocity.” The text: the TVP "
            "approaches rigid rotation near the wall but stays slightly below it (a small slip); the count falls "
            "rapidly for r < 7.5 mm, so r_s ≈ 7.5 mm, where the TVP's gradient increases."
        ),
        ("base",),
        _fig3,
    ),
    FigureSpec(
        4,
        "Eq. (1) fitted to the base-case TVP",
        (
            "“Points: tangential velocity profile [as Fig. 3]. Lines: (1) with Ω̂ = 10 rpm, r0 = 29 mm and "
            "V_m = 0.302 m/s.” The text: r0 was adjusted manually and V_m fitted by least squares on "
            "7.5 mm ≤ r ≤ r0; eq. (1) fits well for 7.5 mm < r < 23 mm and is not expected to apply for "
            "r < 7.5 mm."
        ),
        ("base",),
        _fig4,
    ),
    FigureSpec(
        5,
        "TVPs at f ≈ 26 % for four friction coefficients",
        (
            "“Tangential velocity profiles for a range of coefficients of friction for f = 26 %. The particles are "
            "3 mm spheres and the cylinder has a diameter of 100 mm, a length of 152 mm and is rotated at 10 rpm.” "
            "11,220 particles (f ≈ 25 %), μ for particle–particle and particle–wall contacts. Eq. (5) for μ = 0.7 "
            "(ε = 67°, θ = 25°) gives μ_w* = 0.27, so Mellmann's criterion predicts rolling."
        ),
        F26,
        _FIG5,
        claim_ids=("M.",),
    ),
    FigureSpec(
        6,
        "The drum with lifters",
        (
            "“Horizontal drum of diameter 100 mm and length 152 mm with lifters made of 3 mm particles.” The text: "
            "lines of particles along the cylinder, of the nominal diameter, spaced 5 particle diameters apart centre "
            "to centre, centres at D/2 so half of each protrudes."
        ),
        ("f26_mu0.7_lifters", "base_lifters"),
        _fig6,
        extra_points=F26_LIFTERS,
    ),
    FigureSpec(
        7,
        "TVPs at f ≈ 26 % with lifters",
        (
            "“Tangential velocity profiles for a range of coefficients of friction for f = 26 % with lifters.” The "
            "system is that of Fig. 5 with lifters; the profiles are similar for all μ, like Fig. 3, with little or "
            "no slip at the wall."
        ),
        F26_LIFTERS,
        _FIG7,
    ),
    FigureSpec(
        8,
        "Spin profiles with and without lifters",
        (
            "“Spin profiles for systems simulated with and without lifters for a fill level of 26 %.” μ = 0.7; a line "
            "Ω = 10 rpm (π/3 rad/s) is shown. With lifters the particles near the wall spin slightly above Ω; "
            "without, significantly faster. Negative spins occur between the discrete layers (few particles)."
        ),
        ("f26_mu0.7", "f26_mu0.7_lifters"),
        _FIG8,
    ),
    FigureSpec(
        9,
        "Wall-contact velocity and spin against fill fraction",
        (
            "“Average dimensionless tangential velocities and spins for particles in contact with the cylinder wall "
            "shown as a function of fill fraction.” Both divided by the wall speed; a smooth transition from slipping "
            "to rolling as the fill rises; the outermost centres are at r ≈ 48.5 mm, so a rolling bed reads 0.97."
        ),
        FILL_SERIES,
        _FIG9,
    ),
    FigureSpec(
        10,
        "TVPs with and without lifters at f ≈ 42 %",
        (
            "“Comparison of tangential velocity profiles with and without lifters for f = 42 %.” The profiles are "
            "similar and the dynamic angle of repose is 27.4° for both: lifters prevent slip at low fill but do not "
            "change a high-fill bed."
        ),
        ("base", "base_lifters"),
        _FIG10,
    ),
    FigureSpec(
        11,
        "TVPs of non-spherical particles (clumps)",
        (
            "“Tangential velocity profiles for 11,220 non-spherical particles with d_b = 2.88 mm [read d_p] and "
            "d_b = d_p/2 ... The fill level is approximately 28 %.” Same volume as 3 mm spheres; the fill depends "
            "noticeably on μ_p; μ_w = 0.7 (with μ_w = 0.3 the bed slides on the wall as a rigid body); no slip; "
            "eq. (1) holds for r > r_s with a steeper gradient at r_s."
        ),
        CLUMPS,
        _FIG11,
        extra_points=("clumps_muw0.3",),
    ),
    FigureSpec(
        12,
        "Wall-contact velocity and spin against d_b/d_p",
        (
            "“Average dimensionless tangential velocities and spins for particles in contact with the cylinder wall "
            "shown as a function of d_b/d_p.” 11,220 clumps of a 3 mm sphere's volume; for d_b/d_p > 0.4 little "
            "rotation at the wall (rolling), for d_b/d_p < 0.3 significant spin."
        ),
        DB_SERIES,
        _FIG12,
    ),
)
