"""Explanations that stay true (issue 22 §3): each names the store values it quotes, and a store that
no longer gives them makes the explanation stale, flagged in the report and failing here."""

import json
import shutil
from pathlib import Path

import pytest

from liggghts_drum.campaign.reproduce import campaign_rows, explanations, stale_quotes
from liggghts_drum.errors import InputError

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "reference" / "third2010"
STORE = PAPER / "results"


def test_every_committed_explanation_quotes_the_store_and_the_store_still_gives_it():
    ex = explanations(PAPER)
    assert ex and all(e.get("quotes") for e in ex.values())
    assert stale_quotes(STORE, PAPER) == {}


def test_the_m_theta_explanation_measures_the_fill_correction_from_the_fig9_family():
    cause = explanations(PAPER)["M.theta"]["cause"]
    assert "not measured" not in cause and "estimated" not in cause
    quoted = {q["point"] for q in explanations(PAPER)["M.theta"]["quotes"]}
    assert {"f26_mu0.7", "fill_n8000", "fill_n14000"} <= quoted


def _paper_copy(tmp_path) -> Path:
    """The paper folder with a copy of its store (to change a value in)."""
    paper = tmp_path / "reference" / "third2010"
    paper.mkdir(parents=True)
    for f in ("paper.toml", "values.toml", "explanations.toml"):
        shutil.copy(PAPER / f, paper / f)
    shutil.copytree(PAPER / "scenes", paper / "scenes")
    shutil.copytree(STORE, paper / "results")
    shutil.copytree(
        ROOT / "docs" / "tradeoff" / "slip_family" / "points", tmp_path / "docs/tradeoff/slip_family/points"
    )
    return paper


def test_a_store_value_that_moved_makes_its_explanation_stale_and_the_report_says_so(tmp_path):
    paper = _paper_copy(tmp_path)
    f = paper / "results" / "f26_mu0.7" / "summary.json"
    s = json.loads(f.read_text())
    s["angle_of_repose_deg"] = 22.2  # a re-run that moved theta (still failing)
    f.write_text(json.dumps(s))
    stale = stale_quotes(paper / "results", paper)
    assert list(stale) == ["M.theta"]
    assert any("'22.6'" in p and "22.2" in p for p in stale["M.theta"])
    rows = campaign_rows(paper / "results", paper)
    row = {r["id"]: r for r in rows}["M.theta"]
    assert row["explanation"]["stale"] == stale["M.theta"]
    from liggghts_drum.campaign.report import render_report

    render_report({}, rows, tmp_path / "report")
    assert "**Stale: the store no longer gives what this quotes" in (tmp_path / "report" / "claims.md").read_text()


def test_a_quote_not_in_its_cause_or_without_a_quantity_is_refused_or_stale(tmp_path):
    paper = _paper_copy(tmp_path)
    (paper / "explanations.toml").write_text(
        '["M.theta"]\ncause = "theta reads 22.6 here"\nquotes = [{ point = "f26_mu0.7", text = "22.6" }]\n'
    )
    with pytest.raises(InputError, match="quotes"):
        explanations(paper)
    (paper / "explanations.toml").write_text(
        '["M.theta"]\ncause = "theta reads 22.7 here"\n'
        'quotes = [{ point = "f26_mu0.7", quantity = "summary.angle_of_repose_deg", text = "22.6" }]\n'
    )
    assert "is not in the cause" in stale_quotes(paper / "results", paper)["M.theta"][0]
    (paper / "explanations.toml").write_text('["M.theta"]\ncause = "theta reads 22.6 here"\n')
    assert "quotes no store value" in stale_quotes(paper / "results", paper)["M.theta"][0]
