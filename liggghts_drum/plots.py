"""Figures in the style of Third et al. (2010), drawn from an analysis folder.

Draws an analysis's results (:func:`draw`: a :class:`liggghts_drum.analysis.AnalysisResults`, in
memory) or a written analysis folder (:func:`plot_all`: ``profile.csv``, ``summary.json``,
``timeseries.csv``, ``snapshot.npz`` and ``wall_arc.csv``, read through
:class:`liggghts_drum.analysis.io.AnalysisFolder`), and the run's ``run.json`` beside the analysis
folder when there is one (its time step, to give time in revolutions); never the dumps. Every figure is written
as PNG and SVG (:func:`liggghts_drum.figstyle.save`), in the one style of :mod:`liggghts_drum.figstyle`.

* ``fig3_tvp``: TVP (points, with block errors), rigid rotation ``-Ω r`` (solid) and the particle
  count (dashed, right axis) — the paper's Fig. 3; with the paper's drum, speed and fill
  (D = 100 mm, 10 rpm, f ≈ 42 %) also the paper's ``r_s ≈ 7.5 mm``.
* ``fig4_nakagawa``: TVP with eq. (1) fitted with Ω̂ = Ω and with Ω̂ free (Fig. 4); for the paper's
  base case also the paper's eq. (1), ``r0 = 29 mm``, ``V_m = 0.302 m/s``.
* ``fig8_spin``: spin profile with the line spin = Ω (Fig. 8).
* ``snapshot``: cross-section of the last frame coloured by speed, with A–B and the fitted free surface.
* ``wall_arc``: the wall layer along the arc against its position from the drum's bottom
  (``wall_arc.csv``): grains per bin and frame, the wall slip, the spin over Ω and, with wall
  forces, the mobilised and the signed friction and the sliding fraction; vertical lines at the
  measured ends of the wetted arc and at θ ∓ ε.
* ``timeseries``: θ(t) and ω_bed(t)/Ω against time in revolutions since the drum started (steps
  when no ``run.json`` gives the time step), with the start-up cut; for the paper's base case the
  paper's θ = 27.4° (Fig. 10).

Legends sit below the axes, where they cannot cover the data.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from . import figstyle as fs
from .analysis.io import PROFILE_CSV, TIMESERIES_CSV, WALL_ARC_CSV, AnalysisFolder
from .physics import rpm_to_radps
from .runfolder import RunFolder

__all__ = ["draw", "plot_all"]

#: The paper's base case is drawn against its stated values when the fill is within this of 42 %.
BASE_FILL_TOL = 0.05


def _omega(summary) -> float:
    return rpm_to_radps(abs(summary["inputs"]["rpm"]))


def paper_base_case(summary: dict) -> bool:
    """True when the run is the paper's base case: its drum and speed, and f within 5 % of 42 %."""
    inp = summary.get("inputs") or {}
    f = summary.get("fill_level")
    return (
        fs.is_paper_geometry(inp.get("drum_diameter_m"), inp.get("rpm"))
        and isinstance(f, (int, float))
        and abs(f - fs.paper_value("S2.fill")) <= BASE_FILL_TOL
    )


def _tvp_axes(ax, P, summary):
    fs.profile_errorbar(ax, P["r_m"], P["v_t_mps"], P["v_t_err_mps"], label="DEM (block-averaged errors)")
    ax.set_xlabel(fs.axis_label("r_mm"))
    ax.set_ylabel(fs.axis_label("v_t_mps"))
    ax.axhline(0, color="0.85", lw=0.6, zorder=0)
    if summary.get("r_s_m") is not None:
        ax.axvline(
            summary["r_s_m"] * 1e3, color="0.3", lw=0.9, ls=":", label=f"$r_s$ = {summary['r_s_m'] * 1e3:.1f} mm"
        )


def _paper_r_s(ax) -> None:
    rs = fs.paper_value("F3.r_s")
    ax.axvline(rs * 1e3, color=fs.PAPER_COLOUR, ls="--", lw=1.0, label=rf"paper: $r_s \approx$ {rs * 1e3:g} mm")


def draw(results, out_dir) -> list[str]:
    """Draw every figure an analysis's results allow into ``out_dir``; returns the file names written.

    ``results`` is a :class:`liggghts_drum.analysis.AnalysisResults`; its tables are drawn as their
    files read (:meth:`~liggghts_drum.analysis.AnalysisResults.columns`), so the figures are those
    :func:`plot_all` draws from the written folder. PNG and SVG each.
    """
    return _draw(
        Path(out_dir),
        results.summary_json(),
        results.columns(TIMESERIES_CSV),
        results.columns(PROFILE_CSV),
        results.snapshot,
        results.columns(WALL_ARC_CSV),
    )


def plot_all(out_dir) -> list[str]:
    """Draw every figure a written analysis folder's data allow (read through
    :class:`~liggghts_drum.analysis.io.AnalysisFolder`); returns the file names written (PNG and SVG)."""
    folder = AnalysisFolder(out_dir)
    summary = json.loads(folder.summary_file.read_text())  # missing or broken: an error, not a blank figure
    return _draw(
        folder.path,
        summary,
        folder.read_timeseries(),
        folder.read_profile(),
        folder.read_snapshot(),
        folder.read_wall_arc(),
    )


def _draw(out: Path, summary: dict, T, P, snapshot, arc) -> list[str]:
    written: list[str] = []
    if T is not None:
        written += _timeseries(out, T, summary)
    if P is None or not summary.get("averaged"):
        return written
    if len(P["r_m"]) == 0:
        return written
    om = _omega(summary)
    r = P["r_m"]
    r_max = float(np.nanmax(r))
    base = paper_base_case(summary)

    # Fig. 3
    fig, ax = fs.subplots(figsize=(5, 3.6))
    _tvp_axes(ax, P, summary)
    fs.rigid_rotation(ax, om, r_max, r_min_m=min(0.0, float(np.nanmin(r))))
    if base:
        _paper_r_s(ax)
    ax2 = ax.twinx()
    ax2.plot(r * 1e3, P["count"], "--", color="0.55", lw=0.8, label="number of particles (right axis)")
    ax2.set_ylabel(fs.axis_label("count"), color="0.4")
    ax2.tick_params(axis="y", colors="0.4", direction="in")
    ax2.set_ylim(bottom=0)
    ax.set_zorder(ax2.get_zorder() + 1)
    ax.patch.set_visible(False)
    fs.legend_below([ax, ax2])
    ax.set_title(f"TVP, θ = {summary['angle_of_repose_deg']:.1f}°")
    written += _names(fs.save(fig, out / "fig3_tvp.png"))

    # Fig. 4
    fig, ax = fs.subplots(figsize=(5, 3.6))
    _tvp_axes(ax, P, summary)
    if base:
        fs.nakagawa_curve(
            ax,
            fs.paper_value("F4.r0"),
            fs.paper_value("F4.V_m"),
            fs.paper_value("T2.Omega"),
            r_max,
            color=fs.PAPER_COLOUR,
            lw=1.6,
            label=rf"paper: eq. (1), $r_0$ = {fs.paper_value('F4.r0') * 1e3:g} mm, "
            rf"$V_m$ = {fs.paper_value('F4.V_m'):g} m/s",
        )
    styles = {
        "omega_fixed": ("-", "tab:orange", r"eq. (1), $\hat\Omega=\Omega$"),
        "omega_free": ("-.", "tab:blue", r"eq. (1), $\hat\Omega$ free"),
    }
    for key, (ls, colour, lab) in styles.items():
        f = summary["nakagawa"].get(key, {})
        if f.get("ok"):
            fs.nakagawa_curve(
                ax,
                f["r0_m"],
                f["vm_mps"],
                f["omega_hat_radps"],
                r_max,
                ls=ls,
                color=colour,
                lw=1.1,
                label=f"{lab}: $r_0$ = {f['r0_m'] * 1e3:.1f} mm, $V_m$ = {f['vm_mps']:.3f} m/s",
            )
    fs.legend_below([ax], ncol=1)
    ax.set_title("eq. (1) of Nakagawa et al. on the TVP")
    written += _names(fs.save(fig, out / "fig4_nakagawa.png"))

    # Fig. 8
    if np.isfinite(P["spin_radps"]).any():
        fig, ax = fs.subplots(figsize=(5, 3.6))
        fs.profile_errorbar(
            ax, r, P["spin_radps"], P["spin_err_radps"], marker="s", label="DEM (block-averaged errors)"
        )
        ax.axhline(om, **fs.RIGID_STYLE, label=rf"$\Omega$ = {om:.4g} rad/s")
        ax.axhline(0, color="0.85", lw=0.6, zorder=0)
        ax.set_xlabel(fs.axis_label("r_mm"))
        ax.set_ylabel(fs.axis_label("spin_radps"))
        fs.legend_below([ax])
        ax.set_title("spin profile")
        written += _names(fs.save(fig, out / "fig8_spin.png"))

    if snapshot is not None:
        written += _snapshot(out, snapshot, _clock(out, summary))
    if arc is not None and summary.get("wall_arc"):
        written += _wall_arc(out, arc, summary)
    return written


def _names(paths) -> list[str]:
    return [p.name for p in paths]


class _Clock:
    """Steps to revolutions since the drum started, from the run's time step (``run.json``)."""

    def __init__(self, dt_s: float | None, start_step: int, omega_radps: float):
        self.dt_s, self.start, self.omega = dt_s, start_step, omega_radps

    @property
    def known(self) -> bool:
        return self.dt_s is not None and self.omega > 0

    def __call__(self, step):
        step = np.asarray(step, float)
        if not self.known:
            return step
        return (step - self.start) * self.dt_s * self.omega / (2 * math.pi)

    @property
    def label(self) -> str:
        return fs.axis_label("time_rev") if self.known else "timestep (no run.json: time step unknown)"


def _clock(out: Path, summary: dict) -> _Clock:
    om = _omega(summary)
    try:
        derived = json.loads(RunFolder(out.parent).record_file.read_text()).get("derived") or {}
        return _Clock(float(derived["dt_s"]), int(derived.get("settle_steps", 0)), om)
    except (OSError, ValueError, KeyError, TypeError):
        return _Clock(None, 0, om)


def _snapshot(out: Path, S, clock: _Clock) -> list[str]:
    R = float(S["radius_m"])
    th = math.radians(float(S["theta_deg"]))
    t = np.array([-math.cos(th), -math.sin(th)])
    n = np.array([math.sin(th), -math.cos(th)])
    fig, ax = fs.subplots(figsize=(4.6, 4.6))
    order = np.argsort(S["speed"])
    sc = ax.scatter(
        S["x"][order] * 1e3,
        S["y"][order] * 1e3,
        c=S["speed"][order],
        s=4,
        cmap="viridis",
        linewidths=0,
        rasterized=True,
    )
    fig.colorbar(sc, ax=ax, label="particle speed $|v|$ (m/s)", shrink=0.8)
    phi = np.linspace(0, 2 * np.pi, 300)
    ax.plot(R * np.cos(phi) * 1e3, R * np.sin(phi) * 1e3, "k-", lw=0.8, label="drum wall")
    ab = np.outer([-R, R], n)
    ax.plot(ab[:, 0] * 1e3, ab[:, 1] * 1e3, "r-", lw=1, label="A–B")
    rs = float(S["r_s_m"])
    if math.isfinite(rs) and abs(rs) < R:
        h = math.sqrt(R * R - rs * rs)
        chord = rs * n + np.outer([-h, h], t)
        ax.plot(chord[:, 0] * 1e3, chord[:, 1] * 1e3, "--", color="tab:orange", lw=1.4, label="free surface ($r_s$, θ)")
    ax.set_aspect("equal")
    ax.set_xlabel("$x'$ (mm)" + (" (mirrored: rpm < 0)" if bool(S["mirrored"]) else ""))
    ax.set_ylabel("$y$ (mm, up)")
    when = f"t = {float(clock(int(S['step']))):.2f} rev" if clock.known else f"step {int(S['step'])}"
    ax.set_title(f"last frame, {when}, θ = {math.degrees(th):.1f}°")
    fs.legend_below([ax], ncol=3, offset=-0.13)
    return _names(fs.save(fig, out / "snapshot.png"))


def _timeseries(out: Path, T, summary) -> list[str]:
    om = _omega(summary)
    clock = _clock(out, summary)
    x = clock(T["step"])
    fig, (a1, a2) = fs.subplots(2, 1, figsize=(5, 4.2), sharex=True)
    a1.plot(x, T["theta_deg"], "k.-", ms=3, lw=0.6, label="θ per frame")
    a1.set_ylabel(fs.axis_label("angle_of_repose_deg"))
    a2.plot(x, T["omega_bed_radps"] / om, "k.-", ms=3, lw=0.6)
    a2.set_ylabel(r"bed rotation $\omega_{bed}/\Omega$")
    a2.set_xlabel(clock.label)
    if paper_base_case(summary):
        theta = fs.paper_value("F10.theta")
        fs.paper_hline(a1, theta, f"paper (Fig. 10): θ = {theta:g}°")
    th, th_err = summary.get("angle_of_repose_deg"), summary.get("angle_of_repose_err_deg")
    if summary.get("averaged") and th is not None:
        a1.axhline(th, color="tab:blue", lw=0.9, label=f"mean over the steady frames: {th:.2f} ± {th_err or 0:.2f}°")
        if th_err:
            a1.axhspan(th - th_err, th + th_err, color="tab:blue", alpha=0.15, lw=0)
    cut = summary.get("steady_from_step")
    if cut is not None:
        for a in (a1, a2):
            a.axvline(float(clock(cut)), color="r", lw=0.8, label="start of the steady state" if a is a1 else None)
    when = (f"{float(clock(cut)):.2f} rev" if clock.known else f"step {cut}") if cut is not None else None
    a1.set_title("steady from " + when if when else "not steady")
    fs.legend_below([a2, a1], ncol=2, offset=-0.3)
    return _names(fs.save(fig, out / "timeseries.png"))


#: Bins with fewer wall-layer grains per frame than this fraction of the peak are not drawn (noise).
ARC_MIN_FRACTION = 0.05


def _arc_errorbar(ax, phi, y, err, key: str, colour: str, marker: str, **kw):
    return ax.errorbar(
        phi,
        y,
        yerr=np.nan_to_num(err),
        fmt=marker + "-",
        color=colour,
        mfc="none",
        ms=3.2,
        lw=0.7,
        elinewidth=0.7,
        mew=0.8,
        label=fs.axis_label(key),
        **kw,
    )


def _wall_arc(out: Path, A, summary) -> list[str]:
    """The wall layer along the arc (``wall_arc.csv``), with the arc's ends measured and θ ∓ ε."""
    W = summary["wall_arc"]
    n = A["contacts_per_frame"]
    if not np.isfinite(n).any() or np.nanmax(n) <= 0:
        return []
    show = np.nan_to_num(n) >= ARC_MIN_FRACTION * np.nanmax(n)
    phi = np.where(show, A["phi_deg"], np.nan)
    forces = bool(W.get("has_forces")) and np.isfinite(A["mobilised_friction"][show]).any()
    rows = 4 if forces else 3
    fig, axes = fs.subplots(rows, 1, figsize=(5, 1.7 * rows + 0.6), sharex=True)
    a_n, a_s, a_w = axes[:3]
    _arc_errorbar(a_n, phi, n, A["contacts_per_frame_err"], "wall_arc.contacts_per_frame", "black", "o")
    if np.isfinite(A["pressed_per_frame"][show]).any():
        p_err = A["pressed_per_frame_err"]
        _arc_errorbar(a_n, phi, A["pressed_per_frame"], p_err, "wall_arc.pressed_per_frame", "tab:blue", "s")
    a_n.set_ylabel("grains per bin\nand frame")
    a_n.set_ylim(bottom=0)
    _arc_errorbar(a_s, phi, A["slip"], A["slip_err"], "wall_arc.slip", "black", "o")
    a_s.axhline(W.get("slip_threshold", 0.1), color="0.6", lw=0.7, ls=":", label="slip threshold (regime rule)")
    a_s.axhline(0, color="0.85", lw=0.6, zorder=0)
    a_s.set_ylabel(fs.axis_label("wall_arc.slip"))
    _arc_errorbar(a_w, phi, A["spin_over_omega"], A["spin_over_omega_err"], "wall_arc.spin_over_omega", "black", "o")
    a_w.axhline(1.0, **fs.RIGID_STYLE, label=r"rigid rotation, $\omega_z = \Omega$")
    a_w.set_ylabel(fs.axis_label("wall_arc.spin_over_omega"))
    if forces:
        a_f = axes[3]
        mu = W.get("mu_wall")
        _arc_errorbar(
            a_f, phi, A["mobilised_friction"], A["mobilised_friction_err"], "wall_arc.mobilised_friction", "black", "o"
        )
        _arc_errorbar(
            a_f, phi, A["sliding_fraction"], A["sliding_fraction_err"], "wall_arc.sliding_fraction", "tab:orange", "^"
        )
        if mu:
            _arc_errorbar(
                a_f,
                phi,
                A["f_t_over_f_n"] / mu,
                A["f_t_over_f_n_err"] / mu,
                "wall_arc.f_t_over_mu_f_n",
                "tab:blue",
                "s",
            )
        a_f.axhline(0, color="0.85", lw=0.6, zorder=0)
        a_f.set_ylabel(fs.axis_label("wall_arc.friction"))
    lo, hi = W.get("arc_lower_deg"), W.get("arc_upper_deg")
    pred = (W.get("theta_minus_eps_deg"), W.get("theta_plus_eps_deg"))
    for k, ax in enumerate(axes):
        first = k == 0
        for end in (lo, hi):
            if end is not None:
                ax.axvline(end, color="tab:red", lw=0.9, label="measured ends of the wetted arc" if first else None)
                first = False
        first = k == 0
        for end in pred:
            if end is not None:
                ax.axvline(end, color="0.4", lw=0.9, ls="--", label=r"$\theta \mp \varepsilon$" if first else None)
                first = False
    axes[-1].set_xlabel(fs.axis_label("wall_arc.phi_deg"))
    shown = A["phi_deg"][show]
    axes[-1].set_xlim(float(shown.min()) - 10.0, float(shown.max()) + 10.0)
    th, eps = summary.get("angle_of_repose_deg"), summary.get("segment_half_angle_deg")
    title = "the wall layer along the arc"
    if th is not None and eps is not None:
        title += rf", $\varphi_u = \theta + \varepsilon$ = {th + eps:.1f}°"
    if hi is not None:
        title += f", measured {hi:.1f}°"
    a_n.set_title(title)
    fs.legend_below([axes[-1], *axes[:-1]], ncol=2, offset=-0.45)
    return _names(fs.save(fig, out / "wall_arc.png"))
