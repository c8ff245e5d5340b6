"""The campaign's timing log: sessions added up, a killed one counted to its last line, stopped time apart."""

import json
import logging

import pytest

from liggghts_drum.campaign import timing
from liggghts_drum.campaign.timing import TimingLog, summarise, timing_entry, write_summary


def _line(event, utc, **kw):
    return json.dumps({"event": event, "utc": utc, **kw})


def _run_json(folder, cpu_s, wall_s, attempts):
    folder.mkdir(parents=True)
    (folder / "run.json").write_text(
        json.dumps(
            {
                "status": "ok",
                "cpu_s": cpu_s,
                "wall_s": wall_s,
                "attempts": [{"started": a, "finished": b} for a, b in attempts],
            }
        )
    )


@pytest.fixture
def resumed(tmp_path):
    """A campaign killed after 1 h, stopped 2 h, resumed for 30 min to the end; two points."""
    ws = tmp_path / "ws"
    ws.mkdir()
    start = {"cores": 2, "planned": 2, "store_done": 0, "predicted": {"cpu_h": 1.5, "wall_h": 0.9}}
    lines = [
        _line("start", "2026-12-25T00:00:00+00:00", load=[0.1, 0.1, 0.1], **start),
        _line("points", "2026-12-25T00:00:05+00:00", stage=1, points=[{"name": "a", "digest": "aaa", "np": 1}]),
        _line("load", "2026-12-25T00:30:00+00:00", load=[2.0, 2.0, 2.0]),
        _line("load", "2026-12-25T01:00:00+00:00", load=[3.0, 2.0, 2.0]),  # then kill -9: no end line
        _line("start", "2026-12-25T03:00:00+00:00", load=[1.0, 1.0, 1.0], **{**start, "store_done": 0}),
        _line(
            "points",
            "2026-12-25T03:00:05+00:00",
            stage=1,
            points=[{"name": "a", "digest": "aaa", "np": 1}, {"name": "b", "digest": "bbb", "np": 2}],
        ),
        _line(
            "end",
            "2026-12-25T03:30:00+00:00",
            load=[2.0, 1.0, 1.0],
            status=0,
            summary="physics: 3 pass",
            verdicts={"pass": 3, "fail": 0, "undecided": 0},
        ),
    ]
    (ws / timing.TIMING_LOG).write_text("\n".join(lines) + "\n")
    _run_json(ws / "aaa", 4000.0, 4100.0, [("t0", "t1"), ("t2", "t3")])
    _run_json(ws / "bbb", 1400.0, 800.0, [("t4", "t5")])
    return ws


def test_a_resumed_campaign_counts_its_sessions_and_not_the_stop(resumed):
    s = summarise(resumed)
    assert [x["wall_s"] for x in s["sessions"]] == [3600.0, 1800.0]
    assert [x["ended"] for x in s["sessions"]] == [False, True] and s["killed_sessions"] == 1
    assert s["wall_h"] == pytest.approx(1.5) and s["stopped_h"] == pytest.approx(2.0) and s["resumed"]
    assert s["cpu_h"] == pytest.approx(5400.0 / 3600.0)  # each folder once, its attempts summed by its record
    assert {p["name"]: (p["attempts"], p["np"]) for p in s["points"]} == {"a": (2, 1), "b": (1, 2)}
    assert s["load1"]["max"] == 3.0 and s["load1"]["samples"] == 5
    assert s["from_empty_store"] and s["complete"] and s["cores"] == 2
    entry = timing_entry(s, "benchmarks/results/x.md")
    assert entry["wall_h"] == pytest.approx(1.5) and entry["resumed"] and entry["source"].endswith("x.md")


def test_the_report_gets_a_time_only_for_a_whole_campaign_from_an_empty_store(resumed):
    s = summarise(resumed)
    assert timing_entry({**s, "from_empty_store": False}, "x") is None  # the store had points: not end to end
    assert timing_entry({**s, "complete": False}, "x") is None  # a claim left undecided
    assert timing_entry({}, "x") is None


def test_the_summary_is_written_as_json_and_a_page(resumed):
    write_summary(resumed)
    data = json.loads((resumed / timing.SUMMARY_FILE).read_text())
    assert data["wall_h"] == pytest.approx(1.5)
    page = (resumed / timing.SUMMARY_MD).read_text()
    assert "1.50 CPU h, 1.50 h wall" in page and "stopped between them 2.00 h (not counted)" in page
    assert "no (killed; to its last line)" in page and "| b | 2 | ok | 1 | 0.39 |" in page


def test_a_cut_line_is_skipped_with_a_warning(resumed, caplog):
    with open(resumed / timing.TIMING_LOG, "a") as f:
        f.write('{"event": "lo')
    with caplog.at_level(logging.WARNING):
        assert summarise(resumed)["wall_h"] == pytest.approx(1.5)
    assert "not a JSON line" in caplog.text


def test_a_session_logs_its_load_and_its_end_even_when_it_raises(tmp_path, monkeypatch):
    monkeypatch.setattr(timing, "LOAD_EVERY_S", 0.05)
    log = TimingLog(tmp_path / "ws")
    with pytest.raises(KeyboardInterrupt):
        with log.session(cores=2, store_done=0, planned=1):
            import time

            time.sleep(0.3)
            raise KeyboardInterrupt
    events = [x["event"] for x in log.read()]
    assert events[0] == "start" and events[-1] == "end" and "load" in events
    end = log.read()[-1]
    assert end["status"] == "raised" and end["error"] == "KeyboardInterrupt"
    with log.session(cores=2, store_done=1, planned=1) as end:
        end.update(status=0, verdicts={"undecided": 0})
    s = summarise(tmp_path / "ws")
    assert len(s["sessions"]) == 2 and all(x["ended"] for x in s["sessions"])
    assert s["complete"] and s["from_empty_store"]  # the first session's store decides (later ones see its points)
    assert summarise(tmp_path / "none") == {}


def test_two_calls_at_once_keep_their_own_sessions_and_count_their_overlap_once(tmp_path):
    ws = tmp_path / "ws"
    ws.mkdir()
    lines = [
        _line("start", "2026-12-25T00:00:00+00:00", pid=1, store_done=0, load=[1.0, 1.0, 1.0]),
        _line("start", "2026-12-25T00:30:00+00:00", pid=2, store_done=0, load=[2.0, 1.0, 1.0]),
        _line("end", "2026-12-25T01:00:00+00:00", pid=1, status=0, verdicts={"undecided": 1}),
        _line("load", "2026-12-25T01:10:00+00:00", pid=2, load=[1.0, 1.0, 1.0]),
        _line("end", "2026-12-25T01:30:00+00:00", pid=2, status=0, verdicts={"undecided": 0}),
    ]
    (ws / timing.TIMING_LOG).write_text("\n".join(lines) + "\n")
    s = summarise(ws)
    assert [x["wall_s"] for x in s["sessions"]] == [3600.0, 3600.0] and all(x["ended"] for x in s["sessions"])
    assert s["wall_h"] == pytest.approx(1.5) and s["stopped_h"] == pytest.approx(0.0)
    assert s["complete"]  # the last end line to be written decides
