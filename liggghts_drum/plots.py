"""Figures in the style of Third et al. (2010), drawn from an analysis folder.

Reads only ``profile.csv``, ``summary.json``, ``timeseries.csv`` and ``snapshot.npz``
(written by :func:`liggghts_drum.analysis.analyze`); never the dumps.

* ``fig3_tvp.png``: TVP (points, with block errors), rigid rotation ``-Ω r`` (solid) and
  the particle count (dashed, right axis) — the paper's Fig. 3.
* ``fig4_nakagawa.png``: TVP with eq. (1) fitted with Ω̂ = Ω and with Ω̂ free (Fig. 4).
* ``fig8_spin.png``: spin profile with the line spin = Ω (Fig. 8).
* ``snapshot.png``: cross-section of the last frame coloured by speed, with A–B and the
  fitted free surface.
* ``timeseries.png``: θ(t) and ω_bed(t)/Ω with the start-up cut.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["plot_all", "read_profile"]


def read_profile(path) -> dict[str, np.ndarray]:
    """``profile.csv`` as arrays (empty cells → NaN)."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    head, body = rows[0], rows[1:]
    cols = {h: np.array([float(r[i]) if r[i] != "" else np.nan for r in body]) for i, h in enumerate(head)}
    return cols


def _nakagawa(r, r0, vm, om):
    r = np.asarray(r, float)
    return np.where(r < r0, vm * (1 - r / r0) ** 2, 0.0) - om * r


def _omega(summary) -> float:
    return abs(summary["inputs"]["rpm"]) * 2 * math.pi / 60


def _tvp_axes(ax, P, summary):
    ax.errorbar(
        P["r_m"] * 1e3,
        P["v_t_mps"],
        yerr=np.nan_to_num(P["v_t_err_mps"]),
        fmt="o",
        ms=3,
        mfc="none",
        color="k",
        elinewidth=0.6,
        capsize=0,
        label="DEM",
    )
    ax.set_xlabel("r (mm)")
    ax.set_ylabel("tangential velocity (m/s)")
    if summary.get("r_s_m") is not None:
        ax.axvline(summary["r_s_m"] * 1e3, color="0.6", lw=0.8, ls=":", label="$r_s$")


def plot_all(out_dir) -> list[str]:
    """Draw every figure the folder's data allow; returns the file names written."""
    out = Path(out_dir)
    summary = json.loads((out / "summary.json").read_text())
    written: list[str] = []
    ts = out / "timeseries.csv"
    if ts.exists():
        written.append(_timeseries(out, read_profile(ts), summary))
    if not (out / "profile.csv").exists() or not summary.get("averaged"):
        return written
    P = read_profile(out / "profile.csv")
    if len(P["r_m"]) == 0:
        return written
    om = _omega(summary)
    r = P["r_m"]
    rr = np.linspace(min(0.0, np.nanmin(r)), np.nanmax(r), 200)

    # Fig. 3
    fig, ax = plt.subplots(figsize=(5, 3.6))
    _tvp_axes(ax, P, summary)
    ax.plot(rr * 1e3, -om * rr, "k-", lw=1, label=r"rigid rotation $-\Omega r$")
    ax2 = ax.twinx()
    (cl,) = ax2.plot(r * 1e3, P["count"], "k--", lw=0.8, label="particle count (right)")
    ax2.set_ylabel("number of particles")
    ax2.set_ylim(bottom=0)
    h, lab = ax.get_legend_handles_labels()
    ax.legend(h + [cl], lab + [cl.get_label()], loc="lower left", fontsize=7, frameon=False)
    ax.set_title(f"TVP, θ = {summary['angle_of_repose_deg']:.1f}°", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "fig3_tvp.png", dpi=150)
    plt.close(fig)
    written.append("fig3_tvp.png")

    # Fig. 4
    fig, ax = plt.subplots(figsize=(5, 3.6))
    _tvp_axes(ax, P, summary)
    styles = {
        "omega_fixed": ("k-", r"eq. (1), $\hat\Omega=\Omega$"),
        "omega_free": ("k-.", r"eq. (1), $\hat\Omega$ free"),
    }
    for key, (st, lab) in styles.items():
        f = summary["nakagawa"].get(key, {})
        if f.get("ok"):
            ax.plot(
                rr * 1e3,
                _nakagawa(rr, f["r0_m"], f["vm_mps"], f["omega_hat_radps"]),
                st,
                lw=1,
                label=f"{lab}: $r_0$={f['r0_m'] * 1e3:.1f} mm, $V_m$={f['vm_mps']:.3f} m/s",
            )
    ax.legend(loc="upper right", fontsize=6.5, frameon=False)
    fig.tight_layout()
    fig.savefig(out / "fig4_nakagawa.png", dpi=150)
    plt.close(fig)
    written.append("fig4_nakagawa.png")

    # Fig. 8
    if np.isfinite(P["spin_radps"]).any():
        fig, ax = plt.subplots(figsize=(5, 3.6))
        ax.errorbar(
            r * 1e3,
            P["spin_radps"],
            yerr=np.nan_to_num(P["spin_err_radps"]),
            fmt="s",
            ms=3,
            mfc="none",
            color="k",
            elinewidth=0.6,
        )
        ax.axhline(om, color="k", lw=1, label=rf"$\Omega$ = {om:.3g} rad/s")
        ax.set_xlabel("r (mm)")
        ax.set_ylabel("spin (rad/s)")
        ax.legend(fontsize=7, frameon=False)
        fig.tight_layout()
        fig.savefig(out / "fig8_spin.png", dpi=150)
        plt.close(fig)
        written.append("fig8_spin.png")

    snap = out / "snapshot.npz"
    if snap.exists():
        written.append(_snapshot(out, np.load(snap)))
    return written


def _snapshot(out: Path, S) -> str:
    R = float(S["radius_m"])
    th = math.radians(float(S["theta_deg"]))
    t = np.array([-math.cos(th), -math.sin(th)])
    n = np.array([math.sin(th), -math.cos(th)])
    fig, ax = plt.subplots(figsize=(4.6, 4.2))
    order = np.argsort(S["speed"])
    sc = ax.scatter(S["x"][order] * 1e3, S["y"][order] * 1e3, c=S["speed"][order], s=4, cmap="viridis", linewidths=0)
    fig.colorbar(sc, ax=ax, label="speed (m/s)")
    phi = np.linspace(0, 2 * np.pi, 300)
    ax.plot(R * np.cos(phi) * 1e3, R * np.sin(phi) * 1e3, "k-", lw=0.8)
    ab = np.outer([-R, R], n)
    ax.plot(ab[:, 0] * 1e3, ab[:, 1] * 1e3, "r-", lw=1, label="A–B")
    rs = float(S["r_s_m"])
    if math.isfinite(rs) and abs(rs) < R:
        h = math.sqrt(R * R - rs * rs)
        chord = rs * n + np.outer([-h, h], t)
        ax.plot(chord[:, 0] * 1e3, chord[:, 1] * 1e3, "--", color="tab:orange", lw=1.4, label="free surface ($r_s$, θ)")
    ax.set_aspect("equal")
    ax.set_xlabel("x' (mm)" + (" (mirrored: rpm < 0)" if bool(S["mirrored"]) else ""))
    ax.set_ylabel("y (mm, up)")
    ax.set_title(f"step {int(S['step'])}, θ = {math.degrees(th):.1f}°", fontsize=9)
    ax.legend(loc="upper left", fontsize=7, frameon=False)
    fig.tight_layout()
    fig.savefig(out / "snapshot.png", dpi=150)
    plt.close(fig)
    return "snapshot.png"


def _timeseries(out: Path, T, summary) -> str:
    om = _omega(summary)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(5, 4), sharex=True)
    a1.plot(T["step"], T["theta_deg"], "k.-", ms=3, lw=0.6)
    a1.set_ylabel("θ (deg)")
    a2.plot(T["step"], T["omega_bed_radps"] / om, "k.-", ms=3, lw=0.6)
    a2.set_ylabel(r"$\omega_{bed}/\Omega$")
    a2.set_xlabel("step")
    cut = summary.get("steady_from_step")
    for a in (a1, a2):
        if cut is not None:
            a.axvline(cut, color="r", lw=0.8)
    a1.set_title("steady from step " + (str(cut) if cut is not None else "— (not steady)"), fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "timeseries.png", dpi=150)
    plt.close(fig)
    return "timeseries.png"
