"""One pass over a run's dumps: every analysis, wall mechanics included, and one summary.json write.

On a real LIGGGHTS dump (tests/data/liggghts_tiny), with the drum wall's force added to every frame
(as ``run.wall_forces`` dumps it), the frames are read once (counted at the dump reader), and the wall
mechanics kept as per-frame sums give what a pass of their own over the steady frames gives.
"""

from pathlib import Path

import numpy as np
import pytest

from liggghts_drum.analysis import base as analysis_base
from liggghts_drum.analysis import io as analysis_io
from liggghts_drum.analysis.base import DrumGeometry
from liggghts_drum.analysis.wallforce import WALL_FORCE_COLUMNS, WallMechanics
from liggghts_drum.frames import read_frames, write_dump
from liggghts_drum.workflow import analyze_dumps

TINY = Path(__file__).resolve().parents[1] / "data" / "liggghts_tiny" / "dump.tiny.txt.gz"
KW = dict(rpm=30, drum_diameter_m=0.05, band_m=None, require_steady=False, min_frames=3, n_blocks=4, wall_friction=0.5)


@pytest.fixture(scope="module")
def forced(tmp_path_factory):
    """The tiny run's frames with a wall force pressing the outer grains inward."""
    path = tmp_path_factory.mktemp("forced") / "dump.txt"
    R = 0.5 * KW["drum_diameter_m"]
    for k, fr in enumerate(read_frames(TINY)):
        cols = dict(fr.columns)
        rho = np.hypot(cols["x"], cols["y"])
        press = np.where(R - rho - cols["radius"] < 0.1 * cols["radius"], 1e-3 * (1 + k % 3), 0.0)
        cols[WALL_FORCE_COLUMNS[0]] = -press * cols["x"] / rho + 2e-4 * press * cols["y"] / rho
        cols[WALL_FORCE_COLUMNS[1]] = -press * cols["y"] / rho - 2e-4 * press * cols["x"] / rho
        cols[WALL_FORCE_COLUMNS[2]] = np.zeros(len(rho))
        write_dump(path, fr.step, cols, fr.box, boundary=fr.boundary, append=k > 0, float_format="%.10g")
    return path


@pytest.fixture
def counted(monkeypatch):
    """Frame passes (calls of the dump reader, frames read) and summary.json writes."""
    calls = {"passes": [], "summary_writes": 0}
    real = analysis_base.iter_frames

    def iter_frames(*a, **k):
        calls["passes"].append(0)
        for fr in real(*a, **k):
            calls["passes"][-1] += 1
            yield fr

    write = analysis_io.AnalysisFolder.write_summary

    def write_summary(self, summary):
        calls["summary_writes"] += 1
        return write(self, summary)

    monkeypatch.setattr(analysis_base, "iter_frames", iter_frames)
    monkeypatch.setattr(analysis_io.AnalysisFolder, "write_summary", write_summary)
    return calls


def test_one_pass_one_summary_write_wall_mechanics_included(forced, tmp_path, counted):
    s = analyze_dumps(forced, tmp_path / "out", **KW)
    n = s["n_frames_total"]
    assert counted["passes"] == [n] and s["passes"] == 1 and counted["summary_writes"] == 1
    assert s["wall_mechanics"]["n_frames"] == s["n_frames"] and s["wall_mechanics"]["n_contact_samples"] > 0
    assert "fig3_tvp.png" in s["figures"] and (tmp_path / "out" / "fig3_tvp.svg").exists()
    assert analysis_io.AnalysisFolder(tmp_path / "out").read_summary() == s

    # the old way: a pass of its own over the steady frames, once the cut is known
    geom = DrumGeometry(rpm=KW["rpm"], diameter_m=KW["drum_diameter_m"], band_m=None)
    steady = [fr for fr in read_frames(forced) if fr.step >= s["steady_from_step"]]
    assert len(steady) == s["n_frames"]
    alone = WallMechanics(geom, mu_wall=KW["wall_friction"], n_blocks=KW["n_blocks"]).run(steady).summary()
    assert s["wall_mechanics"] == analysis_io.jsonable(alone)


def test_the_one_pass_equals_reading_the_steady_frames_again(forced, tmp_path, counted):
    one = analyze_dumps(forced, tmp_path / "one", plots=False, **KW)
    two = analyze_dumps(forced, tmp_path / "two", plots=False, cache_mb=0, **KW)  # no cache: a second pass
    assert (one["passes"], two["passes"]) == (1, 2) and len(counted["passes"]) == 3
    for s in (one, two):
        s.pop("passes")
        s["inputs"].pop("dumps")
    assert one == two
    for name in ("profile.csv", "wall_arc.csv", "timeseries.csv"):
        assert (tmp_path / "one" / name).read_bytes() == (tmp_path / "two" / name).read_bytes()


def test_whole_bands_cut_to_slabs_mid_pass_give_the_same_results(forced, tmp_path, monkeypatch):
    """The cache keeps whole bands while they are small, then cuts them to slabs: same numbers."""
    from liggghts_drum.analysis import cache
    from liggghts_drum.analysis.pipeline import DrumAnalysis

    n = read_frames(TINY)[0].natoms
    monkeypatch.setattr(cache, "WHOLE_BAND_SHARE", 3.5 * 40 * n / (256 << 20))  # three frames' whole bands
    a = DrumAnalysis(forced, **KW)
    cut = a.run()
    assert not a._cache._whole and a._cache._n_whole == 3
    again = DrumAnalysis(forced, cache_mb=0, **KW).run()  # the steady frames read a second time
    for r in (cut, again):
        r.summary.pop("passes")
    assert cut.summary_json() == again.summary_json()
    assert {k: analysis_io.table_text(*t) for k, t in cut.tables.items()} == {
        k: analysis_io.table_text(*t) for k, t in again.tables.items()
    }
