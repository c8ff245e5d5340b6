"""Output intervals and step counts checked against the run and LIGGGHTS' 32-bit step counts before
launch: exit 2 through the CLI with one ``error:`` line, or an interval longer than the run clamped
with a note."""

from pathlib import Path

import pytest
import tomli_w

from liggghts_drum.cli import main
from liggghts_drum.scene import MAX_STEPS, derive, from_dict, interval_notes, load

SMALL = Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes" / "small.toml"


def small(**run) -> dict:
    data = load(SMALL).to_dict()
    data["run"].update(run)
    return data


def render_exit(tmp_path: Path, data: dict, capsys) -> tuple[int, str]:
    scene = tmp_path / "scene.toml"
    scene.write_text(tomli_w.dumps(data))
    code = main(["render", str(scene), "-o", str(tmp_path / "out")])
    return code, capsys.readouterr().err


@pytest.mark.parametrize(
    "run, key, says",
    [
        ({"restart_interval_s": 2e-5}, "run.restart_interval_s", "at least 100 steps apart"),  # a restart every step
        ({"restart_interval_s": 0.001}, "run.restart_interval_s", "at most 1000 in a run"),  # 900 steps, 1000 files
        ({"settle_s": 1e6}, "run.settle_s", "32-bit"),
        ({"revolutions": 1e6}, "run.revolutions", "32-bit"),
        ({"thermo_interval_steps": 2**31}, "run.thermo_interval_steps", "32-bit"),
    ],
)
def test_intervals_and_step_counts_that_cannot_run_exit_2_with_one_line(tmp_path, capsys, run, key, says):
    code, err = render_exit(tmp_path, small(**run), capsys)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"error: {key}: ") and says in lines[0]
    assert not (tmp_path / "out").exists()


def test_the_largest_step_count_liggghts_reads_is_accepted():
    scene = from_dict(small())
    d = derive(scene)
    revs = (MAX_STEPS - d.settle_steps) * d.dt_s * abs(scene.drum.rpm) / 60.0 * 0.999
    assert derive(from_dict(small(revolutions=revs, restart_interval_s=1e5))).total_steps <= MAX_STEPS
    assert from_dict(small(thermo_interval_steps=MAX_STEPS)).run.thermo_interval_steps == MAX_STEPS


def test_intervals_longer_than_the_run_are_clamped_with_a_note(tmp_path, capsys):
    data = small(dump_interval_s=1e9, restart_interval_s=1e12, thermo_interval_steps=10**8)
    d = derive(from_dict(data))
    assert d.dump_every_steps == d.restart_every_steps == d.total_steps  # one frame, one restart at the end
    code, err = render_exit(tmp_path, data, capsys)
    assert code == 0
    notes = [ln for ln in err.splitlines() if ln.startswith("note: ")]
    assert len(notes) == 3 and "run.dump_interval_s" in notes[0] and "clamped" in notes[0]
    from liggghts_drum.deck.render import DECK

    deck = (tmp_path / "out" / DECK).read_text()
    assert f"restart         {d.total_steps} restart" in deck
    assert f"custom {d.total_steps} dumps/dump" in deck


def test_shipped_scenes_have_no_notes():
    for f in sorted(SMALL.parent.glob("*.toml")):
        assert interval_notes(load(f)) == [], f.name


@pytest.mark.parametrize(
    "section, key, value, name, says",
    [
        ("run", "gravity_mps2", 1e300, "run.gravity_mps2", "at most"),  # finite, accepted before: the bed sinks
        ("run", "gravity_mps2", 2e3, "run.gravity_mps2", "at most"),
        ("contact", "kn_npm", 1.0, "contact.kn_npm", "at least"),  # as soft as the bed's weight overlaps 8 d
    ],
)
def test_a_bed_whose_weight_would_overlap_its_contacts_by_a_tenth_of_d_exits_2(
    tmp_path, capsys, section, key, value, name, says
):
    data = small()
    data[section][key] = value
    code, err = render_exit(tmp_path, data, capsys)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"error: {name}: ") and says in lines[0]


def test_the_static_overlap_of_the_paper_bed_is_its_weight_over_the_spring():
    # rho phi g D d_max / k_n for the paper's base bed: 2500 * 0.545 * 9.81 * 0.1 * 0.00315 / 2000
    from liggghts_drum.data import scene_file
    from liggghts_drum.scene import MAX_STATIC_OVERLAP, static_overlap

    base = load(scene_file("base"))
    d = derive(base)
    expected = 2500.0 * d.packing_fraction * 9.81 * 0.1 * d.d_max_m / d.kn_pair_npm
    assert static_overlap(base, d) == pytest.approx(expected, rel=1e-12)
    assert 1e-3 < static_overlap(base, d) < MAX_STATIC_OVERLAP / 10
