"""``reproduce`` end to end on the real binary: a two-point toy paper of the small drum.

Each point is the 300-sphere drum for 0.8 revolutions at 30 rpm (as the slip map's toy): a third of the
10 rpm run's steps, and the same bed (Fr = 0.03; measured at mu 0.3, wall velocity ratio 0.50 against
0.52 at 10 rpm), which the analysis finds steady. The test runs the campaign, checks what was
published (no machine paths, the done rule), that every claim got a verdict with inputs and physics
counted apart, and that a second call runs nothing.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from liggghts_drum.campaign import timing

pytestmark = pytest.mark.liggghts

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "reference" / "third2010" / "scenes" / "small.toml"

CLAIMS = """
[[claim]]
id = "toy.D"
text = "drum diameter 60 mm"
source = "Toy Table 1"
scene = "toy_mu0.7"
quantity = "scene.drum.diameter_m"
kind = "value"
paper = 0.060
tol = 0.0
reason = "an input"

[[claim]]
id = "toy.fill"
text = "fill level about 40 %"
source = "Toy Fig. 3"
scene = "toy_mu0.7"
quantity = "summary.fill_level"
kind = "between"
lo = 0.30
hi = 0.50
reason = "300 spheres of 4 mm at the nominal packing fill ~41 %"

[[claim]]
id = "toy.wall"
text = "the wall layer never outruns the wall"
source = "Toy Fig. 4"
scenes = ["toy_mu0.3", "toy_mu0.7"]
quantity = "summary.wall.velocity_ratio"
kind = "max"
paper = 1.0
reason = "bounded by rigid rotation"

[[claim]]
id = "toy.theta"
text = "a rolling bed's angle of repose lies between 15 and 50 degrees"
source = "Toy Fig. 3"
scene = "toy_mu0.7"
quantity = "summary.angle_of_repose_deg"
kind = "between"
lo = 15.0
hi = 50.0
reason = "any cascading bed of frictional spheres"
"""


def _toy_paper(tmp_path: Path) -> Path:
    paper = tmp_path / "toy"
    paper.mkdir()
    (paper / "paper.toml").write_text(
        f'[sweep]\nname = "toy"\n[[sweep.series]]\nname = "fig4"\nbase = "{SMALL}"\n'
        'name_format = "toy_mu{contact.mu_p}"\n'
        '[sweep.series.set]\n"drum.rpm" = 30.0\n"run.revolutions" = 0.8\n"run.settle_s" = 0.2\n'
        '"run.dump_interval_s" = 0.007\n'
        '[sweep.series.product]\n"contact.mu_p" = [0.3, 0.7]\n'
    )
    (paper / "values.toml").write_text(CLAIMS)
    return paper


def _reproduce(*args):
    return subprocess.run(
        [sys.executable, "-m", "liggghts_drum", "reproduce", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=900,
        env=dict(os.environ),
    )


def test_reproduce_runs_publishes_decides_and_then_runs_nothing(tmp_path):
    paper = _toy_paper(tmp_path)
    ws, store, report = tmp_path / "ws", tmp_path / "store", tmp_path / "docs"
    res = _reproduce(paper, "-o", ws, "--store", store, "-j", "2", "-q", "--report-dir", report)
    assert res.returncode == 0, res.stdout + res.stderr
    pubs = sorted(p.name for p in store.iterdir())
    assert pubs == ["toy_mu0.3", "toy_mu0.7"]
    for name in pubs:
        rec = (store / name / "record.json").read_text()
        assert str(tmp_path) not in rec and str(ROOT) not in rec
        rec = json.loads(rec)
        assert rec["model"]["name"] == "as written" and rec["cost"]["cpu_s"] > 0
        summary = json.loads((store / name / "summary.json").read_text())
        assert 0.0 < summary["wall"]["velocity_ratio"] <= 1.0  # physics, not just files
        assert (store / name / "profile.csv").exists()
    claims = json.loads((ws / "report" / "claims.json").read_text())
    verdicts = {r["id"]: (r["kind"], r["verdict"]) for r in claims["rows"]}
    assert verdicts["toy.D"] == ("input", "pass")
    assert verdicts["toy.wall"] == ("physics", "pass") and verdicts["toy.fill"] == ("physics", "pass")
    assert all(v in ("pass", "fail") for _k, v in verdicts.values()), verdicts
    assert "(3 physics claims, 1 input echoes)" in claims["summary"]
    assert "0 undecided; inputs: 1 pass, 0 fail, 0 undecided" in claims["summary"]
    assert (report / "index.md").exists() and (ws / "report" / "index.md").exists()
    # the call is one session of the timing log, from an empty store to every claim decided
    events = [json.loads(x)["event"] for x in (ws / timing.TIMING_LOG).read_text().splitlines()]
    assert events[0] == "start" and events[-1] == "end" and "points" in events
    timed = json.loads((ws / timing.SUMMARY_FILE).read_text())
    assert timed["from_empty_store"] and timed["complete"] and timed["status"] == 0 and not timed["resumed"]
    costs = [json.loads((store / n / "record.json").read_text())["cost"]["cpu_s"] for n in pubs]
    assert timed["cpu_h"] * 3600.0 == pytest.approx(sum(costs), rel=1e-6)  # the points' own records
    assert 0 < timed["wall_h"] * 3600.0 < 900 and timed["verdicts"] == {"pass": 3, "fail": 0, "undecided": 0}

    # with the results in the store a fresh workspace runs nothing and re-renders the report
    again = _reproduce(paper, "-o", tmp_path / "ws2", "--store", store, "-q")
    assert again.returncode == 0, again.stdout + again.stderr
    assert "to run: 0" in again.stdout
    assert not any((tmp_path / "ws2").glob("*/run.json"))
    assert not (tmp_path / "ws2" / timing.TIMING_LOG).exists()  # nothing ran: no session
    assert json.loads((tmp_path / "ws2" / "report" / "claims.json").read_text())["rows"] == claims["rows"]
