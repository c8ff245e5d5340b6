"""Committed results outlive the machine: no record names a path of the machine it was made on."""

import json
import re
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# an absolute path in a JSON string value: "/work/...", "/root/...", "/home/...", "/tmp/..."
ABSOLUTE = re.compile(r'"(/(?:work|root|home|tmp|Users)/[^"]*)"')


def test_no_committed_record_holds_an_absolute_path():
    files = sorted((ROOT / "docs" / "tradeoff").rglob("*.json")) + sorted(
        (ROOT / "reference" / "third2010" / "results").rglob("*.json")
    )
    assert len(files) > 20
    bad = {}
    for f in files:
        text = f.read_text()
        json.loads(text)  # and each one is valid JSON
        hits = ABSOLUTE.findall(text)
        if hits:
            bad[str(f.relative_to(ROOT))] = hits[:2]
    assert not bad, bad


def test_check_over_the_committed_store_gives_the_committed_report_verdicts():
    """`check reference/third2010/results` reads the results store (not only run folders) and
    decides every claim as the committed report (docs/third2010/claims.json) does: none not run."""
    from liggghts_drum import data
    from liggghts_drum.campaign.results import store_results
    from liggghts_drum.check import check

    store = data.paper_dir() / "results"
    report = json.loads((ROOT / "docs" / "third2010" / "claims.json").read_text())
    rows = {r.claim.id: r.verdict for r in check(store, published=store_results)}
    committed = {r["id"]: r for r in report["rows"]}
    assert set(rows) == set(committed)
    for cid, verdict in rows.items():
        r = committed[cid]
        if r["verdict"] == "undecided":  # the campaign's second look: a reduced model's bias could flip it
            assert verdict in ("pass", "fail") and "bias bound" in r["note"], cid
        else:
            assert verdict == r["verdict"], cid
    assert "not run" not in rows.values() and "no value" not in rows.values()


def test_check_reads_each_profile_once_per_command(monkeypatch):
    """Every claim on a profile (the wall layer, the core, Eq. 1, the pairs of TVPs) reads it from the
    one table reader; over the committed store each point's ``profile.csv`` is read once, not once a claim."""
    from liggghts_drum import data
    from liggghts_drum.analysis import io as analysis_io
    from liggghts_drum.campaign.results import store_results
    from liggghts_drum.check import check

    store = data.paper_dir() / "results"
    reads, real = Counter(), analysis_io.read_table

    def counting(path):
        reads[Path(path).resolve()] += 1
        return real(path)

    monkeypatch.setattr(analysis_io, "read_table", counting)
    rows = check(store, published=store_results)
    profile_claims = [r for r in rows if r.claim.quantity.startswith("profile.") and r.verdict in ("pass", "fail")]
    assert len(profile_claims) > len(reads) >= 5  # more claims than files: a read per claim would show
    assert set(reads) <= {p.resolve() for p in store.glob("*/profile.csv")}
    assert max(reads.values()) == 1, reads.most_common(3)
