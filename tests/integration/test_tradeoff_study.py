"""The tradeoff study on the real binary: a tiny design, stopped after one variant and resumed.

300 spheres, under a revolution at coarse steps (a few seconds a point), so the file stays well
under a minute on two shared cores.
"""

import csv
import json
from pathlib import Path

import pytest

from liggghts_drum.scene import load
from liggghts_drum.selection import choose_model, load_study
from liggghts_drum.tradeoff.cli import write_outputs
from liggghts_drum.tradeoff.runner import prepare, run_variants
from liggghts_drum.tradeoff.study import Design, build_variants

pytestmark = pytest.mark.liggghts

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "reference" / "third2010" / "scenes" / "small.toml"
TINY = Design(
    replicates=1,
    dt_fractions=(1 / 5,),
    kn_factors=(),
    slices_dp=(),
    facets=(),
    skins_dp=(),
    dump_intervals_s=(),
    window_factors=(),
    combined=(),
)


def test_study_stops_on_budget_resumes_without_redoing_and_writes_its_table(tmp_path):
    scene = load(SMALL).replace(**{"run.settle_s": 0.15, "run.dump_interval_s": 0.02})
    variants = build_variants(scene, TINY, dt_fraction=1 / 10, revolutions=0.4, reference_revolutions=0.4)
    assert [v.name for v in variants] == ["reference", "replicate", "dt_1/5"]
    ws = prepare(tmp_path / "study", variants, scene_name="small", quick=True)
    first = run_variants(ws, variants, budget_cpu_s=1e-6, progress=False)
    assert first["reference"][0] == "done"
    assert [first[n][0] for n in ("replicate", "dt_1/5")] == ["pending", "pending"]
    ref_run = ws.point_dir(variants[0].digest) / "run.json"
    before = ref_run.read_text()
    second = run_variants(ws, variants, progress=False)
    assert {st for st, _ in second.values()} == {"done"}
    assert ref_run.read_text() == before  # the finished reference was not run again
    study = write_outputs(ws.root, scene, quick=True, progress=False)
    rows = {r["variant"]: r for r in csv.DictReader(open(ws.root / "tradeoff.csv"))}
    assert set(rows) == {"reference", "replicate", "dt_1/5"}
    for r in rows.values():
        assert float(r["cpu_s"]) > 0 and float(r["particle_steps"]) > 0
    # dt/5 needs half the particle-steps of dt/10 per simulated second
    assert float(rows["dt_1/5"]["speedup_particle_steps"]) == pytest.approx(2.0, rel=0.01)
    assert json.loads((ws.root / "tradeoff.json").read_text())["rows"]
    averaged = [r for r in study["rows"] if "tvp_chi2" in r]
    # serial LIGGGHTS is deterministic: these short runs reach a steady state and are compared
    assert [r["variant"] for r in averaged] == ["replicate", "dt_1/5"]
    assert all(r["tvp_n"] > 0 and 0 <= r["tvp_p"] <= 1 and r["wall_n"] == 2 for r in averaged)
    assert (ws.root / "figures" / "tradeoff_pareto.png").exists()
    assert (ws.root / "figures" / "tradeoff_profiles.png").exists()
    assert "| dt_1/5 |" in (ws.root / "table.md").read_text().split("Measured values")[1]
    new, ev = choose_model(scene, 1.0, [load_study(ws.root)])
    assert ev["scene_kind"]["shape"] == "sphere" and (ev["chosen"] is None) == (new is scene)
