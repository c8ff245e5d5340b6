"""``analyze`` refuses to mix runs and reports every dump problem (issue 13, item 5).

Small synthetic dumps in tmp_path: dumps of two runs (steps repeating or going back, two run
folders, a run folder and loose dumps), empty files and zero-atom frames, a drum the particles do
not fit in, and corrupt, cut or unreadable files. Each refusal is an InputError (exit status 2).
"""

import gzip
import json
import logging
import math
from pathlib import Path

import numpy as np
import pytest

from liggghts_drum.analysis import analyze
from liggghts_drum.analysis.synthetic import rigid_beds, rigid_fields, segment_bed, write_bed_dump
from liggghts_drum.errors import InputError
from liggghts_drum.frames import DumpError, write_dump
from liggghts_drum.scene import load, write_identity

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "reference" / "third2010" / "scenes" / "small.toml"
RPM = 10.0
OM = RPM * 2 * math.pi / 60
R = 0.05
BOX = [[-R, R], [-R, R], [-0.015, 0.015]]


def dumps(folder, steps, seed=0, n=600):
    """One file per frame, ``dump.<step>.txt``, as LIGGGHTS writes them; returns the paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    make = rigid_beds(seed, n)
    out = []
    for s in steps:
        p = folder / f"dump.{s}.txt"
        write_bed_dump(p, 1, make, step0=s)
        out.append(p)
    return out


def run(paths, tmp_path, **kw):
    kw.setdefault("rpm", RPM)
    kw.setdefault("drum_diameter_m", 2 * R)
    return analyze(paths, tmp_path / "out", require_steady=False, min_frames=3, n_blocks=2, **kw)


# ----------------------------------------------------------------------------- one run


def test_steps_repeating_across_files_are_refused_naming_both(tmp_path):
    a = dumps(tmp_path / "a", [0, 1000, 2000])
    b = dumps(tmp_path / "b", [2000, 3000], seed=1)
    with pytest.raises(InputError) as e:
        run(a + b, tmp_path)
    msg = str(e.value)
    assert e.value.key == "dump" and "repeats step 2000" in msg and str(a[-1]) in msg
    assert str(b[0]) in msg and "of more than one run" in msg
    assert not (tmp_path / "out").exists()  # refused before anything is written


def test_steps_going_back_across_files_are_refused(tmp_path):
    a = dumps(tmp_path / "a", [0, 1000, 2000])
    b = dumps(tmp_path / "b", [0, 1000], seed=1)
    with pytest.raises(InputError, match=r"step 0 \(.*b/dump\.0\.txt:1\) goes back from step 2000"):
        run(a + b, tmp_path)


def test_steps_going_back_in_one_file_are_refused(tmp_path):
    p = tmp_path / "cat.txt"
    write_bed_dump(p, 4, rigid_beds(), step0=0, dstep=1000)
    q = tmp_path / "other.txt"
    write_bed_dump(q, 3, rigid_beds(1), step0=500, dstep=1000)
    p.write_bytes(p.read_bytes() + q.read_bytes())  # `cat` of two runs' dumps
    with pytest.raises(InputError, match=r"step 500 \(.*cat\.txt:\d+\) goes back from step 3000"):
        run(p, tmp_path)


def test_two_run_folders_are_refused_even_with_increasing_steps(tmp_path):
    for name, digest in (("r1", "a" * 16), ("r2", "b" * 16)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "run.json").write_text(json.dumps({"status": "ok", "scene_digest": digest}))
    a = dumps(tmp_path / "r1" / "dumps", [0, 1000, 2000])
    b = dumps(tmp_path / "r2" / "dumps", [3000, 4000, 5000], seed=1)
    with pytest.raises(InputError, match="the dumps of one run") as e:
        run(a + b, tmp_path)
    msg = str(e.value)
    assert str((tmp_path / "r1").resolve()) in msg and str((tmp_path / "r2").resolve()) in msg
    assert "a" * 16 in msg and "b" * 16 in msg


def test_a_run_folder_and_loose_dumps_are_refused(tmp_path):
    folder = tmp_path / "run"
    folder.mkdir()
    write_identity(folder, load(SMALL))
    a = dumps(folder / "dumps", [0, 1000])
    loose = dumps(tmp_path / "elsewhere", [2000, 3000], seed=1)
    with pytest.raises(InputError, match="no run folder"):
        run(a + loose, tmp_path)


def test_one_run_folder_is_recorded_in_the_summary(tmp_path):
    folder = tmp_path / "run"
    folder.mkdir()
    scene = load(SMALL).replace(**{"drum.diameter_m": 2 * R})  # the drum the synthetic beds are in
    write_identity(folder, scene)
    files = dumps(folder / "dumps", [k * 1000 for k in range(6)])
    s = run(files, tmp_path)
    d = s["dump_screen"]
    assert d["run_folder"] == str(folder.resolve()) and d["scene_digest"] == scene.digest()
    assert d["n_frames_used"] == 6 and d["n_zero_atom_frames"] == 0 and d["files_without_frames"] == []


def test_an_unreadable_scene_toml_falls_back_to_the_record(tmp_path):
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "scene.toml").write_text('name = "a"b"\n')  # hand-written, unescaped: not TOML
    (folder / "run.json").write_text(json.dumps({"status": "ok", "scene_digest": "c" * 16}))
    s = run(dumps(folder / "dumps", [k * 1000 for k in range(4)]), tmp_path)
    assert s["dump_screen"]["run_folder"] == str(folder.resolve())
    assert s["dump_screen"]["scene_digest"] == "c" * 16


def test_loose_dumps_with_increasing_steps_pass(tmp_path):
    s = run(dumps(tmp_path, [k * 1000 for k in range(6)]), tmp_path)
    assert s["n_frames_total"] == 6 and s["dump_screen"]["run_folder"] is None


# ----------------------------------------------------------------------------- empty input


def test_empty_files_and_zero_atom_frames_are_logged_counted_and_skipped(tmp_path, caplog):
    files = dumps(tmp_path, [0, 1000, 3000, 4000, 6000, 7000])
    (tmp_path / "dump.2000.txt").write_bytes(b"")  # empty file
    write_dump(
        tmp_path / "dump.5000.txt",
        5000,
        {k: np.zeros(0) for k in ("id", "x", "y", "z", "vx", "vy", "vz", "radius")},
        BOX,
    )
    with caplog.at_level(logging.WARNING, logger="liggghts_drum"):
        s = run(str(tmp_path / "dump.*.txt"), tmp_path)
    d = s["dump_screen"]
    assert d["files"] == 8 and d["files_without_frames"] == [str(tmp_path / "dump.2000.txt")]
    assert d["n_zero_atom_frames"] == 1 and d["zero_atom_steps"] == [5000]
    assert s["n_frames_total"] == len(files) == d["n_frames_used"]
    text = caplog.text
    assert "1 of 8 dump files hold no complete frame" in text and "dump.2000.txt" in text
    assert "1 frame(s) with zero atoms skipped (steps 5000)" in text


def test_no_frame_with_atoms_is_refused(tmp_path):
    (tmp_path / "empty.txt").write_bytes(b"")
    write_dump(tmp_path / "zero.txt", 0, {k: np.zeros(0) for k in ("x", "y", "z", "vx", "vy", "vz")}, BOX)
    with pytest.raises(
        InputError,
        match=r"complete frame with atoms \(2 file\(s\): 1 without a complete "
        r"frame, 1 frame\(s\) with zero atoms\)",
    ):
        run([tmp_path / "empty.txt", tmp_path / "zero.txt"], tmp_path)


# ----------------------------------------------------------------------------- drum diameter


@pytest.mark.parametrize("diameter", [0.09, 0.05, 0.01])
def test_a_drum_the_particles_do_not_fit_is_refused(tmp_path, diameter):
    files = dumps(tmp_path, [0, 1000, 2000])
    with pytest.raises(InputError) as e:
        run(files, tmp_path, drum_diameter_m=diameter)
    assert e.value.key == "drum_diameter_m" and e.value.value == diameter
    assert "a diameter the particles fit in" in str(e.value) and "dump.0.txt:1" in str(e.value)


def test_particles_touching_the_wall_fit(tmp_path):
    """Centres at R - a (touching) and at R - a/10 (pressed in): accepted."""
    p = tmp_path / "d.txt"
    n = 400
    phi = np.linspace(np.pi, 2 * np.pi, n)

    def make(k):
        b = segment_bed(600, np.random.default_rng(k), theta_deg=25.0, r_s_m=0.0075)
        rho = np.where(np.arange(n) % 2, R - 0.0015, R - 0.00015)
        for key, v in (
            ("x", rho * np.cos(phi)),
            ("y", rho * np.sin(phi)),
            ("z", np.zeros(n)),
            ("radius", np.full(n, 0.0015)),
        ):
            b[key] = np.concatenate([b[key], v])
        b.update(rigid_fields(b, OM))
        return b

    write_bed_dump(p, 4, make)
    assert run(p, tmp_path)["n_frames_total"] == 4


# ----------------------------------------------------------------------------- corrupt files


def good_file(tmp_path, name="d.txt", frames=3):
    p = tmp_path / name
    write_bed_dump(p, frames, rigid_beds(n=50))
    return p


def test_corrupt_number_is_a_dump_error_with_file_and_line(tmp_path):
    p = good_file(tmp_path)
    lines = p.read_text().splitlines(keepends=True)
    row = lines[12].split(" ")  # 4th atom row of frame 1
    row[2] = "0.03.3"  # its x, a column the analysis reads (unread columns are not converted)
    lines[12] = " ".join(row)
    p.write_text("".join(lines))
    with pytest.raises(DumpError, match=r"d\.txt:13: corrupt atom row") as e:
        run(p, tmp_path)
    assert isinstance(e.value, InputError) and e.value.exit_status == 2


def test_corrupt_header_numbers_are_dump_errors(tmp_path):
    text = good_file(tmp_path).read_text()
    for bad, where in (
        ("ITEM: NUMBER OF ATOMS\n50\n", "ITEM: NUMBER OF ATOMS\n-3\n"),
        ("-0.05 0.05\n", "nan 0.05\n"),
        ("ITEM: TIMESTEP\n1000\n", "ITEM: TIMESTEP\n1e3\n"),
    ):
        q = tmp_path / "h.txt"
        q.write_text(text.replace(bad, where, 1))
        with pytest.raises(DumpError, match=r"h\.txt:\d+: bad|h\.txt:\d+: box bounds are not finite"):
            run(q, tmp_path)


def test_wrong_atom_count_mid_file_is_not_taken_for_a_cut_file(tmp_path):
    """An atom count larger than the file would swallow every later frame as one 'truncated' frame."""
    p = good_file(tmp_path, frames=4)
    text = p.read_text()
    i = text.index("ITEM: NUMBER OF ATOMS\n50\n", 10)  # frame 2
    p.write_text(text[:i] + "ITEM: NUMBER OF ATOMS\n5000\n" + text[i + len("ITEM: NUMBER OF ATOMS\n50\n") :])
    with pytest.raises(DumpError, match="has 50 atom rows, header says 5000"):
        run(p, tmp_path)


def test_missing_column_is_a_dump_error(tmp_path):
    write_dump(tmp_path / "d.txt", 0, {"id": [1], "x": [0.0], "y": [0.0], "z": [0.0]}, BOX)
    with pytest.raises(DumpError, match=r"d\.txt:9: dump lacks column\(s\) \['vx', 'vy', 'vz'\]"):
        run(tmp_path / "d.txt", tmp_path)


def test_bad_and_cut_gzip_and_unreadable_files_are_dump_errors(tmp_path):
    data = gzip.compress(good_file(tmp_path, frames=40).read_bytes())
    (tmp_path / "cut.txt.gz").write_bytes(data[: len(data) // 2])
    with pytest.raises(DumpError, match=r"cut\.txt\.gz:\d+: the compressed stream ends here"):
        run(tmp_path / "cut.txt.gz", tmp_path)
    (tmp_path / "plain.txt.gz").write_bytes(b"ITEM: TIMESTEP\n0\n")
    with pytest.raises(DumpError, match=r"plain\.txt\.gz:1: not a valid gzip file"):
        run(tmp_path / "plain.txt.gz", tmp_path)
    flipped = bytearray(data)
    flipped[len(data) // 2] ^= 0xFF  # one corrupt byte in the deflate stream
    (tmp_path / "flip.txt.gz").write_bytes(bytes(flipped))
    with pytest.raises(DumpError, match=r"flip\.txt\.gz:\d+: (corrupt compressed data|not a valid gzip file)"):
        run(tmp_path / "flip.txt.gz", tmp_path)
    (tmp_path / "adir").mkdir()
    with pytest.raises(InputError, match=r"no dump file in folder .*adir"):
        run(tmp_path / "adir", tmp_path)


def test_a_folder_of_dumps_is_its_dump_files_and_the_column_file_is_not_a_dump(tmp_path):
    """`analyze DIR` reads the folder's dumps (frames.dump_files); `analyze DIR/*` skips dump.columns."""
    from liggghts_drum.convert import convert_dumps

    text = good_file(tmp_path, frames=4)
    folder = tmp_path / "bin"
    convert_dumps([text], folder, to="bin")
    assert sorted(p.name for p in folder.iterdir()) == ["d.bin", "dump.columns"]
    by_file = run(text, tmp_path / "a")
    by_folder = run(folder, tmp_path / "b")
    by_glob = run(sorted(str(p) for p in folder.iterdir()), tmp_path / "c")  # what a shell makes of bin/*
    for s in (by_folder, by_glob):
        assert s["angle_of_repose_deg"] == by_file["angle_of_repose_deg"]
        assert s["n_frames"] == by_file["n_frames"] and s["steady_from_step"] == by_file["steady_from_step"]


def test_output_that_is_a_file_is_refused(tmp_path):
    p = good_file(tmp_path)
    (tmp_path / "out").write_text("")
    with pytest.raises(InputError, match=r"^-o: .* — a folder for the results"):
        run(p, tmp_path)


def test_dump_error_survives_pickling():
    import pickle

    e = pickle.loads(pickle.dumps(DumpError("a.txt", 3, "bad")))
    assert str(e) == "a.txt:3: bad" and e.line == 3 and e.one_line() == "error: a.txt:3: bad"
