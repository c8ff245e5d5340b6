"""The analysis folder's one reader and writer (liggghts_drum.analysis.io): atomic; what is read is what was written."""

import json
import math
import os

import numpy as np
import pytest

from liggghts_drum.analysis.io import (
    PROFILE_COLUMNS,
    PROFILE_CSV,
    TIMESERIES_CSV,
    AnalysisFolder,
    jsonable,
    read_rows,
    read_table,
    table_columns,
)
from liggghts_drum.errors import InputError


def _leftovers(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_a_table_reads_back_as_written_and_as_in_memory(tmp_path):
    rows = [[1e-3, 0.1234567891234, math.nan, -2.5, 0.0, 7], [2e-3, -0.5, 0.01, math.inf, 1e-12, 0]]
    f = AnalysisFolder(tmp_path)
    f.write_table(PROFILE_CSV, PROFILE_COLUMNS, rows)
    text = f.profile_file.read_bytes()
    assert text.splitlines()[0] == b"r_m,v_t_mps,v_t_err_mps,spin_radps,spin_err_radps,count"
    assert b"\r\n" in text and b",," in text  # csv's line ends, NaN as an empty cell
    got = read_table(f.profile_file)
    assert list(got) == list(PROFILE_COLUMNS)
    assert (
        got["v_t_mps"][0] == float("0.123456789") and np.isnan(got["v_t_err_mps"][0]) and np.isnan(got["spin_radps"][1])
    )
    mem = table_columns(PROFILE_COLUMNS, rows)  # what figures drawn from memory see: the file's numbers
    assert all(np.array_equal(mem[k], got[k], equal_nan=True) for k in got)
    assert f.read_profile().keys() == got.keys() and read_rows(f.profile_file)[1]["count"] == 0.0
    assert AnalysisFolder(tmp_path / "none").read_profile() is None


def test_the_summary_is_written_in_its_json_form(tmp_path):
    f = AnalysisFolder(tmp_path / "a")
    f.write_summary({"a": np.float64(1.5), "n": np.int64(3), "x": math.nan, "t": (1, 2), "ok": np.bool_(True)})
    assert json.loads(f.summary_file.read_text()) == {"a": 1.5, "n": 3, "x": None, "t": [1, 2], "ok": True}
    assert f.read_summary() == jsonable({"a": 1.5, "n": 3, "x": math.nan, "t": (1, 2), "ok": True})
    assert f.summary_file.read_text().endswith("}\n")


@pytest.mark.parametrize("what", ["summary", "table", "snapshot"])
def test_a_failed_write_leaves_the_old_file(tmp_path, monkeypatch, what):
    f = AnalysisFolder(tmp_path)
    write = {
        "summary": lambda v: f.write_summary({"v": v}),
        "table": lambda v: f.write_table(TIMESERIES_CSV, ["step", "v"], [[1, float(v)]]),
        "snapshot": lambda v: f.write_snapshot({"x": np.full(1000, float(v))}),
    }[what]
    path = {"summary": f.summary_file, "table": f.timeseries_file, "snapshot": f.snapshot_file}[what]
    write(1)
    old = path.read_bytes()

    def full_disk(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", full_disk)  # the new bytes are written, then the disk refuses them
    with pytest.raises(OSError):
        write(2)
    assert path.read_bytes() == old and not _leftovers(tmp_path)
    monkeypatch.undo()
    write(3)
    assert path.read_bytes() != old and not _leftovers(tmp_path)


def test_the_snapshot_reads_back(tmp_path):
    f = AnalysisFolder(tmp_path)
    f.write_snapshot({"x": np.arange(3.0), "step": np.asarray(5), "mirrored": np.asarray(False)})
    s = f.read_snapshot()
    assert np.array_equal(s["x"], np.arange(3.0)) and int(s["step"]) == 5 and not bool(s["mirrored"])
    assert oct(f.snapshot_file.stat().st_mode & 0o777) == oct(0o666 & ~_umask())


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def test_a_file_is_not_an_analysis_folder(tmp_path):
    (tmp_path / "f").write_text("")
    with pytest.raises(InputError, match="a folder for the results"):
        AnalysisFolder(tmp_path / "f").check()
