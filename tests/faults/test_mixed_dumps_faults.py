"""Class: ``analyze`` must not average the dumps of two runs (issue 24 § 1).

Loose dumps (copied out of their run folders) carry their run's identity in their box and atoms:
the box and boundary flags, the atom count, the atom ids and each atom's radius and mass. Two runs'
dumps interleaved by step (another drum, 300 and 290 atoms, two size distributions, other ids) are
refused with exit status 2 and one line
``error: dump: …`` naming the two frames (:class:`liggghts_drum.analysis.base.FrameScreen`, the
one owner of "the frames of one run"). Dumps inside a run folder must be analysed with the drum of
its scene: another ``--rpm`` or ``--drum-diameter-m`` is refused the same way. One run's frames in
any row order, or in text and binary at once, pass. Synthetic dumps, no LIGGGHTS.
"""

import json

import numpy as np
import pytest
from faultkit import SMALL

from liggghts_drum.analysis import analyze
from liggghts_drum.analysis.synthetic import rigid_beds, write_bed_dump
from liggghts_drum.errors import InputError
from liggghts_drum.frames import iter_frames, write_dump
from liggghts_drum.frames.binary import write_columns_file
from liggghts_drum.scene import load, write_identity


def _dump(path, step, n=300, seed=0, radius=0.0015, shuffle=False, ids=None):
    bed = rigid_beds(seed, n)(0)
    if radius is not None and not np.isscalar(radius):
        bed["radius"] = np.asarray(radius, dtype=float)
    elif radius is not None:
        bed["radius"] = np.full(n, radius)
    write_bed_dump(path, 1, lambda k: bed, step0=step)
    if shuffle or ids is not None:  # rewrite with the rows in another order, or other ids
        (fr,) = iter_frames(path)
        cols = dict(fr.columns)
        if ids is not None:
            cols["id"] = np.asarray(ids)
        if shuffle:
            order = np.random.default_rng(step).permutation(n)
            cols = {k: v[order] for k, v in cols.items()}
        write_dump(path, step, cols, fr.box, boundary=fr.boundary, float_format="%.8g")
    return str(path)


def _analyze(files, tmp_path, **kw):
    kw.setdefault("rpm", 10.0)
    kw.setdefault("drum_diameter_m", 0.1)
    return analyze(files, tmp_path / "out", require_steady=False, min_frames=3, n_blocks=2, **kw)


def _cli(argv, capsys):
    from liggghts_drum.cli import main

    status = main(argv)
    return status, capsys.readouterr().err


def interleaved_counts(tmp):
    """Run A (300 atoms) at even thousands, run B (290) at odd: steps increase, atoms do not stay."""
    files = [_dump(tmp / f"dump.{s}.txt", s, n=300 if s % 2000 == 0 else 290) for s in range(0, 6000, 1000)]
    return files, "step 1000", "has 290 atoms, step 0", "300"


def other_radii(tmp):
    """Same count and ids, another size distribution (e.g. a run with the other seed or d_p)."""
    r = np.random.default_rng(5).uniform(0.0012, 0.0018, 300)
    files = [_dump(tmp / f"dump.{s}.txt", s, radius=r if s >= 3000 else 0.0015) for s in range(0, 6000, 1000)]
    return files, "step 3000", "radius", "for atom id 1, step 2000"


def other_ids(tmp):
    files = [
        _dump(tmp / f"dump.{s}.txt", s, ids=np.arange(1, 301) + (1000 if s >= 2000 else 0))
        for s in range(0, 5000, 1000)
    ]
    return files, "step 2000", "atom id 1001", "id 1 in its place"


def other_drum(tmp):
    """The same atoms in another drum: the box of each run is fixed (here 0.1 m, then a 0.12 m drum's)."""
    files = [_dump(tmp / f"dump.{s}.txt", s) for s in range(0, 3000, 1000)]
    bed = rigid_beds(0, 300)(0)
    write_bed_dump(tmp / "dump.3000.txt", 1, lambda k: bed, step0=3000, radius_m=0.06)
    return files + [str(tmp / "dump.3000.txt")], "step 3000", "has box [[-0.06, 0.06]", "box [[-0.05, 0.05]"


CASES = [interleaved_counts, other_radii, other_ids, other_drum]


@pytest.mark.parametrize("case", CASES, ids=[c.__name__ for c in CASES])
def test_two_runs_interleaved_by_step_are_refused_naming_both_frames(tmp_path, capsys, case):
    files, *expect = case(tmp_path)
    status, err = _cli(
        [
            "analyze",
            str(tmp_path),
            "-o",
            str(tmp_path / "out"),
            "--rpm",
            "10",
            "--drum-diameter-m",
            "0.1",
            "--no-plots",
        ],
        capsys,
    )
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and lines[0].startswith("error: dump: "), err
    for text in expect:
        assert text in lines[0], lines[0]
    # both frames are named by file and line
    step_b = int(expect[0].split()[1])
    assert f"dump.{step_b}.txt:1" in lines[0] and "dumps of more than one run mixed" in lines[0]
    assert "Traceback" not in err and not (tmp_path / "out").exists()


def test_one_run_in_any_row_order_passes(tmp_path):
    """LIGGGHTS on several ranks writes the rows in another order each frame: matched by id."""
    r = np.random.default_rng(5).uniform(0.0012, 0.0018, 300)
    files = [_dump(tmp_path / f"dump.{s}.txt", s, radius=r, shuffle=s > 0) for s in range(0, 5000, 1000)]
    s = _analyze(files, tmp_path)
    assert s["dump_screen"]["n_frames_used"] == 5


def test_one_run_in_text_and_binary_passes_and_rounding_is_not_a_new_run(tmp_path):
    """The same frames once with 6 digits (LIGGGHTS' %g) and once in binary (17 digits) are one run."""
    r = np.random.default_rng(5).uniform(0.0012, 0.0018, 300)
    files = []
    for s in range(0, 4000, 1000):
        p = tmp_path / f"dump.{s}.txt"
        _dump(p, s, radius=r)
        (fr,) = iter_frames(p)
        if s % 2000:
            p.unlink()
            p = tmp_path / f"dump.{s}.bin"
            write_dump(p, s, fr.columns, fr.box, boundary=fr.boundary)
        else:
            write_dump(p, s, fr.columns, fr.box, boundary=fr.boundary)  # "%g": 6 significant digits
        files.append(str(p))
    write_columns_file(tmp_path, list(fr.columns))
    assert _analyze(files, tmp_path)["dump_screen"]["n_frames_used"] == 4


def test_dumps_without_ids_are_compared_by_their_radii(tmp_path):
    box = [[-0.05, 0.05], [-0.05, 0.05], [-0.015, 0.015]]
    files = []
    for s, rad in ((0, 0.0015), (1000, 0.0015), (2000, 0.002)):
        bed = rigid_beds(0, 300)(0)
        cols = {k: bed[k] for k in ("x", "y", "z", "vx", "vy", "vz")} | {"radius": np.full(300, rad)}
        write_dump(tmp_path / f"d{s}.txt", s, cols, box, boundary=("ff", "ff", "pp"))
        files.append(str(tmp_path / f"d{s}.txt"))
    with pytest.raises(InputError, match=r"step 2000 \(.*d2000\.txt:1\) has radius 0\.002 for an atom"):
        _analyze(files, tmp_path)


def test_zero_atom_frames_between_are_no_change_of_atoms(tmp_path):
    files = [_dump(tmp_path / f"dump.{s}.txt", s) for s in range(0, 4000, 1000)]
    box = [[-0.05, 0.05], [-0.05, 0.05], [-0.015, 0.015]]
    write_dump(tmp_path / "dump.4000.txt", 4000, {k: np.zeros(0) for k in ("id", "x", "y", "z", "vx", "vy", "vz")}, box)
    files += [str(tmp_path / "dump.4000.txt"), _dump(tmp_path / "dump.5000.txt", 5000)]
    assert _analyze(files, tmp_path)["dump_screen"]["n_zero_atom_frames"] == 1


# ----------------------------------------------------------------------------- the run folder's drum


def _run_folder(tmp_path, **overrides):
    folder = tmp_path / "run"
    folder.mkdir()
    scene = load(SMALL).replace(**{"drum.diameter_m": 0.1, **overrides})
    write_identity(folder, scene)
    (folder / "run.json").write_text(json.dumps({"status": "ok", "scene_digest": scene.digest()}))
    (folder / "dumps").mkdir()
    return folder, [_dump(folder / "dumps" / f"dump.{s}.txt", s) for s in range(0, 4000, 1000)]


@pytest.mark.parametrize(
    "option, value, expect",
    [
        ("--rpm", "20", "rpm: 20.0 — the run's own, 10.0 (drum.rpm in "),
        ("--rpm", "-10", "rpm: -10.0 — the run's own, 10.0"),
        ("--drum-diameter-m", "0.12", "drum_diameter_m: 0.12 — the run's own, 0.1 (drum.diameter_m in "),
    ],
)
def test_a_drum_other_than_the_run_folders_scene_is_refused(tmp_path, capsys, option, value, expect):
    folder, _ = _run_folder(tmp_path)
    args = {"--rpm": "10", "--drum-diameter-m": "0.1", option: value}
    argv = ["analyze", str(folder / "dumps"), "-o", str(tmp_path / "out"), "--no-plots"]
    status, err = _cli([*argv, *[x for kv in args.items() for x in kv]], capsys)
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and expect in lines[0], err
    assert str(folder / "scene.toml") in lines[0] or str((folder / "scene.toml").resolve()) in lines[0]
    assert not (tmp_path / "out").exists()


def test_the_run_folders_own_drum_passes(tmp_path):
    folder, files = _run_folder(tmp_path)
    s = _analyze(files, tmp_path, rpm=10.0, drum_diameter_m=0.100)
    assert s["dump_screen"]["run_folder"] == str(folder.resolve())
