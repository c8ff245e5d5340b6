"""The results store's generic parts (liggghts_drum/campaign/store.py): figures published, done rule."""

import json
from pathlib import Path

from liggghts_drum.campaign.store import figure_files, publish, read_point
from liggghts_drum.scene import dumps_toml, load

SMALL = load(Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes" / "small.toml")


def fake_run(folder: Path, scene, *, theta=22.6, svg=True) -> Path:
    """A finished, analysed run folder (run.json ok, analysis/summary.json, profile, one figure)."""
    (folder / "analysis").mkdir(parents=True)
    (folder / "scene.toml").write_text(dumps_toml(scene))
    run = {"status": "ok", "engine": "liggghts", "np": 1, "cpu_s": 12.5, "wall_s": 13.0, "particle_steps": 1e8}
    run |= {"host": "secret-host", "user": "me", "command": [str(folder.resolve() / "in.liggghts")]}
    (folder / "run.json").write_text(json.dumps(run))
    summary = {
        "angle_of_repose_deg": theta,
        "inputs": {"dumps": f"9 files {folder.resolve()}/dumps/dump.*.txt"},
        "wall": {"velocity_ratio": 0.5, "velocity_ratio_err": 0.01, "velocity_ratio_rigid": 0.97},
    }
    (folder / "analysis" / "summary.json").write_text(json.dumps(summary))
    (folder / "analysis" / "profile.csv").write_text("r_m,v_t_mps\n0.01,0.1\n")
    (folder / "analysis" / "fig3_tvp.png").write_bytes(b"\x89PNG fake")
    if svg:
        (folder / "analysis" / "fig3_tvp.svg").write_text("<svg xmlns='http://www.w3.org/2000/svg'/>")
    (folder / "analysis" / "timeseries.png").write_bytes(b"\x89PNG fake")  # a PNG without its SVG
    return folder


def test_the_svg_beside_each_png_is_published(tmp_path):
    run = fake_run(tmp_path / "run", SMALL)
    assert [p.name for p in figure_files(run / "analysis")] == ["fig3_tvp.png", "fig3_tvp.svg", "timeseries.png"]
    dest = publish(run, tmp_path / "store", "small", paper_scene=SMALL)
    assert sorted(p.name for p in (dest / "figures").iterdir()) == ["fig3_tvp.png", "fig3_tvp.svg", "timeseries.png"]
    assert (dest / "figures" / "fig3_tvp.svg").read_text() == (run / "analysis" / "fig3_tvp.svg").read_text()
    assert read_point(dest).digest == SMALL.digest()


def test_publishing_publishes_a_point_the_moment_it_is_done_and_the_rest_at_the_end(tmp_path):
    import time

    from liggghts_drum.campaign.store import Finished, publishing

    first, second = tmp_path / "a", tmp_path / "b"
    todo = [Finished("a", first, SMALL), Finished("b", second, SMALL)]
    with publishing(lambda: todo, tmp_path / "store", poll_s=0.02) as published:
        fake_run(first, SMALL)
        for _ in range(200):  # the watcher publishes it while the block still runs
            if published:
                break
            time.sleep(0.02)
        assert published == {"a"} and read_point(tmp_path / "store" / "a").digest == SMALL.digest()
        # built aside and moved in whole, still running: the watcher never sees it finished before
        # the test says so (writing it in place raced the 20 ms poll on a loaded machine)
        fake_run(tmp_path / "b.tmp", SMALL, theta=30.0)
        (tmp_path / "b.tmp" / "run.json").write_text('{"status": "running"}')
        (tmp_path / "b.tmp").rename(second)  # not finished: waits
        time.sleep(0.1)
        assert published == {"a"}
        (second / "run.json").write_text('{"status": "ok"}')
        before = (tmp_path / "store" / "a" / "record.json").stat().st_mtime_ns
    assert published == {"a", "b"}  # at the latest when the block ends
    assert read_point(tmp_path / "store" / "b").summary["angle_of_repose_deg"] == 30.0
    assert (tmp_path / "store" / "a" / "record.json").stat().st_mtime_ns == before  # published once


def test_a_point_published_with_another_model_is_published_again(tmp_path):
    """The done rule is scene digest *and* model (name, settings): same scene, other model → replaced."""
    from liggghts_drum.campaign.store import Finished, publish_finished

    run = fake_run(tmp_path / "run", SMALL)
    slice_model = {"name": "slice_10dp+dt_1/10", "params": {"drum.length_m": 0.03}}
    publish(run, tmp_path / "store", "small", paper_scene=SMALL)  # as written
    same = publish_finished([Finished("small", run, SMALL)], tmp_path / "store", set())
    assert same == []  # as written, same scene: done
    other = publish_finished([Finished("small", run, SMALL, model=slice_model)], tmp_path / "store", set())
    assert other == ["small"]
    assert read_point(tmp_path / "store" / "small").model["name"] == "slice_10dp+dt_1/10"


def test_the_along_the_arc_table_is_published_beside_the_profile_when_there_is_one(tmp_path):
    from liggghts_drum.campaign.store import TABLES, as_run_folder

    assert TABLES == ("wall_arc.csv",)
    with_arc = fake_run(tmp_path / "new", SMALL)
    (with_arc / "analysis" / "wall_arc.csv").write_text("phi_lo_deg,phi_hi_deg,phi_deg\n-5,0,-2.5\n")
    dest = publish(with_arc, tmp_path / "store", "new", paper_scene=SMALL)
    assert (dest / "wall_arc.csv").read_text() == (with_arc / "analysis" / "wall_arc.csv").read_text()
    pub = read_point(dest)
    assert pub.wall_arc == dest / "wall_arc.csv" and pub.tables == {"wall_arc.csv": dest / "wall_arc.csv"}
    assert (as_run_folder(pub, tmp_path / "view") / "analysis" / "wall_arc.csv").exists()

    old = publish(fake_run(tmp_path / "old", SMALL), tmp_path / "store", "old", paper_scene=SMALL)  # older analysis
    assert not (old / "wall_arc.csv").exists() and (old / "profile.csv").exists()
    assert read_point(old).wall_arc is None and read_point(old).tables == {}
