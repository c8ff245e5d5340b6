"""Class: a record that does not parse is named, and what it records is not done (issue 24 § 1).

A results store entry (``record.json``, ``scene.toml``, ``summary.json``) that is truncated,
corrupt or missing used to count as published: ``check`` then said "no value", ``reproduce
--report-only`` left the claims undecided, ``reproduce`` did not run the point again, and nothing
named the file. Now :func:`liggghts_drum.io.read_json`, the one reader of the package's records,
names a file that is there but does not parse (a warning, once per version of the file), and
:func:`liggghts_drum.campaign.store.read_point`, the one reader of a store entry, reads such an
entry as not published. A run folder's ``analysis/summary.json`` is the same
(:meth:`liggghts_drum.runfolder.RunFolder.done`). Copies of the committed ``base`` entry; no
simulation.
"""

import json
import logging
import shutil
from pathlib import Path

import pytest
from faultkit import ROOT

from liggghts_drum.campaign.store import is_published, load_store, read_point, write_point
from liggghts_drum.runfolder import RunFolder

BASE = ROOT / "reference" / "third2010" / "results" / "base"


@pytest.fixture
def store(tmp_path):
    s = tmp_path / "store"
    shutil.copytree(BASE, s / "base")
    return s


def _truncate(p: Path):
    p.write_bytes(p.read_bytes()[: len(p.read_bytes()) // 3])


CORRUPTIONS = {
    "summary_truncated": ("summary.json", _truncate, "summary.json: unreadable ("),
    "summary_empty": ("summary.json", lambda p: p.write_bytes(b""), "summary.json: unreadable ("),
    "summary_not_an_object": ("summary.json", lambda p: p.write_text("[1, 2]"), "a JSON list, not an object"),
    "summary_missing": ("summary.json", Path.unlink, "summary.json: missing; the point is not published"),
    "record_truncated": ("record.json", _truncate, "record.json: unreadable ("),
    "record_without_digest": (
        "record.json",
        lambda p: p.write_text(json.dumps({"point": "base"})),
        "record.json: not a published point's record",
    ),
    "record_a_symlink_loop": (
        "record.json",
        lambda p: (p.unlink(), p.symlink_to(p.name)),
        "record.json: unreadable (Too many levels of symbolic links)",
    ),
    "scene_corrupt": ("scene.toml", lambda p: p.write_text('name = "a"b"\n'), "scene.toml: unreadable scene"),
}


@pytest.mark.parametrize("name", list(CORRUPTIONS))
def test_a_broken_entry_is_named_and_not_published(store, caplog, name):
    fname, corrupt, expect = CORRUPTIONS[name]
    scene = read_point(store / "base").scene
    corrupt(store / "base" / fname)
    with caplog.at_level(logging.WARNING):
        assert read_point(store / "base") is None
        assert not is_published(store, "base", scene)  # the campaign runs it again
        assert load_store(store) == {}
    named = [r.getMessage() for r in caplog.records if str(store / "base" / fname) in r.getMessage()]
    assert named and expect in named[0], caplog.text


def test_the_warning_is_given_once_per_version_of_the_file(store, caplog):
    _truncate(store / "base" / "summary.json")
    with caplog.at_level(logging.WARNING):
        for _ in range(3):
            load_store(store)
    assert caplog.text.count("summary.json: unreadable") == 1


def test_a_republished_entry_reads_again(store):
    good = read_point(store / "base")
    _truncate(store / "base" / "summary.json")
    assert read_point(store / "base") is None
    write_point(
        store,
        "base",
        scene=good.scene,
        summary=good.summary,
        record=good.record,
        profile=good.profile,
        figures=[],
    )
    assert read_point(store / "base").summary == good.summary


def _base_claims(stdout: str) -> list[str]:
    """The check table's rows decided by the base point (F4: the TVP of the base case)."""
    return [ln for ln in stdout.splitlines() if ln.startswith("F4.")]


def test_check_counts_a_broken_entry_as_not_run_and_names_it(runs, store):
    shutil.copytree(BASE.parent / "base_lifters", store / "base_lifters")  # a store with another, sound point
    ok = runs.run("check", store, timeout=300)
    assert ok.returncode in (0, 1) and " 0 no value" in ok.stdout
    assert _base_claims(ok.stdout) and not any("not run" in ln for ln in _base_claims(ok.stdout))
    _truncate(store / "base" / "summary.json")
    r = runs.run("check", store, timeout=300)
    assert "Traceback" not in r.stderr
    assert f"{store / 'base' / 'summary.json'}: unreadable" in r.stderr
    rows = _base_claims(r.stdout)
    assert rows and all(ln.rstrip().endswith("not run") for ln in rows), r.stdout
    assert " 0 no value" in r.stdout
    # a store whose only entry is broken holds no runs at all: refused, the entry named
    shutil.rmtree(store / "base_lifters")
    r = runs.run("check", store, timeout=300)
    assert r.returncode == 2 and f"no runs in {store}" in r.stderr and "summary.json: unreadable" in r.stderr


def test_reproduce_plans_a_broken_entry_again(runs, store, tmp_path):
    _truncate(store / "base" / "record.json")
    r = runs.run("reproduce", "--dry-run", "--store", store, "-o", tmp_path / "ws", timeout=300)
    assert r.returncode == 0, r.stderr
    assert f"{store / 'base' / 'record.json'}: unreadable" in r.stderr
    (row,) = [ln for ln in r.stdout.splitlines() if ln.split()[:1] == ["base"]]
    assert row.split()[1:3] == ["to", "run"], row


def test_a_run_folder_with_a_broken_summary_is_not_done(tmp_path, caplog):
    folder = RunFolder(tmp_path / "run")
    (folder.path / "analysis").mkdir(parents=True)
    folder.record_file.write_text(json.dumps({"status": "ok"}))
    folder.summary_file.write_text('{"angle_of_repose_deg": 2')
    with caplog.at_level(logging.WARNING):
        assert folder.finished() and not folder.done()
        assert folder.state()[0] != "done"  # a sweep takes it up again, and the run analyses it again
    assert f"{folder.summary_file}: unreadable" in caplog.text
    folder.summary_file.write_text('{"angle_of_repose_deg": 27.0}')
    assert folder.done()
