"""The Campaign object reads the paper folder and the store once; one PlannedPoint serves both plans."""

import collections
import dataclasses
from pathlib import Path

import pytest

from liggghts_drum import data
from liggghts_drum.campaign import planned as planned_mod
from liggghts_drum.campaign import reproduce, store
from liggghts_drum.campaign.planned import RATE, PlannedPoint
from liggghts_drum.scene import load
from liggghts_drum.selection import AS_WRITTEN, predicted_cost

SMALL = Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes" / "small.toml"


@pytest.fixture
def reads(monkeypatch):
    """Counts of ``paper.toml`` reads, store scans and store entry reads."""
    n = collections.Counter()
    read_point, read_store = store.read_point, store.read_store
    read_text = Path.read_text

    def counting_read_point(folder):
        if Path(folder).parent == data.paper_dir() / "results":  # the campaign's store (not a quote's)
            n["entry", Path(folder).name] += 1
        return read_point(folder)

    def counting_read_store(s):
        n["scan"] += 1
        return read_store(s)

    def counting_read_text(self, *a, **k):
        if self.name == "paper.toml":
            n["paper.toml"] += 1
        return read_text(self, *a, **k)

    monkeypatch.setattr(store, "read_point", counting_read_point)
    monkeypatch.setattr(store, "read_store", counting_read_store)
    monkeypatch.setattr(reproduce, "read_point", counting_read_point)
    monkeypatch.setattr(Path, "read_text", counting_read_text)
    return n


def test_a_campaign_reads_its_paper_and_store_once_and_refreshes_only_what_it_is_told(reads):
    paper = data.paper_dir()
    c = reproduce.Campaign(paper)
    entries = {k[1] for k in reads if k[0] == "entry"}
    assert reads["paper.toml"] == 1 and reads["scan"] == 1
    assert entries and all(reads["entry", e] == 1 for e in entries)  # each entry read once
    before = dict(reads)
    first = c.plan()
    c.plan(escalate=False)
    c.rows()
    c.cost_estimate()
    assert dict(reads) == before  # plans, verdicts and costs work from what was read
    point = sorted(c.published)[0]
    c.refresh([point])
    assert reads["entry", point] == 2 and reads["scan"] == 1 and reads["paper.toml"] == 1
    assert [(p.name, p.digest, p.done, p.model) for p in c.plan()] == [
        (p.name, p.digest, p.done, p.model) for p in first
    ]


def test_the_report_and_the_evidence_refresh_ask_the_campaign(reads, tmp_path, monkeypatch, unsaved_figures):
    """The report takes the points, their profiles and the paper's scenes the campaign read (two
    reports: each profile read once, no paper.toml, no entry); refresh_models writes from the records as read.
    The figures are built, not rendered: what the report reads is the subject (test_campaign_report renders)."""
    from liggghts_drum.analysis import io as analysis_io
    from liggghts_drum.campaign.report import points as points_mod

    tables = collections.Counter()
    read_table = analysis_io.read_table
    monkeypatch.setattr(points_mod, "read_table", lambda p: tables.update([str(p)]) or read_table(p))
    c = reproduce.Campaign(data.paper_dir())
    before = dict(reads)
    c.write_report(tmp_path / "a", rows=c.rows())
    c.write_report(tmp_path / "b", rows=c.rows())
    assert dict(reads) == before and tables and set(tables.values()) == {1}
    assert (tmp_path / "a" / "fig09.md").read_text() == (tmp_path / "b" / "fig09.md").read_text()
    c.pair_evidence()  # the studies' points, read once per campaign (test_pair_evidence_is_read_once)
    records = collections.Counter()
    read_json = store.read_json
    monkeypatch.setattr(store, "read_json", lambda p: records.update([Path(p).name]) or read_json(p))
    written = []
    monkeypatch.setattr(store, "write_json", lambda p, rec: written.append((Path(p).parent.name, rec)))
    done = [pp for pp in c.plan(escalate=False) if pp.done and not pp.as_written]
    assert done
    newer = [dataclasses.replace(pp, model={**pp.model, "evidence_note": "newer"}) for pp in done]
    monkeypatch.setattr(c, "refresh", lambda names: None)  # the committed store is not written: nothing to read
    assert c.refresh_models(newer) == [pp.name for pp in done] and not records  # no record read again
    assert [name for name, _ in written] == [pp.name for pp in done]
    assert all(rec == {**c.entry(pp.name).record, "model": pp.model} for (_, rec), pp in zip(written, newer))


def test_the_module_functions_are_the_campaigns(tmp_path):
    paper = data.paper_dir()
    c = reproduce.Campaign(paper)
    assert [p.model for p in reproduce.plan(paper)] == [p.model for p in c.plan()]
    assert reproduce.campaign_rows(paper / "results", paper) == c.rows()
    assert reproduce.calibrated_rates(paper / "results") == c.rates()
    # an empty store: nothing done, no published points, the guessed rates
    empty = reproduce.Campaign(paper, tmp_path / "none")
    assert not empty.published and not any(p.done for p in empty.plan()) and empty.rates() == RATE


def test_one_planned_point_two_cost_rules_named():
    s = load(SMALL)
    reduced = s.replace(**{"run.dt_fraction": s.run.dt_fraction * 2})
    model = {"name": "dt", "predicted_speedup": 1.5}
    rates = {"sphere": 1e6, "clump": 1e6}
    campaign = PlannedPoint("p", s, reduced, model, rates=rates)
    slip = PlannedPoint("p", s, reduced, model, rates=rates, per_step_cpu=True)
    assert campaign.predicted_cpu_s == pytest.approx(predicted_cost(reduced) / 1e6)  # steps of the scene run
    assert slip.predicted_cpu_s == pytest.approx(predicted_cost(s) / 1e6 / 1.5)  # as written over the speed-up
    assert campaign.full_cpu_s == slip.full_cpu_s == pytest.approx(predicted_cost(s) / 1e6)
    assert slip.cpu_s({"sphere": 2e6}) == pytest.approx(slip.predicted_cpu_s / 2)  # rates given win
    same = PlannedPoint("p", s, s, {"name": AS_WRITTEN}, per_step_cpu=True)
    assert same.as_written and same.predicted_cpu_s == same.full_cpu_s == predicted_cost(s) / RATE["sphere"]
    assert planned_mod.PlannedPoint is reproduce.PlannedPoint


def test_the_slip_map_plans_with_the_shared_point():
    from liggghts_drum import slipmap

    assert slipmap.PlannedPoint is PlannedPoint


def test_a_verdict_on_a_point_whose_steady_frames_are_too_short_says_its_error_bars_are_lower_bounds():
    campaign = reproduce.Campaign(data.paper_dir(), data.paper_dir() / "results")
    short = {
        name for name, pub in campaign.published.items() if (pub.summary or {}).get("steady_decorrelated") is False
    }
    claims = {c.id: c for c in campaign.claims}
    said = 0
    for row in campaign.rows():
        if row["kind"] != "physics":
            continue
        named = sorted(set(claims[row["id"]].scenes) & short)
        assert ("are lower bounds" in row["note"]) == bool(named), (row["id"], row["note"])
        said += bool(named)
        for s in named:
            assert s in row["note"]
    assert said or not short  # today fill_n8000 (F9.spin_fill, F9.transition): the rule is exercised


def test_pair_evidence_is_read_once(monkeypatch):
    """The profiles claims' own evidence (campaign.pairs) reads the studies' points on the first plan only."""
    from liggghts_drum.campaign import pairs

    calls = collections.Counter()
    read = pairs.read_point
    monkeypatch.setattr(pairs, "read_point", lambda f: calls.update(["read"]) or read(f))
    c = reproduce.Campaign(data.paper_dir())
    c.plan()
    first = calls["read"]
    c.plan(escalate=False)
    c.cost_estimate()
    assert first > 0 and calls["read"] == first
