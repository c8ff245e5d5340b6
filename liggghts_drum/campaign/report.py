"""The campaign report: one Markdown page per figure of Third et al. (2010), Figs. 3-12, and the claims.

:func:`render_report` reads published points (:mod:`liggghts_drum.campaign.store`) and the claim rows
the caller built from :mod:`liggghts_drum.check`, and writes::

    out_dir/
      index.md        the verdict counts (physics claims and input echoes apart) and the contents
      claims.md       every claim: source, paper, ours ± error, model used and its bias, procedure, verdict
      fig03.md ...    one page per paper figure: what the paper shows, what we show, the models,
      fig12.md        the paper's stated values beside ours, and the claims of that figure
      figures/figNN.png, figures/figNN.svg

Each figure has the paper's axes and quantities (TVP: ``v_t`` in m/s against ``r`` in mm; spin in
rad/s against ``r``; Figs. 9 and 12: wall-contact velocity and spin over the wall speed ``ωR``
against the fill fraction or ``d_b/d_p``), our curves with their block-averaged errors, and the
values the paper states drawn on them (the rigid-rotation line ``-Ωr``, ``r_s ≈ 7.5 mm``, eq. (1)
with ``r0 = 29 mm`` and ``V_m = 0.302 m/s``, the 0.97 rigid-rotation ratio, ``Ω = π/3 rad/s``, ...).
A curve from a reduced model is labelled with that model in the legend. A point missing from the
store is written as "not run" on the page and on the plot; the report never fails for missing data.

Colours are fixed across pages: one per friction coefficient (0.3 blue, 0.5 orange, 0.7 green,
1.0 red), black for the f ≈ 42 % base case; open circles without lifters, filled triangles with
lifters, squares for clumps. Plotting only reads the store.
"""

from __future__ import annotations

import functools
import logging
import math
import re
import textwrap
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.patches import Circle, Polygon

from .. import figstyle as fs
from ..analysis.fits import nakagawa
from ..analysis.io import read_table
from ..io import atomic_write_text
from ..physics import rpm_to_radps
from ..scene import derive

log = logging.getLogger(__name__)

__all__ = ["FIGURES", "PAPER", "model_label", "render_report", "summary_line", "undecided_line"]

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


# ---- small readers ---------------------------------------------------------------------------------


def _get(d: dict | None, dotted: str) -> Any:
    """``d[a][b]...`` for ``"a.b..."``, or None when any level is missing."""
    for key in dotted.split("."):
        if not isinstance(d, dict) or key not in d:
            return None
        d = d[key]
    return d


def _num(v: Any) -> float | None:
    """``v`` as a finite float, or None."""
    if isinstance(v, bool) or v is None:
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _fmt(v: Any, err: Any = None, digits: int = 3, scale: float = 1.0, unit: str = "") -> str:
    """``v ± err`` with ``digits`` significant figures (after ``scale``); ``–`` when absent."""
    x = _num(v)
    if x is None:
        return "–" if v is None else str(v)
    x *= scale
    e = _num(err)
    u = (unit if unit in ("°", "%") else f" {unit}") if unit else ""
    if e is None or e == 0:
        return f"{x:.{digits}g}{u}"
    e *= scale
    # as many decimals as the error's first significant figure needs (at most 6)
    dec = max(0, min(6, -int(math.floor(math.log10(abs(e)))) + 0)) if e > 0 else 0
    return f"{x:.{dec}f} ± {e:.{dec}f}{u}" if dec else f"{x:.{digits}g} ± {e:.2g}{u}"


def _cell(s: Any) -> str:
    """Text safe inside a Markdown table cell."""
    return str("" if s is None else s).replace("|", "\\|").replace("\n", " ").strip()


def _table(head: list[str], body: list[list[Any]]) -> str:
    lines = ["| " + " | ".join(_cell(h) for h in head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in body]
    return "\n".join(lines)


_TOKEN_RULES: list[tuple[str, Callable[[re.Match], str]]] = [
    (r"slice_([\d.]+)dp", lambda m: f"slice {m[1]} d_p"),
    (r"dt_(\d+)/(\d+)", lambda m: f"dt = t_col/{m[2]}" if m[1] == "1" else f"dt = t_col·{m[1]}/{m[2]}"),
    (r"dt_([\d.]+)", lambda m: f"dt = t_col·{m[1]}"),
    (r"kn_x(.+)", lambda m: f"k_n ×{m[1]}"),
    (r"mesh_(\d+)", lambda m: f"mesh, {m[1]} facets"),
    (r"skin_([\d.]+)dp", lambda m: f"skin {m[1]} d_p"),
    (r"dump_([\d.]+)s", lambda m: f"dump every {m[1]} s"),
    (r"window_([\d.]+)rev", lambda m: f"{m[1]} rev"),
    (r"engine_(\w+)", lambda m: f"{m[1]} engine"),
    (r"integrator_(\w+)", lambda m: f"{m[1]} integrator"),
    (r"np_(\d+)", lambda m: f"{m[1]} ranks"),
]


def model_label(name: str | None) -> str:
    """A reduced model's name as a legend reads it; ``""`` for the scene as written.

    Examples
    --------
    >>> model_label("slice_10dp+dt_1/10")
    'slice 10 d_p, dt = t_col/10'
    >>> model_label("as written")
    ''
    """
    if not name or name == "as written":
        return ""
    parts = []
    for tok in name.split("+"):
        seed = re.search(r"_seed(\d+)$", tok)
        core = tok[: seed.start()] if seed else tok
        for pattern, fmt in _TOKEN_RULES:
            m = re.fullmatch(pattern, core)
            if m:
                parts.append(fmt(m))
                break
        else:
            parts.append(core.replace("_", " "))
        if seed:
            parts.append(f"seed {seed[1]}")
    return ", ".join(parts)


def _bias_text(bias: Any) -> str:
    """A model's measured bias (dict, number or text) in one line; ``""`` when not given."""
    if bias is None or bias == {} or bias == "":
        return ""
    if isinstance(bias, dict):
        return "; ".join(
            f"{k}: {_fmt(v) if _num(v) is not None else _bias_text(v)}" for k, v in bias.items() if _bias_text(v)
        )
    if _num(bias) is not None:
        return _fmt(bias)
    return str(bias)


_QUANTITY_LABEL = {
    "summary.angle_of_repose_deg": "θ",
    "summary.wall.velocity_ratio": "v_wall/ωR",
    "summary.wall.slip": "slip",
    "summary.wall.spin_over_omega": "wall spin/Ω",
    "summary.fill_level": "fill",
    "tvp_rms_rel": "TVP RMS/ωR",
    "profile.wall_layer_spin_over_omega": "wall-layer spin/Ω",
    "profile.wall_layer_velocity_ratio": "wall-layer TVP/ωR",
    "profile.wall_layer_slip": "wall-layer slip",
}


def _model_bias_text(model: dict) -> str:
    """A reduced model's measured bias per quantity it was judged on (``bias (bound …)``), from its evidence."""
    seen: dict[str, str] = {}
    for ev in (model.get("adequacy") or {}).values():
        q = ev.get("quantity")
        if q in seen or _num(ev.get("bias")) is None:
            continue
        label = _QUANTITY_LABEL.get(q, str(q).rsplit(".", 1)[-1])
        seen[q] = f"{label} {ev['bias']:+.2g} (bound {_fmt(ev.get('bound'), digits=2)})"
    return "; ".join(seen.values())


def _cost_md(pts: dict, costs: dict | None) -> list[str]:
    """The campaign's cost: measured per published point, and the plan's estimate for a fresh clone."""
    out = ["", "## Cost", ""]
    body, cpu, wall = [], 0.0, 0.0
    for n, p in sorted(pts.items()):
        c = (getattr(p.pub, "record", None) or {}).get("cost") or {}
        cs, ws = _num(c.get("cpu_s")), _num(c.get("wall_s"))
        cpu += cs or 0.0
        wall += ws or 0.0
        body.append(
            [n, p.model_name, _fmt(cs / 3600 if cs else None, digits=2), _fmt(ws / 3600 if ws else None, digits=2)]
        )
    if body:
        out += [
            "Measured, per published point (one rank unless the record says otherwise; this 2-core machine):",
            "",
            _table(
                ["point", "model", "CPU h", "wall h"],
                body + [["**total**", "", f"**{cpu / 3600:.2f}**", f"**{wall / 3600:.2f}**"]],
            ),
        ]
    if costs:
        rates = costs.get("rates") or {}
        rate_txt = ", ".join(f"{k} {v:.2g}" for k, v in sorted(rates.items()))
        out += [
            "",
            f"Estimate for the whole campaign from a fresh clone (nothing in the store), at the rates this "
            f"machine measured (median over the published points, particle-steps per CPU s: {rate_txt}), on "
            f"{costs['cores']} cores, points scheduled longest first; escalations (stage 2) not included:",
            "",
            _table(
                ["models", "points reduced", "CPU h", "wall h"],
                [
                    [k, f"{v['reduced']}/{v['points']}", f"{v['cpu_h']:.1f}", f"{v['wall_h']:.1f}"]
                    for k, v in costs["plans"].items()
                ],
            ),
        ]
        if costs.get("as_written"):
            out += [
                "",
                "Run as written by default (no study of their kind, or no adequate reduced model): "
                + ", ".join(f"{n} ({h:.2f} CPU h)" for n, h in costs["as_written"])
                + ".",
            ]
    return out


# ---- points ----------------------------------------------------------------------------------------


@dataclass
class _Point:
    """One published point as the figures use it."""

    name: str
    pub: Any  # liggghts_drum.campaign.store.Published
    profile: dict | None  # profile.csv as arrays (None when absent or unreadable)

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
        return _num(_get(self.summary, key))


def _points(store_points: dict) -> dict[str, _Point]:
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
        out[name] = _Point(name, pub, prof)
    return out


# ---- figure plumbing -------------------------------------------------------------------------------


@dataclass
class _Page:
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
    draw: Callable[[dict[str, _Point], list[str]], tuple[Any, _Page]]
    extra_points: tuple[str, ...] = ()  # shown when present, never reported "not run"
    claim_ids: tuple[str, ...] = ()  # claim id prefixes that belong here beside "Fig. N" sources


def _new_fig():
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


def _tvp_axes(ax, radius_mm: float = 50.0) -> None:
    ax.set_xlabel(fs.axis_label("r_mm"))
    ax.set_ylabel(fs.axis_label("v_t_mps"))
    ax.set_xlim(0, radius_mm)
    ax.axhline(0, color="0.85", lw=0.6, zorder=0)


def _plot_tvp(ax, p: _Point, *, colour: str, marker: str = "o", filled: bool = False, label: str = "") -> None:
    P = p.profile
    fs.profile_errorbar(
        ax, P["r_m"], P["v_t_mps"], P["v_t_err_mps"], colour=colour, marker=marker, filled=filled, label=label
    )


def _rigid(ax, omega: float, radius_m: float, label: str | None = None) -> None:
    fs.rigid_rotation(ax, omega, radius_m, label=label)


def _geometry(pts: dict[str, _Point], names) -> tuple[float, float]:
    """Ω and R of the first present point (the paper's 10 rpm and 50 mm otherwise)."""
    for n in names:
        if n in pts:
            return pts[n].omega, pts[n].radius_m
    return PAPER["omega_radps"], PAPER["radius_m"]


def _models_present(pts: dict[str, _Point], names) -> list[list[str]]:
    """Each present point's model and its measured bias: the record's own, else its adequacy evidence
    per quantity (what the index lists)."""
    rows = []
    for n in names:
        if n in pts:
            p = pts[n]
            rows.append([n, p.model_name, _bias_text(p.model.get("bias")) or _model_bias_text(p.model) or "–"])
    return rows


@functools.cache
def _paper_scenes() -> dict:
    """The paper's scenes by point name (``check.catalogue``): what the paper states, beside what ran."""
    from ..check import catalogue

    return catalogue()


def _paper_count(name: str) -> int | None:
    """The paper's particle count of point ``name`` (the full drum's), None for a point it does not know."""
    scene = _paper_scenes().get(name)
    return derive(scene).n_particles if scene is not None else None


def _wall(p: _Point | None) -> dict[str, str]:
    if p is None:
        return {}
    return {
        "vr": _fmt(p.s("wall.velocity_ratio"), p.s("wall.velocity_ratio_err")),
        "rigid": _fmt(p.s("wall.velocity_ratio_rigid")),
        "sr": _fmt(p.s("wall.spin_ratio"), p.s("wall.spin_ratio_err")),
        "so": _fmt(p.s("wall.spin_over_omega"), p.s("wall.spin_over_omega_err")),
        "regime": str(_get(p.summary, "regime") or "–"),
    }


# ---- the figures -----------------------------------------------------------------------------------


def _fig3(pts, missing):
    fig, ax = _new_fig()
    om, R = _geometry(pts, ["base"])
    _tvp_axes(ax, R * 1e3)
    _rigid(ax, om, R)
    ax.axvline(PAPER["r_s_m"] * 1e3, color=PAPER_COLOUR, ls="--", lw=1.0, label=r"paper: $r_s \approx 7.5$ mm")
    page = _Page(table_head=["quantity", "paper", "ours"])
    axes = [ax]
    p = pts.get("base")
    if p is not None and p.profile is not None:
        _plot_tvp(ax, p, colour=BASE_COLOUR, label=p.label("DEM, base (f ≈ 42 %)"))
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
            ["free surface r_s", "≈ 7.5 mm", _fmt(p.s("r_s_m"), scale=1e3, unit="mm")],
            [
                "wall-contact velocity / ωR",
                "slightly below rigid rotation",
                f"{_wall(p)['vr']} (rigid rotation of the wall layer: {_wall(p)['rigid']})",
            ],
            ["fill level", "≈ 42 %", _fmt(p.s("fill_level"), scale=100, unit="%")],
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
    fig, ax = _new_fig()
    om, R = _geometry(pts, ["base"])
    _tvp_axes(ax, R * 1e3)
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
    page = _Page(table_head=["eq. (1)", "r0 (mm)", "V_m (m/s)", "Ω̂ (rad/s)", "fit range (mm)"])
    page.table.append(
        [
            "paper (r0 by hand, V_m least squares, Ω̂ = 10 rpm)",
            "29",
            "0.302",
            _fmt(PAPER["omega_radps"], digits=4),
            "7.5 – 29",
        ]
    )
    p = pts.get("base")
    if p is not None and p.profile is not None:
        _plot_tvp(ax, p, colour=BASE_COLOUR, label=p.label("DEM, base"))
    if p is not None:
        pp = _get(p.summary, "nakagawa.paper_procedure")
        if isinstance(pp, dict) and _num(pp.get("vm_mps")) is not None:
            r0 = _num(pp.get("r0_m")) or PAPER["r0_m"]
            oh = _num(pp.get("omega_hat_radps")) or p.omega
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
                    _fmt(r0, scale=1e3),
                    _fmt(pp["vm_mps"], pp.get("vm_err_mps")),
                    _fmt(oh, digits=4),
                    f"{_fmt(rng[0], scale=1e3)} – {_fmt(rng[1], scale=1e3)}",
                ]
            )
        else:
            page.notes.append(
                "The summary has no `nakagawa.paper_procedure` fit (an analysis older than that "
                "fit): only the optimised fit is shown."
            )
        for key, style, text in (("omega_fixed", "-.", r"$\hat\Omega$ = Ω"), ("omega_free", ":", r"$\hat\Omega$ free")):
            f = _get(p.summary, f"nakagawa.{key}")
            if not isinstance(f, dict) or _num(f.get("r0_m")) is None or _num(f.get("vm_mps")) is None:
                continue
            oh = _num(f.get("omega_hat_radps")) or p.omega
            rng = f.get("r_range_m") or [None, None]
            page.table.append(
                [
                    f"ours, optimised r0 ({'Ω̂ = Ω' if key == 'omega_fixed' else 'Ω̂ free'})",
                    _fmt(f["r0_m"], f.get("r0_err_m"), scale=1e3),
                    _fmt(f["vm_mps"], f.get("vm_err_mps")),
                    _fmt(oh, f.get("omega_hat_err_radps"), digits=4),
                    f"{_fmt(rng[0], scale=1e3)} – {_fmt(rng[1], scale=1e3)}",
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


def _low_fill_rows(pts, names, mu_of) -> list[list[Any]]:
    rows = []
    for n in names:
        p = pts.get(n)
        if p is None:
            rows.append([n, "not run"] + ["–"] * 7)
            continue
        w = _wall(p)
        rows.append(
            [
                n,
                p.model_name,
                _fmt(p.s("fill_level"), scale=100, unit="%"),
                _fmt(p.s("angle_of_repose_deg"), p.s("angle_of_repose_err_deg"), unit="°"),
                _fmt(p.s("segment_half_angle_deg"), unit="°"),
                _fmt(p.s("mellmann_mu_w_crit")),
                w["vr"],
                w["so"],
                w["regime"],
            ]
        )
    return rows


def _tvp_family(pts, missing, names, title, *, marker, filled, label_of, colour_of, n_needed):
    fig, ax = _new_fig()
    om, R = _geometry(pts, names)
    _tvp_axes(ax, R * 1e3)
    _rigid(ax, om, R)
    for n in names:
        p = pts.get(n)
        if p is not None and p.profile is not None:
            _plot_tvp(ax, p, colour=colour_of(p), marker=marker, filled=filled, label=p.label(label_of(p)))
    _title(ax, title, missing, n_needed)
    _legend_below(fig, [ax])
    return fig, ax


def _mu(p: _Point) -> float:
    return float(p.scene.contact.mu_p)


def _mu_colour(p: _Point) -> str:
    return MU_COLOURS.get(round(_mu(p), 2), "tab:gray")


_LOW_HEAD = ["point", "model", "fill f", "θ", "ε", "μ_w* (eq. 5)", "v_wall/ωR", "spin/Ω", "regime"]


def _fig5(pts, missing):
    fig, _ax = _tvp_family(
        pts,
        missing,
        F26,
        "Fig. 5: TVPs at f ≈ 26 %, μ_p = μ_w = μ (11,220 spheres)",
        marker="o",
        filled=False,
        label_of=lambda p: f"μ = {_mu(p):.1f}",
        colour_of=_mu_colour,
        n_needed=len(F26),
    )
    page = _Page(table_head=_LOW_HEAD, table=_low_fill_rows(pts, F26, _mu))
    page.table.insert(
        0,
        ["paper (μ = 0.7)", "", "≈ 25–26 %", "25°", "67°", "0.27", "considerable slip", "", "slipping (Third et al.)"],
    )
    page.here = (
        "Our TVPs for μ = 0.3, 0.5, 0.7, 1.0 (one colour each, the same on every page) with errors, and "
        "the rigid-rotation line −Ωr. The table gives the quantities of the paper's Mellmann estimate: "
        "the paper states ε = 67°, θ = 25° and μ_w* = 0.27 for μ = 0.7."
    )
    page.notes.append(
        "The paper: for μ = 1.0 the profile is like Fig. 3 but the outermost particles move slower "
        "than the wall (slip) with a kink; the slip grows as μ falls; for μ = 0.5 and 0.3 a central "
        "core is almost stationary."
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
    page = _Page(table_head=["quantity", "paper", "ours"])
    spacing = 2 * math.pi * R / n_lines / (d.d_p_m if d else PAPER["d_p_m"])
    page.table = [
        ["drum diameter D", "100 mm", _fmt(2 * R, scale=1e3, unit="mm")],
        ["drum length L", "152 mm", _fmt(p.scene.drum.length_m, scale=1e3, unit="mm") if p else "–"],
        ["lifter particle diameter", "the nominal d_p (3 mm)", _fmt(d_l, scale=1e3, unit="mm") if p else "–"],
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


def _fig7(pts, missing):
    fig, _ax = _tvp_family(
        pts,
        missing,
        F26_LIFTERS,
        "Fig. 7: TVPs at f ≈ 26 % with lifters, μ_p = μ_w = μ",
        marker="^",
        filled=True,
        label_of=lambda p: f"μ = {_mu(p):.1f}, lifters",
        colour_of=_mu_colour,
        n_needed=len(F26_LIFTERS),
    )
    page = _Page(
        table_head=[
            "point",
            "model",
            "v_wall/ωR",
            "rigid rotation of the wall layer",
            "slip 1 − v/v_rigid",
            "spin/Ω",
            "regime",
        ]
    )
    page.table.append(["paper", "", "little or no slip", "0.97 (Fig. 9)", "≈ 0", "", "rolling"])
    for n in F26_LIFTERS:
        p = pts.get(n)
        if p is None:
            page.table.append([n, "not run", "–", "–", "–", "–", "–"])
            continue
        w = _wall(p)
        vr, rig = p.s("wall.velocity_ratio"), p.s("wall.velocity_ratio_rigid")
        slip = _fmt(1 - vr / rig) if vr is not None and rig else "–"
        page.table.append([n, p.model_name, w["vr"], w["rigid"], slip, w["so"], w["regime"]])
    page.here = (
        "Our TVPs with lifters for the four μ (filled triangles, the μ colours of Fig. 5) and −Ωr. The "
        "paper: the profiles are similar for all μ, like Fig. 3, with little or no slip at the wall."
    )
    return fig, page


def _fig8(pts, missing):
    names = ("f26_mu0.7", "f26_mu0.7_lifters")
    fig, ax = _new_fig()
    om, R = _geometry(pts, names)
    ax.axhline(PAPER["omega_radps"], **RIGID_STYLE, label=r"paper: $\Omega$ = 10 rpm = $\pi/3$ rad/s")
    ax.axhline(0, color="0.85", lw=0.6, zorder=0)
    # filled markers first, open ones over them: two similar curves both stay visible
    for n, marker, filled, lab in (
        (names[1], "^", True, "μ = 0.7, lifters"),
        (names[0], "o", False, "μ = 0.7, no lifters"),
    ):
        p = pts.get(n)
        if p is None or p.profile is None:
            continue
        P = p.profile
        colour = MU_COLOURS[0.7] if n == names[0] else "darkgreen"
        ax.errorbar(
            P["r_m"] * 1e3,
            P["spin_radps"],
            yerr=np.nan_to_num(P["spin_err_radps"]),
            fmt=marker + "-",
            ms=3.2,
            lw=0.6,
            elinewidth=0.7,
            capsize=0,
            color=colour,
            mfc=colour if filled else "none",
            mew=0.8,
            label=p.label(lab),
        )
    ax.set_xlim(0, R * 1e3)
    ax.set_xlabel(fs.axis_label("r_mm"))
    ax.set_ylabel(fs.axis_label("spin_radps"))
    _title(ax, "Fig. 8: spin profiles with and without lifters, f ≈ 26 %, μ = 0.7", missing, 2)
    _legend_below(fig, [ax])
    page = _Page(table_head=["point", "model", "wall-contact spin/Ω", "paper"])
    for n, said in ((names[0], "significantly faster than Ω"), (names[1], "slightly above Ω")):
        p = pts.get(n)
        page.table.append([n, p.model_name if p else "not run", _wall(p).get("so", "–"), said])
    page.here = (
        "Our spin profiles (the component along the drum axis, rad/s, with errors) without lifters (open "
        "circles) and with lifters (filled triangles, darker green), and the paper's line Ω = π/3 rad/s. "
        "The paper notes the negative spins fall between the discrete wall layers (few particles)."
    )
    return fig, page


def _ratio_plot(pts, missing, names, x_of, xlabel, title, n_needed):
    """Figs. 9, 12: wall-contact velocity and spin over ωR against ``x_of(point)``."""
    fig, ax = _new_fig()
    ax.axhline(
        PAPER["rigid_ratio"],
        color=PAPER_COLOUR,
        lw=1.2,
        ls="--",
        label=f"paper: rigid rotation of the wall layer, {PAPER['rigid_ratio']:g}",
    )
    series = {"v": ([], [], []), "s": ([], [], []), "rig": ([], [], [])}
    reduced = []
    for n in names:
        p = pts.get(n)
        if p is None:
            continue
        x = x_of(p)
        if x is None:
            continue
        for key, q in (("v", "wall.velocity_ratio"), ("s", "wall.spin_ratio"), ("rig", "wall.velocity_ratio_rigid")):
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
    ax.set_xlabel(xlabel)
    ax.set_ylabel(r"wall contacts: $v/\omega R$, $\omega_z a/\omega R$")
    _title(ax, title, missing, n_needed)
    _legend_below(fig, [ax])
    return fig, ax, reduced


def _fill_x(p: _Point) -> float | None:
    # the nominal fill from the paper's particle count, as the paper labels its points (11,220 -> ~26 %):
    # the surface-derived fill of a shallow slipping bed reads low (6 % for 4,500 spheres, nominal 10 %)
    scene = _paper_scenes().get(p.name) or p.scene
    return derive(scene).fill_level


def _fig9(pts, missing):
    fig, ax, reduced = _ratio_plot(
        pts,
        missing,
        FILL_SERIES,
        _fill_x,
        r"fill fraction $f$ (nominal, from the particle count)",
        "Fig. 9: wall-contact velocity and spin against fill, μ = 0.7, no lifters",
        len(FILL_SERIES),
    )
    ax.set_xlim(0.0, 0.5)
    page = _Page(
        table_head=[
            "point",
            "N (paper, full drum)",
            "N (as run)",
            "model",
            "fill f (nominal: the plot's axis)",
            "fill f (measured, from r_s)",
            "v_wall/ωR",
            "rigid",
            "spin·a/ωR",
            "spin/Ω",
            "regime",
        ]
    )
    for n in FILL_SERIES:
        p = pts.get(n)
        n_paper = _paper_count(n)
        if p is None:
            page.table.append([n, f"{n_paper:,}" if n_paper else "–", "–", "not run"] + ["–"] * 7)
            continue
        w = _wall(p)
        page.table.append(
            [
                n,
                f"{n_paper:,}" if n_paper else "–",
                f"{derive(p.scene).n_particles:,}",
                p.model_name,
                _fmt(_fill_x(p), scale=100, unit="%"),
                _fmt(p.s("fill_level"), scale=100, unit="%"),
                w["vr"],
                w["rigid"],
                w["sr"],
                w["so"],
                w["regime"],
            ]
        )
    page.here = (
        "Our wall-contact tangential velocity and spin (the particle's surface speed ω_z·a), both over the "
        "wall speed ωR, against the nominal fill fraction (particle count and packing), with errors; "
        "the paper's 0.97 line (rolling: outermost centres at r ≈ 48.5 mm) and, as grey dashes, "
        "the rigid-rotation ratio of our own wall layer. "
        "The paper: a smooth transition from slipping to rolling as the fill rises. In the table, N (paper) "
        "is the full drum's particle count the paper states or implies for the point, N (as run) the count "
        "the model ran (a periodic slice holds its share); the nominal fill (the plot's x axis) comes from "
        "the paper's count, the measured one from our free surface r_s, which reads low in slipping beds "
        "(docs/analysis.md, where r_s and the fill definition break down)."
    )
    if reduced:
        page.notes.append("Reduced models: " + "; ".join(reduced) + ".")
    return fig, page


def _fig10(pts, missing):
    names = ("base", "base_lifters")
    fig, ax = _new_fig()
    om, R = _geometry(pts, names)
    _tvp_axes(ax, R * 1e3)
    _rigid(ax, om, R)
    for n, marker, filled, lab in ((names[1], "^", True, "lifters"), (names[0], "o", False, "no lifters")):
        p = pts.get(n)
        if p is None or p.profile is None:
            continue
        th = _fmt(p.s("angle_of_repose_deg"), p.s("angle_of_repose_err_deg"), unit="°")
        _plot_tvp(
            ax,
            p,
            colour=BASE_COLOUR if n == "base" else "0.45",
            marker=marker,
            filled=filled,
            label=p.label(f"f ≈ 42 %, {lab}, θ = {th}"),
        )
    ax.text(
        0.98,
        0.96,
        f"paper: θ = {PAPER['theta_base_deg']:g}° with and without lifters",
        transform=ax.transAxes,
        ha="right",
        va="top",
        fontsize=7.5,
        color=PAPER_COLOUR,
        bbox=dict(fc="white", ec="0.8", lw=0.5),
    )
    _title(ax, "Fig. 10: TVPs with and without lifters, f ≈ 42 %", missing, 2)
    _legend_below(fig, [ax], ncol=1)
    page = _Page(table_head=["point", "model", "θ (paper 27.4°)", "v_wall/ωR", "regime"])
    for n in names:
        p = pts.get(n)
        if p is None:
            page.table.append([n, "not run", "–", "–", "–"])
            continue
        page.table.append(
            [
                n,
                p.model_name,
                _fmt(p.s("angle_of_repose_deg"), p.s("angle_of_repose_err_deg"), unit="°"),
                _wall(p)["vr"],
                _wall(p)["regime"],
            ]
        )
    page.here = (
        "Our base-case TVPs without lifters (open circles, black) and with lifters (filled triangles, "
        "grey), −Ωr, and the paper's θ = 27.4° for both as a note (our θ in the legend and the table). "
        "The paper: the profiles are similar; lifters do not change a high-fill bed."
    )
    return fig, page


def _fig11(pts, missing):
    fig, ax = _tvp_family(
        pts,
        missing,
        CLUMPS,
        "Fig. 11: TVPs of 11,220 clumps, d_b = d_p/2, μ_w = 0.7, μ_p varied",
        marker="s",
        filled=False,
        label_of=lambda p: f"clumps, μ_p = {_mu(p):.1f}",
        colour_of=_mu_colour,
        n_needed=len(CLUMPS),
    )
    p = pts.get("clumps_muw0.3")
    if p is not None and p.profile is not None:
        _plot_tvp(ax, p, colour="0.6", marker="x", label=p.label("clumps, μ_p = 0.7, μ_w = 0.3 (§4 text)"))
        _legend_below(fig, [ax])
    page = _Page(
        table_head=["point", "model", "d_p", "fill f (paper ≈ 28 %)", "r_s", "θ", "v_wall/ωR", "spin/Ω", "regime"]
    )
    for n in CLUMPS + ("clumps_muw0.3",):
        q = pts.get(n)
        if q is None:
            page.table.append([n, "not run"] + ["–"] * 7)
            continue
        w = _wall(q)
        page.table.append(
            [
                n,
                q.model_name,
                _fmt(derive(q.scene).d_p_m, scale=1e3, unit="mm"),
                _fmt(q.s("fill_level"), scale=100, unit="%"),
                _fmt(q.s("r_s_m"), scale=1e3, unit="mm"),
                _fmt(q.s("angle_of_repose_deg"), q.s("angle_of_repose_err_deg"), unit="°"),
                w["vr"],
                w["so"],
                w["regime"],
            ]
        )
    page.here = (
        "Our clump TVPs for μ_p = 0.3, 0.5, 0.7, 1.0 (squares, μ colours) with μ_w = 0.7, and −Ωr; the "
        "§4 case μ_w = 0.3 (grey crosses) when it is published. The paper states d_p = 2.88 mm, "
        "d_b = d_p/2 (the caption misprints d_b = 2.88 mm), f ≈ 28 % depending noticeably on μ_p, no "
        "slip, eq. (1) holding for r > r_s and a steeper gradient at r_s; with μ_w = 0.3 the bed slides "
        "on the wall as a rigid body."
    )
    return fig, page


def _db_x(p: _Point) -> float | None:
    return float(p.scene.particles.db_ratio) if p.scene.particles.shape == "clump" else None


def _fig12(pts, missing):
    fig, ax, reduced = _ratio_plot(
        pts,
        missing,
        DB_SERIES,
        _db_x,
        r"$d_b/d_p$",
        "Fig. 12: wall-contact velocity and spin against d_b/d_p, μ = 0.7",
        len(DB_SERIES),
    )
    ax.set_xlim(0, 1.05)
    ax.axvspan(0, PAPER["db_spin_below"], color="tab:purple", alpha=0.06, zorder=0)
    ax.axvspan(PAPER["db_roll_above"], 1.05, color="0.5", alpha=0.06, zorder=0)
    # above the 0.97 line: no ratio of ours reaches there; each label inside its region
    fs.label_region(ax, 0, PAPER["db_spin_below"], 1.07, "paper: significant spin (< 0.3)", color="tab:purple")
    fs.label_region(ax, PAPER["db_roll_above"], 1.05, 1.07, "paper: little rotation, rolling (> 0.4)", color="0.3")
    page = _Page(table_head=["point", "d_b/d_p", "d_p", "model", "v_wall/ωR", "rigid", "spin·a/ωR", "spin/Ω", "regime"])
    for n in DB_SERIES:
        p = pts.get(n)
        if p is None:
            page.table.append([n, "–", "–", "not run"] + ["–"] * 5)
            continue
        w = _wall(p)
        page.table.append(
            [
                n,
                _fmt(_db_x(p)),
                _fmt(derive(p.scene).d_p_m, scale=1e3, unit="mm"),
                p.model_name,
                w["vr"],
                w["rigid"],
                w["sr"],
                w["so"],
                w["regime"],
            ]
        )
    page.here = (
        "Our wall-contact velocity and spin over ωR against d_b/d_p (equal-volume clumps, μ_p = μ_w = 0.7; "
        "d_b/d_p = 0.5 is the clumps_mu0.7 point), with errors, the paper's 0.97 line and the paper's two "
        "regions: significant spin below 0.3, little rotation (rolling) above 0.4."
    )
    if reduced:
        page.notes.append("Reduced models: " + "; ".join(reduced) + ".")
    return fig, page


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
        _fig5,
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
        _fig7,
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
        _fig8,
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
        _fig9,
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
        _fig10,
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
        _fig11,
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
        _fig12,
    ),
)


# ---- claims ----------------------------------------------------------------------------------------


def _figures_of(source: str) -> set[int]:
    """Figure numbers a claim's ``source`` names ("Fig. 3, §4", "Figs. 5 and 8", "Figs. 3–5")."""
    out: set[int] = set()
    for m in re.finditer(r"Figs?\.\s*((?:\d+\s*(?:,|and|&|–|-)?\s*)+)", source or ""):
        text = m[1]
        for a, b in re.findall(r"(\d+)\s*[–-]\s*(\d+)", text):
            out.update(range(int(a), int(b) + 1))
        out.update(int(x) for x in re.findall(r"\d+", text))
    return out


def _claims_of(spec: FigureSpec, rows: list[dict]) -> list[dict]:
    return [
        r
        for r in rows
        if spec.number in _figures_of(str(r.get("source", "")))
        or str(r.get("id", "")).startswith(f"F{spec.number}.")
        or any(str(r.get("id", "")).startswith(p) for p in spec.claim_ids)
    ]


def _verdict_class(v: Any) -> str:
    v = str(v or "").strip().lower()
    return v if v in ("pass", "fail", "information") else "undecided"


def _counts(rows: list[dict]) -> dict[str, int]:
    c = {"pass": 0, "fail": 0, "undecided": 0, "information": 0}
    for r in rows:
        c[_verdict_class(r.get("verdict"))] += 1
    return c


def _physics(rows: list[dict]) -> list[dict]:
    """The rows counted as physics claims: neither input echoes nor information."""
    return [r for r in rows if r.get("kind") not in ("input", "information")]


def summary_line(rows: list[dict]) -> str:
    """``"physics: N pass, M fail, K undecided; inputs: ..."``: physics claims and input echoes apart.

    A row whose ``kind`` is ``"input"`` is an input echo, ``"information"`` a claim reported for
    information (counted apart, after the physics, when there is one); every other row is physics.
    """
    inp = [r for r in rows if r.get("kind") == "input"]
    info = [r for r in rows if r.get("kind") == "information"]
    fmt = lambda c: f"{c['pass']} pass, {c['fail']} fail, {c['undecided']} undecided"  # noqa: E731
    shown = f"; information (not counted): {len(info)}" if info else ""
    return f"physics: {fmt(_counts(_physics(rows)))}{shown}; inputs: {fmt(_counts(inp))}"


def undecided_line(rows: list[dict]) -> str:
    """What the undecided verdicts are (not run, no value, within a reduced model's bias), by kind."""
    parts = []
    for kind, sel in (
        ("physics", _physics(rows)),
        ("inputs", [r for r in rows if r.get("kind") == "input"]),
    ):
        why: dict[str, int] = {}
        for r in sel:
            if _verdict_class(r.get("verdict")) == "undecided":
                v = str(r.get("verdict") or "no verdict")
                why[v] = why.get(v, 0) + 1
        parts.append(f"{kind} " + (", ".join(f"{n} {v}" for v, n in sorted(why.items())) or "none"))
    return "Undecided: " + "; ".join(parts) + "."


def _model_cell(r: dict) -> str:
    """The model(s) behind a claim and their measured bias.

    ``model`` is a name, or ``{point: name}`` for a claim on several points (then ``bias`` is
    ``{point: bias}``); points run as written without a bias collapse to "as written".
    """
    model, bias = r.get("model"), r.get("bias")
    if isinstance(model, dict):
        if not model:
            return "–"
        biases = bias if isinstance(bias, dict) and set(bias) <= set(model) else {}
        if set(model.values()) == {"as written"} and not any(_bias_text(b) for b in biases.values()):
            return "as written"
        parts = []
        for point, name in model.items():
            b = _bias_text(biases.get(point))
            parts.append(f"{point}: {name}" + (f" (bias {b})" if b else ""))
        return "; ".join(parts)
    b = _bias_text(bias)
    model = model or "–"
    return f"{model}; bias {b}" if b else str(model)


_CLAIM_HEAD = [
    "claim",
    "source",
    "paper",
    "tolerance source",
    "ours ± error",
    "model (measured bias)",
    "procedure",
    "verdict",
    "note",
]


def _claim_row(r: dict) -> list[str]:
    verdict = str(r.get("verdict") or "undecided")
    mark = {"pass": "**pass**", "fail": "**FAIL**"}.get(verdict, verdict)
    note = "; ".join(x for x in (r.get("note"), r.get("bias_check")) if x)
    return [
        f"{r.get('id', '?')}: {r.get('text', '')}",
        r.get("source", ""),
        r.get("paper", ""),
        r.get("tolerance_source") or "–",
        r.get("ours", ""),
        _model_cell(r),
        r.get("procedure") or "–",
        mark,
        note,
    ]


def _claims_md(rows: list[dict]) -> str:
    out = [
        "# Claims of Third et al. (2010) against our runs",
        "",
        "[index](index.md)",
        "",
        f"**{summary_line(rows)}**",
        "",
        "A value claim passes when |ours − paper| ≤ tol + 2σ; ranges, trends and comparisons use the rules "
        "of `liggghts_drum/check.py`. *Undecided* is every verdict that is neither pass nor fail (not run, "
        "no value). The model column names the model each value came from (“as written” or a reduced "
        "model) with the bias its adequacy study measured.",
        "",
    ]
    info = [r for r in rows if r.get("kind") == "information"]
    sections = [("Physics claims", _physics(rows), "physics")]
    if info:
        sections.append(("Information (reported with its rule's verdict, not counted)", info, "information"))
    sections.append(
        (
            "Input echoes (the scene or the analysis settings say what the paper says)",
            [r for r in rows if r.get("kind") == "input"],
            "inputs",
        )
    )
    for title, sel, label in sections:
        c = _counts(sel)
        count = (
            f"{label}: {len(sel)}"
            if label == "information"
            else f"{label}: {c['pass']} pass, {c['fail']} fail, {c['undecided']} undecided"
        )
        out += [f"## {title}", "", count, ""]
        out += [_table(_CLAIM_HEAD, [_claim_row(r) for r in sel]) if sel else "(none)", ""]
    out += _failures_md(rows)
    return "\n".join(out)


def _failures_md(rows: list[dict]) -> list[str]:
    """Every failing claim with its measured explanation (``explanations.toml``), or flagged without one."""
    fails = [r for r in rows if r.get("verdict") == "fail"]
    if not fails:
        return []
    out = ["## Failures, explained", ""]
    for r in fails:
        ex = r.get("explanation") or {}
        if ex:
            ev = f" ({ex['evidence']})" if ex.get("evidence") else ""
            stale = ex.get("stale") or []
            flag = f" **Stale: the store no longer gives what this quotes: {'; '.join(stale)}.**" if stale else ""
            out.append(
                f"- **{r['id']}** ({_cell(r.get('ours'))} against {_cell(r.get('paper'))}): {ex['cause']}{ev}{flag}"
            )
        else:
            out.append(f"- **{r['id']}**: **not explained yet**")
    return out + [""]


def _tolerances_md(rows: list[dict]) -> list[str]:
    """Every claim's tolerance and where it comes from (values.toml ``tolerance_source``), by category."""
    if not rows:
        return []
    by: dict[str, int] = {}
    for r in rows:
        cat = str(r.get("tolerance_source") or "not given").partition(":")[0]
        by[cat] = by.get(cat, 0) + 1
    return [
        "",
        "## Tolerances and where they come from",
        "",
        "Each claim's tolerance is the precision the paper states (`paper`), a figure's reading resolution "
        "(`figure`), a physical argument (`physics`), a threshold that is the analysis's own or the project's "
        "reading of a word (`analysis`), or exact for an input (`input`): "
        + ", ".join(f"{k} {v}" for k, v in sorted(by.items()))
        + ".",
        "",
        _table(
            ["claim", "kind", "paper (tolerance)", "tolerance source"],
            [
                [r.get("id", "?"), r.get("kind", ""), r.get("paper", ""), r.get("tolerance_source") or "not given"]
                for r in rows
            ],
        ),
    ]


# ---- pages -----------------------------------------------------------------------------------------


def _fig_name(n: int) -> str:
    return f"fig{n:02d}"


def _placeholder(text: str):
    fig, ax = _new_fig()
    ax.axis("off")
    ax.text(
        0.5, 0.5, textwrap.fill(text, 70), ha="center", va="center", fontsize=9, color="tab:red", transform=ax.transAxes
    )
    return fig


def _page_md(
    spec: FigureSpec,
    page: _Page,
    missing: list[str],
    no_data: list[str],
    pts: dict[str, _Point],
    claims: list[dict],
    failed: str | None,
) -> str:
    n = spec.number
    name = _fig_name(n)
    nav = ["[index](index.md)", "[claims](claims.md)"]
    if n > 3:
        nav.append(f"[← Fig. {n - 1}]({_fig_name(n - 1)}.md)")
    if n < 12:
        nav.append(f"[Fig. {n + 1} →]({_fig_name(n + 1)}.md)")
    out = [f"# Fig. {n}: {spec.title}", "", " · ".join(nav), ""]
    if missing:
        out += [f"**not run: {', '.join(missing)}**", ""]
    if no_data:
        out += [f"**published without the data this figure needs: {', '.join(no_data)}**", ""]
    out += [f"**The paper.** {spec.paper}", "", f"**Here.** {page.here}", ""]
    if failed:
        out += [f"**The figure could not be drawn:** {failed}", ""]
    out += [f"![Fig. {n}]({FIG_DIR}/{name}.png)", "", f"([SVG]({FIG_DIR}/{name}.svg))", ""]
    for note in page.notes:
        out += [note, ""]
    models = _models_present(pts, spec.points + spec.extra_points)
    out += ["## Models", ""]
    if models:
        out += [
            "Each curve's model: “as written” is the paper's scene; a reduced model is named in the legend.",
            "",
            _table(["point", "model", "measured bias"], models),
            "",
        ]
    else:
        out += ["(no point of this figure is published)", ""]
    if page.table:
        out += ["## The paper's values and ours", "", _table(page.table_head, page.table), ""]
    out += ["## Claims", ""]
    if claims:
        out += [f"{summary_line(claims)}", "", _table(_CLAIM_HEAD, [_claim_row(r) for r in claims]), ""]
    else:
        out += ["(no claim names this figure)", ""]
    return "\n".join(out)


def _index_md(
    rows: list[dict],
    pages: list[tuple[FigureSpec, list[str], list[dict]]],
    pts: dict[str, _Point],
    costs: dict | None = None,
) -> str:
    out = [
        "# Third et al. (2010), Granular Matter 12:587–595: the campaign report",
        "",
        f"**{summary_line(rows)}**",
        "",
        undecided_line(rows),
        "",
        "Physics claims are what the paper found; input echoes are the values the paper's scene and analysis "
        "set, checked to be what we ran. Every page shows the paper's figure as we reproduce it, the values the "
        "paper states drawn on it, and the claims of that figure.",
        "",
        "## Contents",
        "",
        f"- [All claims](claims.md) ({len(rows)})",
    ]
    for spec, missing, claims in pages:
        c = _counts(claims)
        run = len(spec.points) - len(missing)
        out.append(
            f"- [Fig. {spec.number}: {spec.title}]({_fig_name(spec.number)}.md): {run}/{len(spec.points)} "
            f"points run; claims {c['pass']} pass, {c['fail']} fail, {c['undecided']} undecided"
            + (f"; not run: {', '.join(missing)}" if missing else "")
        )
    fails = _failures_md(rows)
    if fails:
        out += ["", *fails[:-1]]
    out += _tolerances_md(rows)
    out += ["", "## Published points", ""]
    if pts:
        out.append(
            _table(
                ["point", "model", "measured bias", "regime", "θ", "v_wall/ωR"],
                [
                    [
                        n,
                        p.model_name,
                        _model_bias_text(p.model) or "–",
                        _wall(p)["regime"],
                        _fmt(p.s("angle_of_repose_deg"), p.s("angle_of_repose_err_deg"), unit="°"),
                        _wall(p)["vr"],
                    ]
                    for n, p in sorted(pts.items())
                ],
            )
        )
    else:
        out.append("(the store is empty)")
    out += _cost_md(pts, costs)
    return "\n".join(out) + "\n"


def render_report(store_points: dict, rows: list[dict], out_dir, costs: dict | None = None) -> list[Path]:
    """Write the campaign report: ``index.md``, ``claims.md`` and one page per figure (Figs. 3-12).

    Parameters
    ----------
    store_points : dict
        ``point name -> Published``, as :func:`liggghts_drum.campaign.store.load_store` returns
        (any object with ``.scene``, ``.summary``, ``.profile`` and ``.record`` will do).
    rows : list of dict
        Claim rows with keys ``id, text, source, kind ("physics" | "input"), paper, ours, verdict,
        model, bias, procedure, note``. A row belongs to a figure's page when its ``source`` names
        the figure (or its id starts ``F<n>.``; Mellmann's ``M.*`` go with Fig. 5).
    out_dir : path
        Created if needed; the figures go to ``out_dir/figures/figNN.png`` and ``.svg``.
    costs : dict, optional
        The fresh-clone estimate (:func:`liggghts_drum.campaign.reproduce.cost_estimate`) for the
        index's cost section; the measured costs come from the points' records.

    Returns
    -------
    list of Path
        Every file written: ``index.md``, ``claims.md``, then per figure its page, PNG and SVG.

    Notes
    -----
    Points missing from the store are listed as "not run" on the page and on the plot; a point
    published without a profile or summary is listed as lacking data. A figure that cannot be drawn
    (unexpected data) is logged, replaced by a notice and does not stop the report.
    """
    out = Path(out_dir)
    (out / FIG_DIR).mkdir(parents=True, exist_ok=True)
    rows = list(rows or [])
    pts = _points(store_points)
    written: list[Path] = []
    pages = []
    page_files: list[Path] = []
    for spec in FIGURES:
        name = _fig_name(spec.number)
        missing = [n for n in spec.points if n not in pts]
        if spec.number == 6 and any(n in pts for n in spec.points + spec.extra_points):
            missing = []  # the geometry needs one lifter point, any of them
        no_data = [
            n
            for n in spec.points + spec.extra_points
            if n in pts and (pts[n].pub.summary is None or (pts[n].profile is None and spec.number not in (6, 9, 12)))
        ]
        failed = None
        try:
            fig, page = spec.draw(pts, missing)
        except Exception as exc:  # a report page must not stop the others
            log.exception("Fig. %d could not be drawn", spec.number)
            failed = f"{type(exc).__name__}: {exc}"
            fig, page = _placeholder(f"Fig. {spec.number} could not be drawn: {failed}"), _Page()
        png, svg = fs.save(fig, out / FIG_DIR / f"{name}.png")
        claims = _claims_of(spec, rows)
        md = out / f"{name}.md"
        atomic_write_text(md, _page_md(spec, page, missing, no_data, pts, claims, failed))
        if missing:
            log.info("Fig. %d: not run: %s", spec.number, ", ".join(missing))
        page_files += [md, png, svg]
        pages.append((spec, missing, claims))
    index = atomic_write_text(out / "index.md", _index_md(rows, pages, pts, costs))
    claims_md = atomic_write_text(out / "claims.md", _claims_md(rows) + "\n")
    written += [index, claims_md] + page_files
    log.info("report: %d files in %s (%s)", len(written), out, summary_line(rows))
    return written
