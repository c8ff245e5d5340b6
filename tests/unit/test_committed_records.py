"""Committed results outlive the machine: no record names a path of the machine it was made on."""

import json
import re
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
