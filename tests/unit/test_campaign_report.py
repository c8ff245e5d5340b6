"""The campaign report on a small fake results store: pages, figures, "not run", claim counts, Fig. 4."""

import csv
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from liggghts_drum.campaign.report import render_report
from liggghts_drum.campaign.report.figures import FIGURES
from liggghts_drum.campaign.report.labels import model_label
from liggghts_drum.campaign.report.pages import summary_line
from liggghts_drum.campaign.report.points import read_points
from liggghts_drum.campaign.store import load_store
from liggghts_drum.io import write_json
from liggghts_drum.scene import dumps_toml, load

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "reference" / "third2010" / "scenes"
OMEGA = math.pi / 3
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
PAGES = [f"fig{n:02d}" for n in range(3, 13)]


def eq1(r, r0, vm, om=OMEGA):
    return np.where(r < r0, vm * (1 - r / r0) ** 2, 0.0) - om * r


def write_profile(path, r_s, r0, vm):
    r = np.arange(r_s + 0.00025, 0.049, 0.0005)
    v = eq1(r, r0, vm)
    rng = np.random.default_rng(1)
    spin = OMEGA * (1 + 0.3 * rng.standard_normal(len(r)))
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["r_m", "v_t_mps", "v_t_err_mps", "spin_radps", "spin_err_radps", "count"])
        for i, x in enumerate(r):
            w.writerow([x, v[i], 0.002, spin[i], 0.1, 7000 + (i % 5) * 500])


def summary(r_s, r0, vm, *, theta=27.0, fill=0.42, vr=0.92, so=1.6, procedure=True):
    s = {
        "angle_of_repose_deg": theta,
        "angle_of_repose_err_deg": 0.05,
        "r_s_m": r_s,
        "fill_level": fill,
        "segment_half_angle_deg": 80.0,
        "mellmann_mu_w_crit": 0.24,
        "regime": "rolling",
        "inputs": {"rpm": 10.0},
        "nakagawa": {
            "omega_fixed": {
                "r0_m": r0,
                "r0_err_m": 0.0004,
                "vm_mps": vm,
                "vm_err_mps": 0.01,
                "omega_hat_radps": OMEGA,
                "r_range_m": [r_s, 0.047],
                "ok": True,
            }
        },
        "wall": {
            "velocity_ratio": vr,
            "velocity_ratio_err": 0.003,
            "spin_over_omega": so,
            "spin_over_omega_err": 0.05,
            "spin_ratio": so * 0.0015 / 0.05,
            "spin_ratio_err": 0.002,
            "velocity_ratio_rigid": 0.97,
        },
    }
    if procedure:
        s["nakagawa"]["paper_procedure"] = {
            "r0_m": 0.029,
            "vm_mps": vm * 1.05,
            "vm_err_mps": 0.004,
            "r_range_m": [0.0075, 0.029],
        }
    return s


def publish_fake(store, name, scene, summ, *, profile=(0.0075, 0.029, 0.30), model=None):
    d = Path(store) / name
    d.mkdir(parents=True)
    scene = scene.replace(name=name)
    (d / "scene.toml").write_text(dumps_toml(scene))
    write_json(
        d / "record.json",
        {
            "point": name,
            "scene_digest": scene.digest(),
            "paper_digest": scene.digest(),
            "model": model or {"name": "as written"},
        },
    )
    if summ is not None:
        write_json(d / "summary.json", summ)
    if profile is not None:
        write_profile(d / "profile.csv", *profile)


ROWS = [
    {
        "id": "F3.r_s",
        "text": "free surface at r_s ≈ 7.5 mm",
        "source": "Fig. 3, §4",
        "kind": "physics",
        "paper": "0.0075 (tol 0.0015)",
        "ours": "0.0075",
        "verdict": "pass",
        "model": "as written",
        "bias": None,
        "procedure": None,
        "note": "1 run(s)",
    },
    {
        "id": "F4.V_m",
        "text": "V_m = 0.302 m/s",
        "source": "Fig. 4",
        "kind": "physics",
        "paper": "0.302 (tol 0.03)",
        "ours": "0.315 ± 0.004",
        "verdict": "pass",
        "model": "as written",
        "bias": None,
        "procedure": "paper's procedure: r0 = 29 mm, unweighted",
        "note": "",
    },
    {
        "id": "F5.slip_mu1",
        "text": "slip even for mu = 1.0",
        "source": "Fig. 5, §4",
        "kind": "physics",
        "paper": ">= 0",
        "ours": "-",
        "verdict": "not run",
        "model": None,
        "bias": None,
        "procedure": None,
        "note": "no finished run of f26_mu1.0",
    },
    {
        "id": "F8.spin_lifters",
        "text": "with lifters, spin slightly above Omega",
        "source": "Fig. 8",
        "kind": "physics",
        "paper": "[0.9, 2]",
        "ours": "2.5 ± 0.1",
        "verdict": "fail",
        "model": "slice_10dp+dt_1/10",
        "bias": {"wall.spin_over_omega": 0.05},
        "procedure": None,
        "note": "",
    },
    {
        "id": "T2.D",
        "text": "cylinder diameter D = 100 mm",
        "source": "Table 2",
        "kind": "input",
        "paper": "0.1",
        "ours": "0.1",
        "verdict": "pass",
        "model": "as written",
        "bias": None,
        "procedure": None,
        "note": "",
    },
    {
        "id": "S4.lifters",
        "text": "lifters 5 d_p apart",
        "source": "§4, Fig. 6",
        "kind": "input",
        "paper": "5",
        "ours": "-",
        "verdict": "not run",
        "model": None,
        "bias": None,
        "procedure": None,
        "note": "",
    },
]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """Four published points (eq. (1) profiles with known parameters) and the report drawn from them."""
    tmp = tmp_path_factory.mktemp("report")
    store = tmp / "store"
    publish_fake(store, "base", load(SCENES / "base.toml"), summary(0.0075, 0.029, 0.30))
    publish_fake(
        store,
        "f26_mu0.7",
        load(SCENES / "f26_mu0.7.toml"),
        summary(0.021, 0.035, 0.09, theta=23.0, fill=0.24, vr=0.59, so=6.8, procedure=False),
        profile=(0.021, 0.035, 0.09),
        model={"name": "slice_10dp+dt_1/10", "bias": {"wall.velocity_ratio": -0.01}},
    )
    publish_fake(
        store,
        "f26_mu0.7_lifters",
        load(SCENES / "f26_mu0.7_lifters.toml"),
        summary(0.020, 0.034, 0.10, theta=25.0, fill=0.25, vr=0.95, so=1.2),
        profile=(0.020, 0.034, 0.10),
    )
    publish_fake(
        store,
        "clumps_mu0.7",
        load(SCENES / "clumps_mu0.7.toml"),
        summary(0.018, 0.033, 0.11, theta=30.0, fill=0.28, vr=0.96, so=0.8),
        profile=(0.018, 0.033, 0.11),
    )
    points = load_store(store)
    assert set(points) == {"base", "f26_mu0.7", "f26_mu0.7_lifters", "clumps_mu0.7"}
    out = tmp / "out"
    files = render_report(points, ROWS, out)
    return out, files


def text(out, page):
    return (out / f"{page}.md").read_text()


def test_every_page_and_figure_is_written(report):
    out, files = report
    assert (out / "index.md") in files and (out / "claims.md") in files
    for page in PAGES:
        assert (out / f"{page}.md") in files
        png, svg = out / "figures" / f"{page}.png", out / "figures" / f"{page}.svg"
        assert png.stat().st_size > 1000 and png.read_bytes()[:8] == PNG_MAGIC
        assert svg.stat().st_size > 1000
        md = text(out, page)
        assert f"figures/{page}.png" in md
        assert "could not be drawn" not in md
    assert all(p.exists() for p in files)
    assert [s.number for s in FIGURES] == list(range(3, 13))


def test_no_label_of_a_figure_leaves_its_axes(report):
    """Region labels (Fig. 12's "significant spin (< 0.3)") and every other text inside the axes."""
    import matplotlib.pyplot as plt

    out, _ = report
    points = read_points(load_store(out.parent / "store"))
    for spec in FIGURES:
        fig, _ = spec.draw(points, [n for n in spec.points if n not in points])
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        for ax in fig.axes:
            a = ax.get_window_extent(r)
            for t in ax.texts:
                b = t.get_window_extent(r)
                assert a.x0 - 0.5 <= b.x0 and b.x1 <= a.x1 + 0.5, (spec.number, t.get_text(), b, a)
        if spec.number == 12:
            labels = {t.get_text() for t in fig.axes[0].texts}
            assert "paper: significant spin\n(< 0.3)" in labels
            assert "paper: little rotation, rolling (> 0.4)" in labels
        plt.close(fig)


def test_missing_points_are_listed_as_not_run(report):
    out, _ = report
    assert "not run: f26_mu0.3, f26_mu0.5, f26_mu1.0" in text(out, "fig05")
    assert "not run: base_lifters" in text(out, "fig10")
    fig12 = text(out, "fig12")
    assert "not run: clumps_db0.1, clumps_db0.2, clumps_db0.3, clumps_db0.4, clumps_db0.6" in fig12
    assert "clumps_mu0.7" not in fig12.split("not run:")[1].split("\n")[0]
    assert "not run" not in text(out, "fig03").split("## Claims")[0]
    assert "not run: fill_n4500" in (out / "index.md").read_text()


def test_index_counts_physics_and_inputs_apart(report):
    out, _ = report
    index = (out / "index.md").read_text()
    assert "physics: 2 pass, 1 fail, 1 undecided; inputs: 1 pass, 0 fail, 1 undecided" in index
    for page in PAGES:
        assert f"({page}.md)" in index
    assert summary_line([]) == "physics: 0 pass, 0 fail, 0 undecided; inputs: 0 pass, 0 fail, 0 undecided"


def test_fig4_quotes_the_papers_values_and_our_fits(report):
    out, _ = report
    fig4 = text(out, "fig04")
    assert "r0 = 29 mm" in fig4 and "V_m = 0.302 m/s" in fig4
    assert "ours, the paper's procedure" in fig4 and "0.315 ± 0.004" in fig4  # 1.05 × 0.30
    assert "ours, optimised r0" in fig4 and "29.0 ± 0.4" in fig4


def test_claims_go_to_their_figures_and_the_table(report):
    out, _ = report
    assert "F3.r_s" in text(out, "fig03") and "F3.r_s" not in text(out, "fig05")
    assert "F8.spin_lifters" in text(out, "fig08") and "S4.lifters" in text(out, "fig06")
    claims = (out / "claims.md").read_text()
    for row in ROWS:
        assert row["id"] in claims
    assert "slice_10dp+dt_1/10; bias wall.spin_over_omega: 0.05" in claims
    assert "paper's procedure: r0 = 29 mm, unweighted" in claims
    phys, inputs = claims.split("## Input echoes")
    assert "T2.D" in inputs and "T2.D" not in phys and "F4.V_m" in phys


def test_models_and_stated_values_on_the_pages(report):
    out, _ = report
    fig5 = text(out, "fig05")
    assert "slice_10dp+dt_1/10" in fig5 and "wall.velocity_ratio: -0.01" in fig5
    assert "67°" in fig5 and "25°" in fig5 and "0.27" in fig5
    assert "27.4°" in text(out, "fig10") and "27.00 ± 0.05°" in text(out, "fig10")
    assert "0.97" in text(out, "fig09") and "π/3" in text(out, "fig08")
    assert "2.88 mm" in text(out, "fig11") and "7.5 mm" in text(out, "fig03")
    assert model_label("slice_10dp+dt_1/10") == "slice 10 d_p, dt = t_col/10"
    assert model_label("kn_x1/4+dt_1/20_seed2") == "k_n ×1/4, dt = t_col/20, seed 2"
    assert model_label("as written") == "" and model_label(None) == ""


def test_empty_store_and_points_without_data_never_crash(tmp_path):
    store = tmp_path / "store"
    publish_fake(store, "base", load(SCENES / "base.toml"), {}, profile=None)  # published, no data
    files = render_report(load_store(store), [], tmp_path / "out")
    assert len(files) == 2 + 3 * 10
    fig3 = (tmp_path / "out" / "fig03.md").read_text()
    assert "without the data this figure needs: base" in fig3
    files = render_report({}, [], tmp_path / "empty")
    fig9 = (tmp_path / "empty" / "fig09.md").read_text()
    assert "not run: fill_n4500, fill_n8000, f26_mu0.7, fill_n14000, fill_n16500, base" in fig9
    assert (tmp_path / "empty" / "figures" / "fig06.png").read_bytes()[:8] == PNG_MAGIC


COMMITTED = ROOT / "reference" / "third2010" / "results"


@pytest.fixture(scope="module")
def committed_points():
    """The committed results store's points (skip without them)."""
    points = load_store(COMMITTED) if COMMITTED.is_dir() else {}
    if not points:
        pytest.skip("no store")
    return points


def _drawn(tmp_path_factory, name, points, rows) -> Path:
    out = tmp_path_factory.mktemp(name)
    render_report(points, rows, out)
    return out


# The committed store's report is drawn once per module for each rows argument (the tests below
# only read its pages; each drew all its figures itself before, about a tenth of this file's time).
@pytest.fixture(scope="module")
def committed_with_claims(committed_points, tmp_path_factory):
    """(points, the campaign's rows, the report drawn with them)."""
    from liggghts_drum.campaign.reproduce import campaign_rows

    rows = campaign_rows(COMMITTED)
    return committed_points, rows, _drawn(tmp_path_factory, "committed_claims", committed_points, rows)


@pytest.fixture(scope="module")
def committed_without_claims(committed_points, tmp_path_factory):
    """(points, the report drawn from the points alone, no claims)."""
    return committed_points, _drawn(tmp_path_factory, "committed", committed_points, [])


def _docs_store(tmp_path) -> Path | None:
    """A store built from the committed docs runs (no record.json there), or None."""
    docs = ROOT / "docs" / "third2010_runs"
    store = tmp_path / "real"
    for name in ("base", "f26_mu0.7"):
        src = docs / name
        if not (src / "summary.json").exists() or not (src / "profile.csv").exists():
            return None
        scene = load(SCENES / f"{name}.toml")
        d = store / name
        d.mkdir(parents=True)
        (d / "scene.toml").write_text(dumps_toml(scene))
        shutil.copy(src / "summary.json", d / "summary.json")
        shutil.copy(src / "profile.csv", d / "profile.csv")
        write_json(
            d / "record.json",
            {
                "point": name,
                "scene_digest": scene.digest(),
                "paper_digest": scene.digest(),
                "model": {"name": "as written"},
            },
        )
    return store


def test_a_real_report_from_measured_points(tmp_path, request):
    """The committed store's report (or, without one, the committed docs runs'): every page drawn."""
    if COMMITTED.is_dir() and load_store(COMMITTED):
        points, rows, out = request.getfixturevalue("committed_with_claims")
    else:
        store = _docs_store(tmp_path)
        if store is None:
            pytest.skip("no measured points in the repository")
        points, rows, out = load_store(store), [], tmp_path / "out"
        render_report(points, rows, out)
    assert summary_line(rows) in (out / "index.md").read_text()
    for page in PAGES:
        assert "could not be drawn" not in (out / f"{page}.md").read_text()
    if "base" in points:
        summ = json.loads((Path(points["base"].path) / "summary.json").read_text())
        r_s = summ["r_s_m"] * 1e3
        assert f"{r_s:.3g} mm" in (out / "fig03.md").read_text()


def test_rows_with_a_model_per_point(tmp_path):
    rows = [
        {
            "id": "F7.lifters_remove_slip",
            "text": "lifters remove the slip",
            "source": "Fig. 7, §4",
            "kind": "physics",
            "paper": "a > b",
            "ours": "0.95, 0.59",
            "verdict": "undecided",
            "model": {"f26_mu0.7_lifters": "slice_10dp+dt_1/10", "f26_mu0.7": "as written"},
            "bias": {"f26_mu0.7_lifters": 0.012, "f26_mu0.7": None},
            "procedure": None,
            "note": "margin",
        },
        {
            "id": "T2.D",
            "text": "D = 100 mm",
            "source": "Table 2",
            "kind": "input",
            "paper": "0.1",
            "ours": "0.1",
            "verdict": "pass",
            "model": {"base": "as written"},
            "bias": {"base": None},
            "procedure": None,
            "note": "",
        },
    ]
    render_report({}, rows, tmp_path)
    claims = (tmp_path / "claims.md").read_text()
    assert "f26_mu0.7_lifters: slice_10dp+dt_1/10 (bias 0.012); f26_mu0.7: as written" in claims
    assert "| as written |" in claims and "None" not in claims
    assert "F7.lifters_remove_slip" in (tmp_path / "fig07.md").read_text()
    assert "Undecided: physics 1 undecided; inputs none." in (tmp_path / "index.md").read_text()


def test_a_failing_claim_shows_its_explanation_or_is_flagged_without_one(tmp_path):
    rows = [
        dict(ROWS[3]),
        {
            **ROWS[3],
            "id": "M.theta",
            "ours": "22.6",
            "paper": "25 (tol 2)",
            "explanation": {"cause": "the paper's θ is a whole-surface one", "evidence": "docs/x.md"},
        },
    ]
    render_report({}, rows, tmp_path)
    claims, index = (tmp_path / "claims.md").read_text(), (tmp_path / "index.md").read_text()
    for page in (claims, index):
        assert "## Failures, explained" in page
        assert "**F8.spin_lifters**: **not explained yet**" in page
        assert "the paper's θ is a whole-surface one (docs/x.md)" in page


def test_explanations_file_errors_are_input_errors(tmp_path):
    from liggghts_drum.campaign.reproduce import explanations
    from liggghts_drum.errors import InputError

    assert explanations(tmp_path) == {}
    (tmp_path / "explanations.toml").write_text('["M.theta"]\nevidence = "x"\n')
    with pytest.raises(InputError, match="cause"):
        explanations(tmp_path)
    (tmp_path / "explanations.toml").write_text('["M.theta"]\ncause = "measured"\n')
    assert explanations(tmp_path)["M.theta"]["cause"] == "measured"
    real = explanations()
    assert "M.theta" in real and real["M.theta"]["evidence"].startswith("docs/")


def test_fig9_shows_the_nominal_and_measured_fill_and_both_counts_labelled(request):
    """Fig. 9's axis is the nominal fill: its table gives it beside the measured one, and the paper's
    count beside the count each model ran (issue 22 §6)."""
    from liggghts_drum.check import catalogue
    from liggghts_drum.scene import derive

    points = load_store(COMMITTED)
    if "fill_n8000" not in points:
        pytest.skip("no Fig. 9 family in the store")
    points, out = request.getfixturevalue("committed_without_claims")
    rows = {
        line.split("|")[1].strip(): [c.strip() for c in line.split("|")[1:-1]]
        for line in (out / "fig09.md").read_text().splitlines()
        if line.startswith("| fill_n") or line.startswith("| base")
    }
    head = next(line for line in (out / "fig09.md").read_text().splitlines() if line.startswith("| point | N"))
    cols = [c.strip() for c in head.split("|")[1:-1]]
    paper = catalogue()
    for name in ("fill_n8000", "fill_n14000", "base"):
        row = dict(zip(cols, rows[name]))
        assert row["N (paper, full drum)"] == f"{derive(paper[name]).n_particles:,}"
        assert row["N (as run)"] == f"{derive(points[name].scene).n_particles:,}"
        nominal = derive(paper[name]).fill_level * 100
        measured = points[name].summary["fill_level"] * 100
        assert row["fill f (nominal: the plot's axis)"] == f"{nominal:.3g}%"
        assert row["fill f (measured, from r_s)"] == f"{measured:.3g}%"
    # a slice ran its share of the paper's count (which point ran one follows the store's evidence)
    assert any(dict(zip(cols, rows[n]))["N (as run)"] != dict(zip(cols, rows[n]))["N (paper, full drum)"] for n in rows)


def test_fig5_models_table_lists_the_biases_the_index_lists(request):
    points = load_store(COMMITTED)
    # whichever Fig. 5 point the store's evidence ran reduced (f26_mu0.5 until it ran as written)
    reduced = [
        n
        for n in ("f26_mu0.3", "f26_mu0.5", "f26_mu0.7", "f26_mu1.0")
        if n in points and points[n].model.get("name") != "as written"
    ]
    if not reduced:
        pytest.skip("no reduced Fig. 5 point in the store")
    _, out = request.getfixturevalue("committed_without_claims")
    models = (out / "fig05.md").read_text().split("## Models")[1].split("##")[0]
    index = (out / "index.md").read_text()
    (row,) = [line for line in models.splitlines() if line.startswith(f"| {reduced[0]} ")]
    bias = row.split("|")[3].strip()
    assert bias != "–" and bias in index


def test_the_index_lists_each_tolerance_source_and_counts_information_apart(committed_with_claims):
    _, rows, out = committed_with_claims
    index = (out / "index.md").read_text()
    section = index.split("## Tolerances and where they come from")[1].split("## Published points")[0]
    for r in rows:
        assert f"| {r['id']} |" in section and r["tolerance_source"] in section.replace("\\|", "|")
    info = [r for r in rows if r["kind"] == "information"]
    assert info and all(r["verdict"] == "information" for r in info)
    assert f"information (not counted): {len(info)}" in index
    phys = [r for r in rows if r["kind"] == "physics"]
    passed = sum(r["verdict"] == "pass" for r in phys)
    assert f"physics: {passed} pass" in index
