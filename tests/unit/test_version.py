"""--version and the versions every run.json and analysis summary.json carry."""

import pytest

from liggghts_drum import __version__
from liggghts_drum.cli import main
from liggghts_drum.io import read_json, write_json
from liggghts_drum.runfolder import RunFolder
from liggghts_drum.workflow import _with_record


def test_version_names_the_package_and_the_liggghts_binary(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    out = capsys.readouterr().out.splitlines()
    assert exc.value.code == 0 and out[0] == f"liggghts_drum {__version__}"
    assert out[1].startswith("LIGGGHTS")


def test_version_without_a_binary_still_answers_and_says_why(capsys, monkeypatch):
    monkeypatch.setenv("LIGGGHTS_BIN", "liggghts-not-here")
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    out = capsys.readouterr().out
    assert exc.value.code == 0 and out.startswith(f"liggghts_drum {__version__}\nLIGGGHTS: none (")
    assert "apt-get install" in out


def test_the_analysis_summary_carries_run_json_versions(tmp_path):
    folder = RunFolder(tmp_path)
    folder.summary_file.parent.mkdir(parents=True)
    write_json(folder.summary_file, {"regime": "rolling"})
    record = {"liggghts_drum_version": __version__, "liggghts_version": "LIGGGHTS (Version 3.8.0)", "warnings": []}
    summary = _with_record(folder, read_json(folder.summary_file), record)
    assert read_json(folder.summary_file) == summary
    assert summary == {
        "regime": "rolling",
        "liggghts_drum_version": __version__,
        "liggghts_version": record["liggghts_version"],
    }
