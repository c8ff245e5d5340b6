"""The slip map's committed store (reference/slipmap/results) outlives the machine like the campaign's.

Checked for whatever is committed (the lead publishes the full map's points with
``slipmap --publish-only -o runs/slipmap``): every entry is a readable published point of the full
map under its own name, its scene digest as recorded, its JSON valid and free of machine paths
(the rule of test_committed_records), its figures PNG with the SVG beside.
"""

import json
from pathlib import Path

from test_slipmap_store import ABSOLUTE

from liggghts_drum.campaign.store import read_point
from liggghts_drum.slipmap import sweep_file
from liggghts_drum.sweep import load_sweep

STORE = Path(__file__).resolve().parents[2] / "reference" / "slipmap" / "results"


def test_committed_slipmap_points_are_whole_and_hold_no_machine_path():
    names = {p.scene.name for p in load_sweep(sweep_file()).points}
    assert len(names) == 37  # 22 before issue 23 added the wall- and particle-friction series
    folders = sorted(p for p in STORE.iterdir() if p.is_dir()) if STORE.is_dir() else []
    bad = {}
    for folder in folders:
        pub = read_point(folder)
        assert pub is not None and pub.name == folder.name and pub.name in names, folder.name
        assert pub.digest == pub.scene.digest() and pub.summary is not None
        for f in folder.rglob("*.json"):
            hits = ABSOLUTE.findall(json.dumps(json.loads(f.read_text())))
            if hits:
                bad[str(f.relative_to(STORE))] = hits[:2]
        pngs = sorted(p.stem for p in (folder / "figures").glob("*.png"))
        assert pngs and pngs == sorted(p.stem for p in (folder / "figures").glob("*.svg")), folder.name
    assert not bad, bad
    assert not [p.name for p in STORE.iterdir() if p.name.startswith(".")] if STORE.is_dir() else True
