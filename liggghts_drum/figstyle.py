"""One style for every figure: look, file formats, axis labels, legends and the paper's values.

Every chart of the package (per-run figures in :mod:`liggghts_drum.plots`, the sweep's, the
tradeoff study's, the crosscheck's and the campaign report's) is drawn through this module:

* :func:`subplots` applies the one style (:data:`RC`, black-on-white line plots with inward ticks,
  like the paper's figures) and makes the figure;
* :func:`save` writes each figure as PNG **and** SVG (text kept as text, no date: stable diffs);
* :func:`axis_label` / :func:`value_label` turn a dotted scene or summary key (``contact.mu_p``)
  into its name, symbol and unit ("particle friction $\\mu_p$"), from :data:`LABELS`;
* :func:`legend_below` puts one legend under the axes, where it cannot cover data, and
  :func:`label_region` labels a shaded x-region inside it, wrapped to its width;
* :func:`paper_value` reads a value the paper states from ``values.toml`` (by claim id), and
  :func:`rigid_rotation`, :func:`profile_errorbar`, :func:`nakagawa_curve`, :func:`paper_hline`
  draw the lines the paper's figures have (``-Ωr``, eq. (1), the 0.97 ratio, θ = 27.4°).

Plotting only reads results; this module reads nothing but ``values.toml``.
"""

from __future__ import annotations

import functools
import logging
import math
import tomllib
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .physics import rpm_to_radps

log = logging.getLogger(__name__)

__all__ = [
    "COLOURS",
    "FORMATS",
    "MARKERS",
    "LABELS",
    "PAPER_COLOUR",
    "RC",
    "RIGID_STYLE",
    "annotate_apart",
    "axis_label",
    "legend_below",
    "nakagawa_curve",
    "paper_hline",
    "paper_value",
    "profile_errorbar",
    "rigid_rotation",
    "save",
    "subplots",
    "value_label",
    "is_paper_geometry",
    "label_region",
]

#: Every figure is written in these formats, side by side (``name.png``, ``name.svg``).
FORMATS = ("png", "svg")
DPI = 150

#: Series colours, in order (black first, like the paper's figures); markers go with them.
COLOURS = ("black", "tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:gray")
MARKERS = "osD^v<>ph*"

#: The one style (matplotlib rcParams) of every figure.
RC: dict[str, Any] = {
    "font.size": 8.5,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "legend.fontsize": 7,
    "legend.frameon": False,
    "xtick.direction": "in",
    "ytick.direction": "in",
    "xtick.minor.visible": False,
    "axes.linewidth": 0.8,
    "lines.linewidth": 1.0,
    "lines.markersize": 4,
    "errorbar.capsize": 0,
    "axes.prop_cycle": matplotlib.cycler(color=list(COLOURS)),
    "savefig.dpi": DPI,
    "savefig.bbox": "tight",
    "svg.fonttype": "none",
    "svg.hashsalt": "liggghts_drum",
}

PAPER_COLOUR = "0.35"  # lines of the paper's stated values
RIGID_STYLE = dict(color=PAPER_COLOUR, lw=1.2, ls="-", zorder=3)


def subplots(*args, **kwargs):
    """``plt.subplots`` in the package's style (:data:`RC`); returns ``(fig, axes)``."""
    matplotlib.rcParams.update(RC)
    return plt.subplots(*args, **kwargs)


def save(fig, path: str | Path, *, formats: tuple[str, ...] = FORMATS) -> list[Path]:
    """Write ``fig`` once per format beside each other (``path`` with each suffix) and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : path
        The file name; its suffix is replaced by each of ``formats``.
    formats : tuple of str
        Default :data:`FORMATS` (PNG and SVG).

    Returns
    -------
    list of Path
        The files written, in the order of ``formats``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    out = []
    with matplotlib.rc_context(RC):
        # The tight box once for every format: savefig's bbox_inches="tight" lays the whole figure out
        # again for each (all its text measured anew), which cost a quarter of the time of a PNG + SVG.
        fig.draw_without_rendering()
        bbox = fig.get_tightbbox(fig.canvas.get_renderer()).padded(matplotlib.rcParams["savefig.pad_inches"])
        for ext in formats:
            p = path.with_suffix("." + ext)
            meta = {"Date": None} if ext == "svg" else {}
            fig.savefig(p, dpi=DPI, bbox_inches=bbox, metadata=meta)
            out.append(p)
    plt.close(fig)
    return out


# ---- names, symbols and units ----------------------------------------------------------------------

#: Dotted scene, summary and profile keys -> (name, symbol, unit); the one place labels are spelt.
LABELS: dict[str, tuple[str, str, str]] = {
    # scene
    "contact.mu_p": ("particle friction", r"$\mu_p$", ""),
    "drum.mu_wall": ("wall friction", r"$\mu_w$", ""),
    "contact.kn_npm": ("normal stiffness", r"$k_n$", "N/m"),
    "contact.kt_npm": ("tangential stiffness", r"$k_t$", "N/m"),
    "contact.eta_n": ("normal damping factor", r"$\eta_n$", ""),
    "contact.eta_t": ("tangential damping factor", r"$\eta_t$", ""),
    "particles.fill_level": ("fill level", r"$f$", ""),
    "geometry.fill_level": ("fill level", r"$f$", ""),
    "particles.count": ("number of particles", r"$N$", ""),
    "particles.diameter_m": ("particle diameter", r"$d_p$", "m"),
    "particles.db_ratio": ("clump sphere ratio", r"$d_b/d_p$", ""),
    "particles.shape": ("particle shape", "", ""),
    "drum.rpm": ("drum speed", r"$n$", "rpm"),
    "drum.diameter_m": ("drum diameter", r"$D$", "m"),
    "drum.length_m": ("drum length", r"$L$", "m"),
    "drum.wall": ("drum wall", "", ""),
    "drum.end_caps": ("end caps", "", ""),
    "lifters.enabled": ("lifters", "", ""),
    "lifters.spacing_dp": ("lifter spacing", "", r"$d_p$"),
    "run.dt_fraction": ("time step", r"$\Delta t/t_{col}$", ""),
    "run.revolutions": ("simulated revolutions", "", "rev"),
    "run.seed": ("seed", "", ""),
    "run.skin_m": ("neighbour skin", "", "m"),
    "engine.name": ("engine", "", ""),
    "engine.integrator": ("integrator", "", ""),
    "engine.np": ("MPI ranks", "", ""),
    # summary
    "fill_level": ("fill level", r"$f$", ""),
    "angle_of_repose_deg": ("dynamic angle of repose", r"$\theta$", "°"),
    "r_s_m": ("free-surface position", r"$r_s$", "m"),
    "wall.velocity_ratio": ("wall-contact tangential velocity", r"$v/\omega R$", ""),
    "wall.spin_ratio": ("wall-contact spin", r"$\omega_z a/\omega R$", ""),
    "wall.spin_over_omega": ("wall-contact spin", r"$\omega_z/\Omega$", ""),
    # the wall layer along the arc (analysis/wall_arc.py)
    "wall_arc.phi_deg": ("position on the wall from the bottom toward the rising side", r"$\varphi$", "°"),
    "wall_arc.contacts_per_frame": ("wall-layer grains per bin", "", "per frame"),
    "wall_arc.pressed_per_frame": ("grains the wall pushes per bin", r"$F_n > 0$", "per frame"),
    "wall_arc.slip": ("wall slip", r"$s = 1 - v_\varphi/v_{rigid}$", ""),
    "wall_arc.spin_over_omega": ("wall-layer spin", r"$\omega_z/\Omega$", ""),
    "wall_arc.mobilised_friction": ("mobilised friction", r"$\langle|F_t|/\mu_w F_n\rangle$", ""),
    "wall_arc.sliding_fraction": ("sliding fraction", r"$|F_t| = \mu_w F_n$", ""),
    "wall_arc.f_t_over_mu_f_n": ("signed wall friction", r"$\langle F_t\rangle/\mu_w\langle F_n\rangle$", ""),
    "wall_arc.friction": ("wall friction", "", r"units of $\mu_w F_n$"),
    # profiles and time
    "r_mm": ("distance from the axis along A–B", r"$r$", "mm"),
    "v_t_mps": ("tangential velocity", r"$v_t$", "m/s"),
    "spin_radps": ("spin", r"$\omega_z$", "rad/s"),
    "count": ("particles per slice", "", "samples"),
    "time_rev": ("time since the drum started", r"$t\,\Omega/2\pi$", "revolutions"),
    "time_s": ("time since the drum started", r"$t$", "s"),
    "dt_over_t_col": ("time step", r"$\Delta t/t_{col}$", ""),
    "cpu_s_per_sim_s": ("cost", "", "CPU s per simulated s"),
}

_SUFFIX_UNITS = (
    ("_kgpm3", "kg/m³"),
    ("_radps", "rad/s"),
    ("_mps2", "m/s²"),
    ("_mps", "m/s"),
    ("_npm", "N/m"),
    ("_deg", "°"),
    ("_mm", "mm"),
    ("_m", "m"),
    ("_s", "s"),
)


def _entry(key: str) -> tuple[str, str, str]:
    if key in LABELS:
        return LABELS[key]
    last = key.rsplit(".", 1)[-1]
    for suffix, unit in _SUFFIX_UNITS:
        if last.endswith(suffix):
            return last[: -len(suffix)].replace("_", " "), "", unit
    return last.replace("_", " "), "", ""


def axis_label(key: str) -> str:
    """An axis label for a dotted key: name, symbol and unit in brackets.

    Unknown keys are spelt from their last part, the unit read from its suffix, never raw.

    Examples
    --------
    >>> axis_label("contact.mu_p")
    'particle friction $\\\\mu_p$'
    >>> axis_label("drum.rpm")
    'drum speed $n$ (rpm)'
    >>> axis_label("run.settle_s")
    'settle (s)'
    """
    name, sym, unit = _entry(key)
    text = " ".join(s for s in (name, sym) if s)
    return f"{text} ({unit})" if unit else text


def value_label(key: str, value: Any) -> str:
    """A legend entry for one setting: ``symbol = value unit`` (the name when there is no symbol).

    Examples
    --------
    >>> value_label("contact.mu_p", 0.3)
    '$\\\\mu_p$ = 0.3'
    >>> value_label("lifters.enabled", True)
    'with lifters'
    """
    name, sym, unit = _entry(key)
    if isinstance(value, bool):
        return f"with {name}" if value else f"no {name}"
    v = f"{value:.4g}" if isinstance(value, float) else str(value)
    return f"{sym or name} = {v}" + (f" {unit}" if unit else "")


# ---- legends ---------------------------------------------------------------------------------------


def legend_below(axes, ncol: int = 2, *, offset: float = -0.16) -> None:
    """One legend for all of ``axes`` (a list: twins share it) below the first, where it cannot hide data."""
    handles, labels = [], []
    for ax in axes:
        h, lab = ax.get_legend_handles_labels()
        handles += h
        labels += lab
    if handles:
        axes[0].legend(
            handles,
            labels,
            loc="upper center",
            bbox_to_anchor=(0.5, offset),
            ncol=ncol,
            frameon=False,
            handlelength=2.2,
            columnspacing=1.2,
        )


def annotate_apart(ax, xs, ys, texts, *, fontsize: float = 7) -> list:
    """Label points with ``texts`` so that no two labels overlap: each label tries offsets right,
    above, below and left of its point, further out each round, and keeps the first free one.
    Call after the axes' scales and limits are final."""
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    placed, out = [], []
    offsets = [(3, 3), (3, -9), (-3, 3), (-3, -9)]
    for x, y, t in sorted(zip(xs, ys, texts), key=lambda p: (-p[1], p[0])):
        ann = None
        for k in range(8):
            for dx, dy in offsets:
                ox, oy = dx, dy + (9 * k if dy > 0 else -9 * k)
                ann = ax.annotate(
                    t,
                    (x, y),
                    xytext=(ox, oy),
                    textcoords="offset points",
                    fontsize=fontsize,
                    ha="left" if dx > 0 else "right",
                )
                box = ann.get_window_extent(renderer)
                if not any(box.overlaps(b) for b in placed):
                    break
                ann.remove()
                ann = None
            if ann is not None:
                break
        if ann is None:  # no free place: the first offset
            ann = ax.annotate(t, (x, y), xytext=offsets[0], textcoords="offset points", fontsize=fontsize)
        placed.append(ann.get_window_extent(renderer))
        out.append(ann)
    return out


def label_region(ax, lo: float, hi: float, y: float, text: str, *, fontsize: float = 7, pad_px: float = 4, **kw):
    """Label the shaded x-region ``lo <= x <= hi`` inside it, at height ``y`` (data units).

    The label is centred on the region's visible part and wrapped onto more lines, at word
    boundaries (a parenthesised group kept on one line), until it fits the region's width less
    ``pad_px`` each side; a label that cannot fit (one word wider than the region) is shifted to
    stay inside the axes. Call after the x limits are final.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    lo, hi : float
        The region's x range, data units (may extend past the axes: only the visible part counts).
    y : float
        The label's centre height, data units.
    text : str
        The label; its words are kept whole.
    fontsize : float
        Default 7.
    pad_px : float
        The margin kept to each edge of the region, in pixels.
    **kw
        Passed to :meth:`matplotlib.axes.Axes.text` (``color`` ...).

    Returns
    -------
    matplotlib.text.Text
    """
    import re
    import textwrap

    x0, x1 = sorted(ax.get_xlim())
    lo, hi = max(min(lo, hi), x0), min(max(lo, hi), x1)
    label = ax.text((lo + hi) / 2, y, text, ha="center", va="center", fontsize=fontsize, multialignment="center", **kw)
    renderer = ax.figure.canvas.get_renderer()
    to_px = ax.transData.transform
    room = abs(to_px((hi, y))[0] - to_px((lo, y))[0]) - 2 * pad_px
    nbsp = "\u00a0"  # textwrap never breaks there: a parenthesised group stays on one line
    kept = re.sub(r"\([^)]*\)", lambda m: m.group().replace(" ", nbsp), text)
    longest = max((len(w) for w in kept.split(" ")), default=1)
    for width in range(len(kept), longest - 1, -1):
        label.set_text(textwrap.fill(kept, width).replace(nbsp, " "))
        if label.get_window_extent(renderer).width <= room:
            break
    box = label.get_window_extent(renderer)
    axes_box = ax.get_window_extent(renderer)
    shift = max(axes_box.x0 + pad_px - box.x0, 0.0) + min(axes_box.x1 - pad_px - box.x1, 0.0)
    if shift:
        cx = to_px(((lo + hi) / 2, y))[0] + shift
        label.set_x(ax.transData.inverted().transform((cx, to_px((0, y))[1]))[0])
    return label


# ---- the paper's stated values ---------------------------------------------------------------------


@functools.cache
def _paper_values() -> dict[str, Any]:
    from .data import values_file

    claims = tomllib.loads(values_file().read_text()).get("claim", [])
    return {c["id"]: c.get("paper") for c in claims if "id" in c}


def paper_value(claim_id: str) -> Any:
    """The value Third et al. (2010) state for a claim of ``values.toml`` (e.g. ``"F4.V_m"`` -> 0.302).

    Examples
    --------
    >>> paper_value("F10.theta")
    27.4
    """
    return _paper_values()[claim_id]


# ---- the paper's lines -----------------------------------------------------------------------------


def rigid_rotation(ax, omega_radps: float, r_max_m: float, *, r_min_m: float = 0.0, label: str | None = None):
    """The rigid-rotation line ``v_t = -Ω r`` on axes in mm (TVP positive downslope)."""
    rr = np.linspace(r_min_m, r_max_m, 50)
    return ax.plot(
        rr * 1e3,
        -omega_radps * rr,
        **RIGID_STYLE,
        label=label or rf"rigid rotation $-\Omega r$, $\Omega$ = {omega_radps:.4g} rad/s",
    )[0]


def profile_errorbar(ax, r_m, y, err, *, colour: str = "black", marker: str = "o", filled: bool = False, **kw):
    """A profile (TVP or spin) against r in mm, points with their block-averaged errors."""
    style = dict(fmt=marker + "-", ms=3.2, lw=0.6, elinewidth=0.7, capsize=0, mew=0.8)
    style.update(kw)
    return ax.errorbar(
        np.asarray(r_m, float) * 1e3,
        np.asarray(y, float),
        yerr=np.nan_to_num(np.asarray(err, float)),
        color=colour,
        mfc=colour if filled else "none",
        **style,
    )


def nakagawa_curve(ax, r0_m: float, vm_mps: float, omega_hat_radps: float, r_max_m: float, **kw):
    """Eq. (1) of Nakagawa et al. (:func:`liggghts_drum.analysis.fits.nakagawa`) on axes in mm."""
    from .analysis.fits import nakagawa

    rr = np.linspace(0.0, r_max_m, 400)
    return ax.plot(rr * 1e3, nakagawa(rr, r0_m, vm_mps, omega_hat_radps), **kw)[0]


def paper_hline(ax, y: float, label: str, **kw):
    """A horizontal line at a value the paper states (dashed grey, labelled for the legend)."""
    style = dict(color=PAPER_COLOUR, lw=1.2, ls="--", zorder=2)
    style.update(kw)
    return ax.axhline(y, label=label, **style)


def is_paper_geometry(diameter_m: float | None, rpm: float | None) -> bool:
    """True for the paper's drum and speed (D = 100 mm, 10 rpm), where its stated values apply."""
    try:
        return math.isclose(float(diameter_m), paper_value("T2.D"), rel_tol=1e-6) and math.isclose(
            rpm_to_radps(abs(float(rpm))), paper_value("T2.Omega"), rel_tol=1e-6
        )
    except (TypeError, ValueError, KeyError):
        return False
