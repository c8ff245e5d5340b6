"""A user's own evidence, end to end on the real binary (issue 21 § 2).

``tradeoff --design family SCENE --publish DIR`` on a short 60 mm drum with end caps writes a study
that carries the scene's groups; the next ``run --studies DIR --accuracy ... --dry-run`` reads it as
evidence of this kind and size (it names the study), writes nothing, and a broken study there is a
one-line error, exit 2. About 15 s of LIGGGHTS on two cores (the drum at 30 rpm).
"""

import json
import sys

import pytest
import tomli_w
from proc import run

from liggghts_drum import groups
from liggghts_drum.scene import load

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]


def _scene_file(root, tmp_path):
    scene = load(root / "reference" / "third2010" / "scenes" / "small.toml").replace(
        **{
            "name": "mydrum",
            "drum.end_caps": "flat",
            "drum.length_m": 0.08,  # 20 d_p: the 10 d_p slice is half the drum
            "particles.count": None,
            "particles.fill_level": 0.25,
            "drum.rpm": 30.0,  # a third of 10 rpm's steps; Fr = 0.03, the same bed as at 10 rpm
            "run.revolutions": 0.4,
            "run.settle_s": 0.15,
            "run.dump_interval_s": 0.007,
            "run.restart_interval_s": 0.5,
        }
    )
    f = tmp_path / "mydrum.toml"
    f.write_text(tomli_w.dumps(scene.to_dict()))
    return f, scene


@pytest.fixture(scope="module")
def published(tmp_path_factory, request):
    tmp = tmp_path_factory.mktemp("userstudy")
    f, scene = _scene_file(request.config.rootpath, tmp)
    studies = tmp / "studies"
    run(
        [sys.executable, "-m", "liggghts_drum", "tradeoff", f, "--design", "family", "-o", tmp / "ws", "-j", "2"]
        + ["--publish", studies / "mydrum_family", "-q"],
        files=[studies / "mydrum_family" / "tradeoff.json"],
        timeout=900,
    )
    return tmp, f, scene, studies


def test_the_published_study_carries_its_groups(published):
    _, _, scene, studies = published
    study = json.loads((studies / "mydrum_family" / "tradeoff.json").read_text())
    assert study["design"] == "family" and "transfer_role" not in study
    assert study["groups"] == pytest.approx(groups.of_scene(scene))
    ref = next(r for r in study["rows"] if r["knob"] == "reference")
    assert ref["status"] == "done" and ref["cpu_s"] > 0


def test_the_next_run_reads_it_and_dry_run_writes_nothing(published):
    tmp, f, _, studies = published
    out = tmp / "never"
    res = run(
        [sys.executable, "-m", "liggghts_drum", "run", f, "-o", out, "--accuracy", "wall=0.05,theta_deg=1.5"]
        + ["--studies", studies, "--dry-run"]
    )
    assert "mydrum_family" in res.stdout, res.stdout  # chosen or rejected, the user's study is the evidence
    assert "as written: ~" in res.stdout and "CPU h" in res.stdout
    assert not out.exists()
    # the same through the environment variable
    env_res = run(
        [sys.executable, "-m", "liggghts_drum", "run", f, "-o", out, "--accuracy", "wall=0.05", "--dry-run"],
        env={**__import__("os").environ, "LIGGGHTS_DRUM_STUDIES": str(studies)},
    )
    assert "mydrum_family" in env_res.stdout


def test_a_broken_study_in_the_folder_is_one_line_exit_2(published, tmp_path):
    _, f, _, _ = published
    bad = tmp_path / "bad" / "x"
    bad.mkdir(parents=True)
    (bad / "tradeoff.json").write_text('{"rows": ')
    res = run(
        [sys.executable, "-m", "liggghts_drum", "run", f, "-o", tmp_path / "o", "--accuracy", "wall=0.05"]
        + ["--studies", tmp_path / "bad"],
        ok=(2,),
    )
    assert (
        res.stderr.count("\n") == 1
        and res.stderr.startswith("error: tradeoff study:")
        and "Traceback" not in res.stderr
    )
    assert not (tmp_path / "o").exists()
