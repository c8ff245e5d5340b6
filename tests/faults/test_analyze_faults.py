"""Faults in the dumps given to ``python -m liggghts_drum analyze``: mixed runs, empty input, a drum
too small, corrupt, cut and unreadable files.

Each is refused with exit status 2 and one line on stderr, ``error: …``, naming the file and line
(or the key and value), and no traceback; nothing is written. Synthetic dumps, no LIGGGHTS.
"""

import gzip
import json

import numpy as np
import pytest

from liggghts_drum.analysis.synthetic import rigid_beds, write_bed_dump
from liggghts_drum.frames import write_dump

BOX = [[-0.05, 0.05], [-0.05, 0.05], [-0.015, 0.015]]


def _per_step(folder, steps, seed=0):
    folder.mkdir(parents=True, exist_ok=True)
    make = rigid_beds(seed, 300)
    for s in steps:
        write_bed_dump(folder / f"dump.{s}.txt", 1, make, step0=s)
    return [str(folder / f"dump.{s}.txt") for s in steps]


def mixed_steps(tmp):
    return _per_step(tmp / "a", [0, 1000, 2000]) + _per_step(tmp / "b", [0, 1000], seed=1), "goes back from step"


def two_run_folders(tmp):
    for name in ("r1", "r2"):
        (tmp / name).mkdir()
        (tmp / name / "run.json").write_text(json.dumps({"status": "ok", "scene_digest": name * 8}))
    files = _per_step(tmp / "r1" / "dumps", [0, 1000]) + _per_step(tmp / "r2" / "dumps", [2000, 3000], seed=1)
    return files, "the dumps of one run"


def corrupt_number(tmp):
    p = tmp / "d.txt"
    write_bed_dump(p, 2, rigid_beds(0, 300))
    lines = p.read_text().splitlines(keepends=True)
    row = lines[20].split(" ")
    row[3] = "0.0x1"  # y of an atom row
    lines[20] = " ".join(row)
    p.write_text("".join(lines))
    return [str(p)], "d.txt:21: corrupt atom row"


def missing_column(tmp):
    write_dump(tmp / "d.txt", 0, {"id": [1], "x": [0.0], "y": [-0.03], "z": [0.0], "vx": [0.0]}, BOX)
    return [str(tmp / "d.txt")], "d.txt:9: dump lacks column(s)"


def not_gzip(tmp):
    (tmp / "d.txt.gz").write_bytes(b"ITEM: TIMESTEP\n0\n")
    return [str(tmp / "d.txt.gz")], "d.txt.gz:1: not a valid gzip file"


def cut_gzip(tmp):
    p = tmp / "d.txt"
    write_bed_dump(p, 30, rigid_beds(0, 300))
    data = gzip.compress(p.read_bytes())
    (tmp / "cut.txt.gz").write_bytes(data[: len(data) // 2])
    return [str(tmp / "cut.txt.gz")], "the compressed stream ends here"


def a_folder(tmp):
    """An empty folder: a folder stands for its dumps (frames.dump_files), and this one has none."""
    (tmp / "dumps").mkdir()
    return [str(tmp / "dumps")], "no dump file in folder"


def drum_too_small(tmp):
    return _per_step(tmp, [0, 1000]) + [
        "--drum-diameter-m",
        "0.08",
    ], "drum_diameter_m: 0.08 — a diameter the particles fit in"


def nothing_usable(tmp):
    (tmp / "empty.txt").write_bytes(b"")
    write_dump(tmp / "zero.txt", 0, {k: np.zeros(0) for k in ("x", "y", "z", "vx", "vy", "vz")}, BOX)
    return [str(tmp / "empty.txt"), str(tmp / "zero.txt")], "complete frame with atoms"


def output_is_a_file(tmp):
    (tmp / "out").write_text("")
    return _per_step(tmp, [0, 1000]), "-o: "


CASES = [
    mixed_steps,
    two_run_folders,
    corrupt_number,
    missing_column,
    not_gzip,
    cut_gzip,
    a_folder,
    drum_too_small,
    nothing_usable,
    output_is_a_file,
]


def _args(tmp_path, case):
    args, expect = case(tmp_path)
    return [
        "analyze",
        *map(str, args),
        "-o",
        str(tmp_path / "out"),
        "--rpm",
        "10",
        "--no-plots",
        *([] if "--drum-diameter-m" in args else ["--drum-diameter-m", "0.1"]),
    ], expect


def _assert_refused(status, stderr, expect, tmp_path):
    lines = stderr.strip().splitlines()
    assert status == 2, stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), stderr
    assert expect in lines[0], lines[0]
    assert "Traceback" not in stderr
    assert not (tmp_path / "out").is_dir()  # nothing written for refused input


@pytest.mark.parametrize("case", CASES, ids=[c.__name__ for c in CASES])
def test_bad_dumps_exit_2_with_one_error_line(tmp_path, capsys, case):
    """The command line's own entry point, in this process (an escaping exception fails the test)."""
    from liggghts_drum.cli import main

    argv, expect = _args(tmp_path, case)
    status = main(argv)
    _assert_refused(status, capsys.readouterr().err, expect, tmp_path)


@pytest.mark.parametrize("case", [mixed_steps, cut_gzip], ids=["mixed_steps", "cut_gzip"])
def test_bad_dumps_exit_2_as_a_process(runs, tmp_path, case):
    argv, expect = _args(tmp_path, case)
    r = runs.run(*argv, timeout=120)
    _assert_refused(r.returncode, r.stderr, expect, tmp_path)


def test_empty_file_and_zero_atom_frame_are_reported_not_fatal(runs, tmp_path):
    files = _per_step(tmp_path, [0, 1000, 3000, 4000])
    (tmp_path / "dump.2000.txt").write_bytes(b"")
    write_dump(tmp_path / "dump.5000.txt", 5000, {k: np.zeros(0) for k in ("x", "y", "z", "vx", "vy", "vz")}, BOX)
    r = runs.run(
        "analyze",
        *files,
        tmp_path / "dump.2000.txt",
        tmp_path / "dump.5000.txt",
        "-o",
        tmp_path / "out",
        "--rpm",
        "10",
        "--drum-diameter-m",
        "0.1",
        "--no-plots",
        "--allow-unsteady",
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "skipped 1 file(s) without a frame, 1 zero-atom frame(s)" in r.stdout
    assert "hold no complete frame" in r.stderr and "zero atoms skipped" in r.stderr
    screen = json.loads((tmp_path / "out" / "summary.json").read_text())["dump_screen"]
    assert screen["n_files_without_frames"] == 1 and screen["n_zero_atom_frames"] == 1
    assert screen["n_frames_used"] == 4
