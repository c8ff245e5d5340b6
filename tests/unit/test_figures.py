"""Figures: PNG and SVG side by side, labelled axes with units, error bars, legends off the data and
the paper's stated values drawn at the right place (liggghts_drum/figstyle.py and its callers).

Each test captures the matplotlib figures as they are saved (``figstyle.save`` wrapped), so the
content is checked on the figure itself: line positions, error-bar containers, legend boxes.
"""

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest

from liggghts_drum import figstyle as fs
from liggghts_drum.analysis.fits import nakagawa

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
OMEGA = math.pi / 3


@pytest.fixture
def saved(monkeypatch):
    """Every figure saved through figstyle.save, as {file stem: figure}, checked before it is closed."""
    figs = {}
    real = fs.save

    def capture(fig, path, **kw):
        fig.canvas.draw()
        figs[Path(path).stem] = _Snapshot(fig)
        return real(fig, path, **kw)

    monkeypatch.setattr(fs, "save", capture)
    return figs


class _Snapshot:
    """What a test needs of a figure after it is closed: axes, legends and their boxes."""

    def __init__(self, fig):
        r = fig.canvas.get_renderer()
        self.axes = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
        self.legends = [lg for ax in fig.axes if (lg := ax.get_legend()) is not None] + list(fig.legends)
        self.legend_boxes = [lg.get_window_extent(r) for lg in self.legends]
        self.axes_boxes = [ax.get_window_extent(r) for ax in fig.axes]

    def lines(self, label_part: str):
        return [ln for ax in self.axes for ln in ax.get_lines() if label_part in str(ln.get_label())]

    def errorbars(self):
        return [c for ax in self.axes for c in ax.containers if type(c).__name__ == "ErrorbarContainer"]


def _svg_text(path) -> str:
    """An SVG's text: its <text> elements and, for mathtext drawn as glyphs, the comment naming it."""
    root = ET.parse(path).getroot()  # parses: a well-formed SVG
    assert root.tag.endswith("svg")
    return Path(path).read_text()


def _assert_pair(folder, stem):
    png, svg = folder / f"{stem}.png", folder / f"{stem}.svg"
    assert png.read_bytes()[:8] == PNG_MAGIC and png.stat().st_size > 5000
    return _svg_text(svg)


def _legends_off_the_data(snap):
    for lb in snap.legend_boxes:
        for ab in snap.axes_boxes:
            assert not lb.overlaps(ab), (lb, ab)


# ---- the style module --------------------------------------------------------------------------


def test_save_writes_png_and_svg_with_text_kept(tmp_path):
    fig, ax = fs.subplots()
    ax.plot([0, 1], [0, 1], label="a line")
    ax.set_xlabel(fs.axis_label("contact.mu_p"))
    fs.legend_below([ax])
    paths = fs.save(fig, tmp_path / "sub" / "x.png")
    assert [p.suffix for p in paths] == [".png", ".svg"]
    text = _assert_pair(tmp_path / "sub", "x")
    assert "particle friction" in text and "a line" in text
    assert "<dc:date>" not in (tmp_path / "sub" / "x.svg").read_text()  # no date: stable diffs


def test_a_region_label_is_wrapped_and_kept_inside_its_region():
    fig, ax = fs.subplots(figsize=(6, 4))
    ax.set_xlim(0, 1.05)
    text = "paper: significant spin (< 0.3)"
    label = fs.label_region(ax, 0, 0.3, 1.0, text, pad_px=4)
    wide = fs.label_region(ax, 0.4, 2.0, 1.0, "a label that fits on one line")  # region past the axes
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    box, left, right = label.get_window_extent(r), *(ax.transData.transform((x, 0))[0] for x in (0, 0.3))
    assert left + 4 - 0.5 <= box.x0 and box.x1 <= right - 4 + 0.5  # inside the region, margins kept
    assert label.get_text() == "paper: significant spin\n(< 0.3)"  # the parenthesis stays whole
    assert math.isclose(label.get_position()[0], 0.15)  # centred
    assert "\n" not in wide.get_text() and math.isclose(wide.get_position()[0], (0.4 + 1.05) / 2)
    # one word wider than the region: shifted to stay inside the axes
    tight = fs.label_region(ax, 0, 0.01, 0.5, "unbreakablewordthatiswide")
    fig.canvas.draw()
    assert tight.get_window_extent(r).x0 >= ax.get_window_extent(r).x0 + 4 - 0.5
    plt.close(fig)


@pytest.mark.parametrize(
    "key, want",
    [
        ("contact.mu_p", "particle friction $\\mu_p$"),
        ("geometry.fill_level", "fill level $f$"),
        ("particles.fill_level", "fill level $f$"),
        ("drum.rpm", "drum speed $n$ (rpm)"),
        ("particles.count", "number of particles $N$"),
        ("particles.db_ratio", "clump sphere ratio $d_b/d_p$"),
        ("angle_of_repose_deg", "dynamic angle of repose $\\theta$ (°)"),
        ("run.settle_s", "settle (s)"),  # not in the map: spelt from the key, unit from its suffix
        ("contact.new_thing_npm", "new thing (N/m)"),
    ],
)
def test_axis_labels_carry_names_symbols_and_units(key, want):
    assert fs.axis_label(key) == want
    assert "." not in fs.axis_label(key).split("(")[0]  # never a raw dotted key


def test_every_swept_key_of_the_shipped_sweeps_has_a_label():
    import tomllib

    from liggghts_drum import data

    keys = set()
    for f in (data.demo_sweep(), data.paper_sweep()):
        sw = tomllib.loads(f.read_text())["sweep"]
        for part in [sw, *sw.get("series", [])]:
            for block in ("product", "zip", "set"):
                keys |= {k for k in part.get(block, {}) if k != "name"}
    assert {"contact.mu_p", "particles.count"} <= keys
    missing = sorted(k for k in keys if k not in fs.LABELS and not k.startswith("run."))
    assert not missing, missing


def test_paper_values_come_from_values_toml():
    assert fs.paper_value("F4.r0") == 0.029 and fs.paper_value("F4.V_m") == 0.302
    assert fs.paper_value("F9.rolling_0.97") == 0.97 and fs.paper_value("F10.theta") == 27.4
    assert fs.is_paper_geometry(0.1, 10.0) and fs.is_paper_geometry(0.1, -10.0)
    assert not fs.is_paper_geometry(0.06, 10.0) and not fs.is_paper_geometry(None, 10.0)


# ---- per-run figures ---------------------------------------------------------------------------


def _analysis_folder(tmp, *, diameter_m=0.1, fill=0.41, run_json=True):
    """A synthetic analysis of the paper's base case: eq. (1)-like TVP, spin, θ(t)."""
    a = tmp / "run" / "analysis"
    a.mkdir(parents=True)
    r = np.arange(0.004, 0.049, 0.0005)
    v = nakagawa(r, 0.03, 0.25, OMEGA)
    spin = OMEGA + 5 * np.exp(-r / 0.01)
    rows = ["r_m,v_t_mps,v_t_err_mps,count,spin_radps,spin_err_radps"]
    rows += [f"{a_},{b},0.002,{5000 + 10 * i},{c},0.1" for i, (a_, b, c) in enumerate(zip(r, v, spin))]
    (a / "profile.csv").write_text("\n".join(rows) + "\n")
    steps = np.arange(0, 60000, 1000)
    ts = ["step,theta_deg,omega_bed_radps,n_particles"]
    ts += [f"{s},{28 + math.sin(s / 5e3)},{OMEGA * 0.9},19380" for s in steps]
    (a / "timeseries.csv").write_text("\n".join(ts) + "\n")
    fit = {"ok": True, "r0_m": 0.031, "vm_mps": 0.25, "omega_hat_radps": OMEGA}
    summary = {
        "inputs": {"rpm": 10.0, "drum_diameter_m": diameter_m},
        "averaged": True,
        "angle_of_repose_deg": 28.7,
        "angle_of_repose_err_deg": 0.05,
        "r_s_m": 0.0069,
        "fill_level": fill,
        "steady_from_step": 20000,
        "nakagawa": {"omega_fixed": fit, "omega_free": dict(fit, omega_hat_radps=1.1)},
    }
    (a / "summary.json").write_text(json.dumps(summary))
    if run_json:
        (a.parent / "run.json").write_text(json.dumps({"derived": {"dt_s": 1e-4, "settle_steps": 10000}}))
    return a


def test_run_figures_of_the_paper_base_case(tmp_path, saved):
    from liggghts_drum.plots import plot_all

    a = _analysis_folder(tmp_path)
    names = plot_all(a)
    stems = ("timeseries", "fig3_tvp", "fig4_nakagawa", "fig8_spin")
    assert names == [f"{s}.{ext}" for s in stems for ext in ("png", "svg")]
    texts = {s: _assert_pair(a, s) for s in stems}
    for s in stems:
        _legends_off_the_data(saved[s])
        assert saved[s].errorbars() or s == "timeseries", s
    # Fig. 3: -Ωr, the paper's r_s ≈ 7.5 mm (a vertical line at x = 7.5 mm), error bars on every point
    f3 = saved["fig3_tvp"]
    (rigid,) = f3.lines("rigid rotation")
    x, y = rigid.get_data()
    assert np.allclose(y, -OMEGA * np.asarray(x) / 1e3)
    (rs,) = f3.lines("paper: $r_s")
    assert np.allclose(rs.get_xdata(), 7.5)
    bars = f3.errorbars()[0]
    assert len(bars.lines[2][0].get_segments()) == 90  # one bar per slice
    assert "(mm)" in f3.axes[0].get_xlabel() and "(m/s)" in f3.axes[0].get_ylabel()
    # Fig. 4: the paper's eq. (1) with r0 = 29 mm, V_m = 0.302 m/s at the right y
    (paper,) = saved["fig4_nakagawa"].lines("paper: eq. (1)")
    x, y = (np.asarray(d) for d in paper.get_data())
    assert np.interp(15.0, x, y) == pytest.approx(float(nakagawa(0.015, 0.029, 0.302, OMEGA)), rel=1e-3)
    assert "0.302" in texts["fig4_nakagawa"] and "29" in texts["fig4_nakagawa"]
    # time series: revolutions since the drum started, the paper's θ = 27.4° (Fig. 10)
    tsx = saved["timeseries"].axes[1].get_xlabel()
    assert "revolutions" in tsx and "step" not in tsx
    (theta,) = saved["timeseries"].lines("paper (Fig. 10)")
    assert np.allclose(theta.get_ydata(), 27.4)
    (cut,) = saved["timeseries"].lines("start of the steady state")
    assert np.allclose(cut.get_xdata(), (20000 - 10000) * 1e-4 * OMEGA / (2 * math.pi))


def test_run_figures_elsewhere_draw_no_paper_values_and_say_steps_without_run_json(tmp_path, saved):
    from liggghts_drum.plots import plot_all

    a = _analysis_folder(tmp_path, diameter_m=0.06, run_json=False)
    plot_all(a)
    assert not saved["fig3_tvp"].lines("paper") and not saved["fig4_nakagawa"].lines("paper")
    assert not saved["timeseries"].lines("paper")
    assert "time step unknown" in saved["timeseries"].axes[1].get_xlabel()


# ---- sweep charts ------------------------------------------------------------------------------


def test_sweep_charts_label_keys_draw_error_bars_and_the_paper_line(tmp_path, saved):
    from liggghts_drum.sweep.results import write_figures
    from liggghts_drum.sweep.workspace import Workspace

    ws = Workspace(tmp_path / "ws")
    points = []
    for i, (mu, lifters) in enumerate([(0.3, False), (0.7, False), (0.3, True), (0.7, True)]):
        a = _analysis_folder(tmp_path / f"p{i}")
        d = ws.point_dir(f"d{i}")
        d.mkdir(parents=True)
        a.rename(d / "analysis")
        s = json.loads((d / "analysis" / "summary.json").read_text())
        s["wall"] = {
            "velocity_ratio": 0.5 + mu / 2,
            "velocity_ratio_err": 0.01,
            "spin_ratio": 0.2,
            "spin_ratio_err": 0.01,
        }
        (d / "analysis" / "summary.json").write_text(json.dumps(s))
        params = {"contact.mu_p": mu, "lifters.enabled": lifters}
        points.append({"digest": f"d{i}", "name": f"p{i}", "params": params, "series": ["t"]})
    index = {"series": [{"name": "t", "swept": ["contact.mu_p", "lifters.enabled"]}], "points": points}
    files = write_figures(ws, index)
    assert sorted(f.name for f in files) == ["t_tvp.png", "t_tvp.svg", "t_wall.png", "t_wall.svg"]
    wall, tvp = saved["t_wall"], saved["t_tvp"]
    assert wall.axes[0].get_xlabel() == "particle friction $\\mu_p$"
    assert "contact.mu_p" not in _svg_text(ws.root / "figures" / "t_wall.svg")
    labels = [t.get_text() for lg in wall.legends for t in lg.get_texts()]
    assert "no lifters" in labels and "with lifters" in labels
    (r97,) = wall.lines("paper (Fig. 9)")
    assert np.allclose(r97.get_ydata(), 0.97)
    assert len(wall.errorbars()) == 4 and len(tvp.errorbars()) == 4  # TVP overlay with its errors
    assert tvp.axes[0].get_xlabel().endswith("(mm)") and tvp.axes[0].get_ylabel().endswith("(m/s)")
    for snap in (wall, tvp):
        _legends_off_the_data(snap)


# ---- stability chart ---------------------------------------------------------------------------


def test_stability_chart_in_noise_floor_units_from_the_shipped_records(tmp_path, saved):
    from liggghts_drum.crosscheck.stability import chart_from_json, curves_from_records

    src = Path(__file__).resolve().parents[2] / "docs" / "crosscheck" / "full" / "crosscheck.json"
    c1, c2, floor = curves_from_records(json.loads(src.read_text())["records"])
    assert floor == pytest.approx(0.087, abs=1e-3)
    assert set(c2) == {"LIGGGHTS", "numpy Verlet", "numpy AB3"} and (0.22, "LIGGGHTS") in c1
    files = chart_from_json(src, tmp_path)
    assert [f.name for f in files] == ["stability.png", "stability.svg"]
    _assert_pair(tmp_path, "stability")
    snap = saved["stability"]
    _legends_off_the_data(snap)
    right = snap.axes[1]
    assert right.get_yscale() == "log" and "noise floor" in right.get_ylabel()
    (nf,) = snap.lines("noise floor =")
    assert np.allclose(nf.get_ydata(), 1.0)
    (lig,) = [ln for ln in right.get_lines() if ln.get_label() == "LIGGGHTS"]
    xs, ys = lig.get_data()
    assert ys[list(xs).index(0.2)] == pytest.approx(0.3085 / floor, rel=1e-3)  # the effect, above 1
    ticks = [t.get_text() for t in right.get_xticklabels()]
    assert "1/30" in ticks and "1/10" in ticks
