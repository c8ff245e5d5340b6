"""Binary dumps: layout, reader, writer, faults, identity, in both format versions.

Version 1 is LIGGGHTS 3.8's ``dump custom`` to ``*.bin``; its layout is pinned against the real
binary (the tiny deck of tests/data/liggghts_tiny, under a second of CPU, serial and on two MPI
ranks). Version 2 is the compressed one ``convert-dumps`` writes (liggghts_drum/frames/codec.py):
every value must read back bit for bit, at no more than half the text's bytes, and files of both
versions (tests/data/binary_dumps, version 1 written by the code before version 2 existed) must
read alike. The analysis of a binary dump must equal that of the text dump it was converted from,
and the one-pass analysis that of two passes. Truncated and corrupt binary frames fail as text
ones do (docs/analysis.md, tests/faults/test_analyze_faults.py).
"""

import gzip
import json
import os
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
from proc import run

from liggghts_drum.analysis import analyze
from liggghts_drum.analysis.synthetic import rigid_beds, write_bed_dump
from liggghts_drum.convert import convert_dumps
from liggghts_drum.frames import DumpError, dump_format, read_frames, write_dump
from liggghts_drum.frames.binary import COLUMNS_FILE, write_columns_file
from liggghts_drum.frames.codec import MAGIC, encode_frame

DATA = Path(__file__).resolve().parents[1] / "data"
TINY = DATA / "liggghts_tiny"
NAMES = "id type x y z vx vy vz omegax omegay omegaz radius mass".split()
HEADER_BYTES = 100  # int64 step, natoms; int32 triclinic, boundary[6]; 6 float64 box; int32 size_one, nchunks
ENV = {**os.environ, "OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}


def _tiny_deck(folder: Path, steps: int = 50000) -> Path:
    """The committed tiny deck, dumping the same frames three ways: %g text, binary, %.17g text."""
    cols = " ".join(NAMES)
    deck = (TINY / "in.liggghts").read_text()
    deck = "\n".join(ln for ln in deck.splitlines() if not ln.startswith(("dump", "run")))
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "bin").mkdir()
    (folder / "in.liggghts").write_text(
        deck
        + f"""
dump d all custom 2000 dump.txt {cols}
dump_modify d sort id
dump b all custom 2000 bin/dump.*.bin {cols}
dump_modify b sort id
dump f all custom 2000 full.txt {cols}
dump_modify f sort id format "%d %d{" %.17g" * 11}"
run {steps}
"""
    )
    return folder / "in.liggghts"


def _liggghts(folder: Path, np_ranks: int = 1) -> None:
    cmd = ["liggghts", "-in", "in.liggghts", "-log", "log.liggghts", "-echo", "none"]
    if np_ranks > 1:
        cmd = ["mpirun", "-np", str(np_ranks), *cmd]
    run(cmd, cwd=folder, timeout=300, env=ENV)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tiny")
    _tiny_deck(folder)
    _liggghts(folder)
    write_columns_file(folder / "bin", NAMES)  # LIGGGHTS' binary dump names no columns
    return folder


def _summary(out: Path) -> dict:
    s = json.loads((out / "summary.json").read_text())
    s["inputs"].pop("dumps")
    s["dump_screen"].pop("files_without_frames")
    s["dump_screen"].pop("files")  # per-step files or one file of all frames
    return s


# ----------------------------------------------------------------------------- the real binary


@pytest.mark.liggghts
def test_liggghts_binary_layout_and_values(tiny_run):
    files = sorted((tiny_run / "bin").glob("dump.*.bin"))
    assert len(files) == 26
    for f in files:  # one frame of 162 atoms x 13 doubles, one chunk (serial)
        assert f.stat().st_size == HEADER_BYTES + 4 + 8 * 13 * 162
        assert dump_format(f) == "binary"
    assert dump_format(tiny_run / "dump.txt") == "text"
    fb = read_frames(tiny_run / "bin" / "dump.*.bin")
    ft, ff = read_frames(tiny_run / "dump.txt"), read_frames(tiny_run / "full.txt")
    assert [f.step for f in fb] == [f.step for f in ft] == list(range(0, 50001, 2000))
    for b, t, f in zip(fb, ft, ff):
        assert b.boundary == t.boundary == ("ff", "ff", "pp")
        assert np.array_equal(b.box, t.box)
        assert b.names == NAMES and b["id"].dtype == np.int64
        for c in NAMES:
            assert np.array_equal(b[c], f[c]), c  # %.17g text reads back to the same doubles
            np.testing.assert_allclose(b[c], t[c], rtol=6e-6, atol=1e-12)  # %g: 6 digits
    assert fb[-1].where.endswith("dump.0000050000.bin at byte 0") or " at byte 0" in fb[-1].where


@pytest.mark.liggghts
def test_liggghts_binary_on_two_ranks_has_one_chunk_per_rank(tmp_path):
    _tiny_deck(tmp_path, steps=2000)
    _liggghts(tmp_path, np_ranks=2)
    write_columns_file(tmp_path / "bin", NAMES)
    raw = (tmp_path / "bin" / "dump.2000.bin").read_bytes()
    assert np.frombuffer(raw[96:100], "<i4")[0] == 2  # nchunks = ranks
    serial = read_frames(tmp_path / "full.txt")[-1]
    two = read_frames(tmp_path / "bin" / "dump.2000.bin")[0]
    assert two.natoms == 162
    order = np.argsort(two["id"])  # each rank writes its own atoms: no global order
    assert np.array_equal(two["id"][order], serial["id"])
    np.testing.assert_allclose(two["x"][order], serial["x"], atol=1e-9)


@pytest.mark.liggghts
def test_analysis_of_liggghts_binary_equals_full_precision_text(tiny_run, tmp_path):
    kw = dict(rpm=30, drum_diameter_m=0.05, require_steady=False, min_frames=3)
    analyze(str(tiny_run / "bin" / "dump.*.bin"), tmp_path / "b", **kw)
    analyze(tiny_run / "full.txt", tmp_path / "f", **kw)
    analyze(tiny_run / "dump.txt", tmp_path / "t", **kw)
    assert _summary(tmp_path / "b") == _summary(tmp_path / "f")
    assert (tmp_path / "b" / "profile.csv").read_text() == (tmp_path / "f" / "profile.csv").read_text()
    # %g text differs only in the sixth digit
    b, t = _summary(tmp_path / "b"), _summary(tmp_path / "t")
    assert abs(b["angle_of_repose_deg"] - t["angle_of_repose_deg"]) < 0.01


# ----------------------------------------------------------------------------- identity


@pytest.mark.parametrize("to", ["bin", "liggghts-bin"])
@pytest.mark.parametrize(
    "columns, names",
    [("all", NAMES), ("analysis", "id x y z vx vy vz omegaz radius mass".split())],
)
def test_converted_binary_analyses_identically_to_its_text(tmp_path, columns, names, to):
    """The committed LIGGGHTS text dump, converted (all columns, or only those analyze reads; either
    format version): every value of every frame, and so the summary, profile and θ series, bit for
    bit; version 2 in at most half the text's bytes, version 1 in 8 bytes a value."""
    r = convert_dumps(TINY / "dump.tiny.txt.gz", tmp_path / "bin", columns=columns, to=to)
    assert r["frames"] == 26 and (tmp_path / "bin" / COLUMNS_FILE).read_text().split() == names
    text_bytes = len(gzip.decompress((TINY / "dump.tiny.txt.gz").read_bytes()))
    if to == "bin":
        assert r["bytes_out"] <= 0.5 * text_bytes, r["bytes_out"] / text_bytes
        assert (tmp_path / "bin" / "dump.tiny.bin").read_bytes().startswith(MAGIC)
    else:
        assert r["bytes_out"] == r["frames"] * (HEADER_BYTES + 4) + 8 * len(names) * r["rows"]  # float64 values
    text, binary = read_frames(TINY / "dump.tiny.txt.gz"), read_frames(tmp_path / "bin" / "dump.tiny.bin")
    for t, b in zip(text, binary, strict=True):
        assert (b.step, b.boundary, b.names) == (t.step, t.boundary, names) and np.array_equal(b.box, t.box)
        for c in names:
            assert b[c].dtype == t[c].dtype and np.array_equal(b[c].view(np.int64), t[c].view(np.int64)), c
    kw = dict(rpm=30, drum_diameter_m=0.05, require_steady=False, min_frames=3)
    analyze(TINY / "dump.tiny.txt.gz", tmp_path / "t", **kw)
    analyze(tmp_path / "bin" / "dump.tiny.bin", tmp_path / "b", **kw)
    assert _summary(tmp_path / "t") == _summary(tmp_path / "b")
    for name in ("profile.csv", "timeseries.csv"):
        assert (tmp_path / "t" / name).read_text() == (tmp_path / "b" / name).read_text()


def test_per_step_dumps_with_a_cut_last_file_analyse_alike_in_both_formats(tmp_path):
    """A run killed while writing its last per-step dump: text and binary both drop that frame
    with a warning and give the same results from the frames before it."""
    make = rigid_beds(5, 1500)
    (tmp_path / "t").mkdir()
    for k in range(14):
        write_bed_dump(tmp_path / "t" / f"dump.{1000 * k}.txt", 1, lambda _k, k=k: make(k), step0=1000 * k)
    convert_dumps(str(tmp_path / "t" / "dump.*.txt"), tmp_path / "b")
    for folder, ext in (("t", "txt"), ("b", "bin")):
        last = tmp_path / folder / f"dump.13000.{ext}"
        last.write_bytes(last.read_bytes()[: last.stat().st_size * 2 // 3])  # cut within the atom values
    kw = dict(rpm=10, drum_diameter_m=0.1, min_frames=10, n_blocks=4)
    out = {}
    for folder, ext in (("t", "txt"), ("b", "bin")):
        with pytest.warns(UserWarning, match=rf"dump\.13000\.{ext}.*truncated last frame \(step 13000\) dropped"):
            s = analyze(str(tmp_path / folder / f"dump.*.{ext}"), tmp_path / f"out_{folder}", **kw)
        assert s["n_frames_total"] == 13 and s["dump_screen"]["n_files_without_frames"] == 1
        assert abs(s["angle_of_repose_deg"] - 25.0) < 1.0  # the beds' surface is at 25 deg
        out[folder] = _summary(tmp_path / f"out_{folder}")
        out[folder]["dump_screen"].pop("run_folder", None)
    assert out["t"] == out["b"]
    assert (tmp_path / "out_t" / "profile.csv").read_text() == (tmp_path / "out_b" / "profile.csv").read_text()


def test_one_pass_equals_two_passes_on_a_steady_bed(tmp_path):
    """The cache replays the steady frames with the same numbers as a second read."""
    dump = tmp_path / "d.txt"
    write_bed_dump(dump, 24, rigid_beds(3, 2000), step0=0, dstep=1000)
    convert_dumps(dump, tmp_path / "bin")
    kw = dict(rpm=10, drum_diameter_m=0.1, min_frames=10, n_blocks=4)
    one = analyze(tmp_path / "bin" / "d.bin", tmp_path / "one", **kw)
    two = analyze(dump, tmp_path / "two", cache_mb=0, **kw)
    assert one["passes"] == 1 and two["passes"] == 2 and one["n_frames"] > 10
    assert np.isfinite(one["angle_of_repose_deg"]) and one["r_s_m"] > 0
    for s in (one, two):
        s.pop("passes")
    assert _summary(tmp_path / "one") | {"passes": 0} == _summary(tmp_path / "two") | {"passes": 0}
    assert (tmp_path / "one" / "profile.csv").read_text() == (tmp_path / "two" / "profile.csv").read_text()


def test_format_is_found_by_content_not_name(tmp_path):
    write_bed_dump(tmp_path / "a.txt", 2, rigid_beds(0, 50))
    convert_dumps(tmp_path / "a.txt", tmp_path / "b")
    shutil.move(tmp_path / "b" / "a.bin", tmp_path / "b" / "looks.txt")
    shutil.copy(tmp_path / "a.txt", tmp_path / "b" / "looks.bin")
    assert dump_format(tmp_path / "b" / "looks.txt") == "binary"
    assert dump_format(tmp_path / "b" / "looks.bin") == "text"
    a, b = read_frames(tmp_path / "b" / "looks.txt"), read_frames(tmp_path / "b" / "looks.bin")
    assert [f.step for f in a] == [f.step for f in b] and all(np.array_equal(x["y"], y["y"]) for x, y in zip(a, b))


def test_binary_to_text_and_back_is_exact(tmp_path):
    write_bed_dump(tmp_path / "a.txt", 3, rigid_beds(1, 80))
    convert_dumps(tmp_path / "a.txt", tmp_path / "b")
    convert_dumps(tmp_path / "b" / "a.bin", tmp_path / "t", to="text")
    convert_dumps(tmp_path / "t" / "a.txt", tmp_path / "b2")
    assert (tmp_path / "b" / "a.bin").read_bytes() == (tmp_path / "b2" / "a.bin").read_bytes()
    small = convert_dumps(tmp_path / "a.txt", tmp_path / "s", columns="analysis")
    assert small["bytes_out"] < (tmp_path / "b" / "a.bin").stat().st_size
    assert "omegax" not in read_frames(tmp_path / "s" / "a.bin")[0]


def test_numpy_engine_writes_the_same_binary(tmp_path):
    from liggghts_drum.engine.runner import build, dump_path, write_frame
    from liggghts_drum.scene import load

    sim = build(load(Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes" / "small.toml"))
    pt, pb = dump_path(tmp_path, 0), dump_path(tmp_path, 0, "bin")
    pt.parent.mkdir()
    write_frame(sim, pt)
    write_frame(sim, pb, "bin")
    assert pb.name == "dump.0000000000.bin" and dump_format(pb) == "binary"
    (t,), (b,) = read_frames(pt), read_frames(pb)
    assert b.names == t.names and b.boundary == t.boundary
    np.testing.assert_allclose(b.box, t.box, rtol=6e-6)  # the text box is %g
    for c in t.names:
        np.testing.assert_allclose(b[c], t[c], rtol=6e-6, atol=1e-12)


# ----------------------------------------------------------------------------- faults


def _bin(tmp_path, frames=3, n=40, name="d.bin", compressed=False):
    p = tmp_path / name
    make = rigid_beds(0, n)
    for k in range(frames):
        cols = {"id": np.arange(1, n + 1), **{c: v for c, v in make(k).items() if c != "id"}}
        box = [[-0.05, 0.05]] * 2 + [[-0.015, 0.015]]
        write_dump(p, 1000 * k, cols, box, append=k > 0, binary=True, compressed=compressed)
    return p


@pytest.mark.parametrize("compressed", [False, True])
def test_truncated_last_binary_frame_is_dropped_with_a_warning(tmp_path, compressed):
    p = _bin(tmp_path, compressed=compressed)
    # where the last frame starts: frames of one size (version 1), its magic bytes (version 2)
    last = _frame_starts(p)[-1] if compressed else p.stat().st_size // 3 * 2
    # in the header (version 2: in its magic), the count (version 2: the names), a column's values
    for cut in (last + 4, last + 10, last + 100, last + 150, p.stat().st_size - 3):
        q = tmp_path / f"cut{cut}.bin"
        q.write_bytes(p.read_bytes()[:cut])
        with pytest.warns(UserWarning, match=rf"cut{cut}\.bin at byte {last}: truncated last frame"):
            assert [f.step for f in read_frames(q)] == [0, 1000]


@pytest.mark.parametrize(
    "where, value, expect",
    [
        (16, np.int32(7), "at byte 0: not a frame header"),  # triclinic flag
        (92, np.int32(5), "at byte 92: frame at step 0 has 5 values per atom"),  # size_one
        (100, np.int32(999), "at byte 100: frame at step 0: a chunk of 999 values"),
        ("nan", np.float64(np.nan), "corrupt atom row in step 0: not a finite number (nan)"),
    ],
)
def test_corrupt_binary_frames_name_file_and_byte(tmp_path, where, value, expect):
    p = _bin(tmp_path)
    raw = bytearray(p.read_bytes())
    at = HEADER_BYTES + 4 + 8 * 5 if where == "nan" else where  # the 6th value of row 0
    raw[at : at + value.nbytes] = value.tobytes()
    p.write_bytes(bytes(raw))
    with pytest.raises(DumpError) as e:
        read_frames(p)
    assert str(e.value).startswith(f"{p}") and expect in str(e.value), str(e.value)
    if where == "nan":
        assert f"at byte {at}:" in str(e.value)


def test_binary_without_column_names_is_refused_naming_the_file_to_write(tmp_path):
    p = _bin(tmp_path)
    (tmp_path / COLUMNS_FILE).unlink()
    with pytest.raises(DumpError, match=r"names no columns: write them in dump order to .*dump\.columns"):
        read_frames(p)


@pytest.mark.parametrize("compressed", [False, True])
def test_corrupt_binary_exits_2_with_one_error_line(tmp_path, capsys, compressed):
    from liggghts_drum.cli import main

    p = _bin(tmp_path, frames=12, compressed=compressed)
    raw = bytearray(p.read_bytes())
    at = _frame_starts(p)[3] if compressed else 100  # frame 3's header; frame 0's chunk count
    if compressed:
        raw[at + 20] ^= 0xFF
    else:
        raw[100:104] = np.int32(7).tobytes()
    p.write_bytes(bytes(raw))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        status = main(["analyze", str(p), "-o", str(tmp_path / "out"), "--rpm", "10", "--drum-diameter-m", "0.1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and err[0].startswith(f"error: {p} at byte {at}: "), err
    assert not (tmp_path / "out").exists()


def test_convert_dumps_refuses_a_corrupt_text_dump_and_leaves_no_file(tmp_path, capsys):
    from liggghts_drum.cli import main

    p = tmp_path / "d.txt"
    write_bed_dump(p, 2, rigid_beds(0, 300))
    lines = p.read_text().splitlines(keepends=True)
    row = lines[20].split(" ")
    row[3] = "0.0x1"
    lines[20] = " ".join(row)
    p.write_text("".join(lines))
    status = main(["convert-dumps", str(p), "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and err[0].startswith("error: ") and "d.txt:21: corrupt atom row" in err[0]
    assert list((tmp_path / "out").iterdir()) == []  # no partial d.bin, no d.bin.part


def _two_chunk_frame(path: Path, n: int, names: list, chunk_rows: int, rng) -> np.ndarray:
    """One binary frame of ``n`` atoms written as two chunks (two MPI ranks), values row-major."""
    vals = rng.normal(size=(n, len(names)))
    head = np.zeros(1, np.dtype([("step", "<i8"), ("natoms", "<i8"), ("tri", "<i4"), ("bnd", "<i4", (6,))]))
    head["natoms"], head["bnd"] = n, 1
    box = np.array([-1, 1, -1, 1, -1, 1], "<f8")
    with open(path, "wb") as fh:
        fh.write(head.tobytes() + box.tobytes() + np.array([len(names), 2], "<i4").tobytes())
        for part in (vals[:chunk_rows], vals[chunk_rows:]):
            fh.write(np.array([part.size], "<i4").tobytes() + part.astype("<f8").tobytes())
    write_columns_file(path.parent, names)
    return vals


def test_binary_frames_larger_than_a_read_block_in_two_chunks(tmp_path):
    """The reader goes through a frame in blocks of rows (frames.binary._BIN_BLOCK_ROWS): columns come out
    whole and contiguous across blocks and chunks; a NaN is reported at its own byte in any block,
    only in a column that is read, and not at all in a truncated last frame (dropped)."""
    from liggghts_drum.frames import binary as F

    names = ["x", "y", "z", "c", "d"]
    n, rows0 = 2 * F._BIN_BLOCK_ROWS + 123, F._BIN_BLOCK_ROWS + 7  # 3 blocks, a chunk edge inside one
    p = tmp_path / "f.bin"
    vals = _two_chunk_frame(p, n, names, rows0, np.random.default_rng(3))
    (fr,) = read_frames(p, columns=["x", "z", "d"])
    for j, c in enumerate(names):
        if c in ("x", "z", "d"):
            assert fr[c].flags.c_contiguous and np.array_equal(fr[c], vals[:, j])
    raw = bytearray(p.read_bytes())
    row = n - 5  # in the second chunk, the last block
    at = HEADER_BYTES + 4 + 8 * rows0 * 5 + 4 + 8 * ((row - rows0) * 5 + 2)  # its z
    raw[at : at + 8] = np.float64(np.inf).tobytes()
    p.write_bytes(bytes(raw))
    with pytest.raises(
        DumpError, match=rf"at byte {at}: corrupt atom row in step 0: not a finite number \(inf\) in column 'z'"
    ):
        read_frames(p, columns=["x", "z"])
    assert read_frames(p, columns=["x", "y"])[0].natoms == n  # not a column the analysis reads
    p.write_bytes(bytes(raw[:-8]))
    with pytest.warns(UserWarning, match="truncated last frame"):
        assert read_frames(p, columns=["x", "z"]) == []


# ----------------------------------------------------------------------------- format version 2

BOX = [[-0.05, 0.05], [-0.05, 0.05], [-0.015, 0.015]]


def _awkward_columns(n: int, rng) -> dict:
    """Columns of every kind the compressed format stores apart, ``n`` rows."""
    g = rng.normal(0, 0.03, n)
    odd = rng.normal(0, 1, n).round(3)
    special = [-0.0, 1e-300, 1e300, 0.1 + 0.2, 5e-324, 2.0**60 + 1.0]  # no short decimal: exceptions
    odd[: min(len(special), n // 8)] = special[: n // 8]
    return {
        "id": rng.permutation(n) + 2**40,  # integers past 32 bits, in any order
        "type": np.ones(n, np.int64),  # one value for every atom
        "x": np.array([float(f"{v:g}") for v in g]),  # what a %g text dump holds: decimals
        "vx": rng.normal(size=n),  # full doubles (LIGGGHTS .bin, the numpy engine): byte planes
        "omegaz": odd,  # decimals and a few exceptions
        "radius": np.where(rng.random(n) < 0.5, 0.0015, 0.00151118),
        "mass": np.zeros(n),
    }


def _same(got, want: dict) -> None:
    assert got.names == list(want)
    for c, a in want.items():
        expect = np.asarray(a, dtype=np.int64 if c in ("id", "type") else np.float64)
        assert got[c].dtype == expect.dtype, c
        assert np.array_equal(got[c].view(np.int64), expect.view(np.int64)), c  # bit for bit: -0.0 too


def test_compressed_frames_read_back_bit_for_bit_whatever_the_values(tmp_path):
    rng = np.random.default_rng(26)
    p = tmp_path / "d.bin"
    frames = [_awkward_columns(n, rng) for n in (2000, 0, 1, 7, 64)]
    for k, cols in enumerate(frames):
        write_dump(p, 1000 * k, cols, BOX, boundary=("ff", "ff", "pp"), append=k > 0, binary=True, compressed=True)
    assert dump_format(p) == "binary" and p.read_bytes().startswith(MAGIC)
    got = read_frames(p)
    assert [f.step for f in got] == [0, 1000, 2000, 3000, 4000] and [f.natoms for f in got] == [2000, 0, 1, 7, 64]
    for fr, cols in zip(got, frames, strict=True):
        assert fr.boundary == ("ff", "ff", "pp") and np.array_equal(fr.box, BOX) and fr.tilt is None
        _same(fr, cols)
    part = read_frames(p, columns=["x", "radius"])[0]  # only the columns asked for are decoded
    assert part.names == ["x", "radius"] and np.array_equal(part["x"], frames[0]["x"])
    # sizes: %g decimals in ~4 bytes a value (integers of one power of ten, and a few exceptions),
    # full doubles in at most 8, one value for all atoms in nothing that grows with the atoms
    n = 2000
    sizes = {c: len(encode_frame(0, {c: frames[0][c]}, BOX)) for c in frames[0]}
    assert sizes["x"] < 4.2 * n and sizes["vx"] < 8 * n and sizes["type"] < 300 and sizes["mass"] < 300
    assert sizes["id"] < 8 * n


def test_compressed_triclinic_box_and_bad_frames_refused_when_written(tmp_path):
    p = tmp_path / "tri.bin"
    cols = {"x": np.linspace(0, 1, 5), "y": np.zeros(5)}
    p.write_bytes(encode_frame(7, cols, BOX, tilt=[0.001, 0.0, -0.002]))
    write_columns_file(tmp_path, ["x", "y"])
    (fr,) = read_frames(p)
    assert fr.step == 7 and np.array_equal(fr.tilt, [0.001, 0.0, -0.002]) and np.array_equal(fr["x"], cols["x"])
    for bad in ({}, {"a b": np.zeros(2)}, {"x": np.zeros(2), "y": np.zeros(3)}):
        with pytest.raises(ValueError):
            encode_frame(0, bad, BOX)
    with pytest.raises(ValueError, match="needs binary"):
        write_dump(tmp_path / "t.txt", 0, cols, BOX, compressed=True)


@pytest.mark.parametrize("version", ["v1", "v2"])
def test_committed_binary_files_of_both_versions_read_as_their_text(version):
    """tests/data/binary_dumps: the last two frames of the tiny LIGGGHTS dump, in format version 1
    (written by the code before version 2 existed) and in version 2."""
    path = DATA / "binary_dumps" / version / "dump.tiny.bin"
    assert path.read_bytes().startswith(MAGIC) == (version == "v2")
    text = read_frames(TINY / "dump.tiny.txt.gz")[-2:]
    got = read_frames(path)
    assert [f.step for f in got] == [f.step for f in text] == [48000, 50000]
    for b, t in zip(got, text, strict=True):
        assert b.boundary == t.boundary and np.array_equal(b.box, t.box)
        _same(b, t.columns)


def test_a_folder_and_a_file_of_both_versions_analyse_as_the_text(tmp_path):
    """Per-step dumps converted in turn to version 1 and version 2 into one folder analyse exactly as
    the text; a file of version-1 frames followed by version-2 frames reads every frame."""
    text = read_frames(TINY / "dump.tiny.txt.gz")
    (tmp_path / "t").mkdir()
    for fr in text:
        write_dump(tmp_path / "t" / f"dump.{fr.step}.txt", fr.step, fr.columns, fr.box, boundary=fr.boundary)
    for fr in text:
        to = "liggghts-bin" if fr.step % 4000 else "bin"
        convert_dumps(tmp_path / "t" / f"dump.{fr.step}.txt", tmp_path / "b", to=to)
    heads = {p.read_bytes()[:8] == MAGIC for p in (tmp_path / "b").glob("dump.*.bin")}
    assert heads == {True, False}
    kw = dict(rpm=30, drum_diameter_m=0.05, require_steady=False, min_frames=3)
    analyze(str(tmp_path / "t" / "dump.*.txt"), tmp_path / "out_t", **kw)
    analyze(tmp_path / "b", tmp_path / "out_b", **kw)
    assert _summary(tmp_path / "out_t") == _summary(tmp_path / "out_b")
    for name in ("profile.csv", "timeseries.csv"):
        assert (tmp_path / "out_t" / name).read_text() == (tmp_path / "out_b" / name).read_text()
    both = tmp_path / "b" / "both.bin"
    both.write_bytes(b"".join((tmp_path / "b" / f"dump.{s}.bin").read_bytes() for s in (2000, 4000, 6000, 8000)))
    got = read_frames(both)
    assert [f.step for f in got] == [2000, 4000, 6000, 8000]
    for fr in got:
        _same(fr, text[fr.step // 2000].columns)


def _frame_starts(p: Path) -> list[int]:
    raw = p.read_bytes()
    starts, at = [], raw.find(MAGIC)
    while at >= 0:
        starts.append(at)
        at = raw.find(MAGIC, at + 1)
    return starts


@pytest.mark.parametrize(
    "where, expect",
    [
        ("version", "format version 3: this liggghts_drum reads versions 1 (LIGGGHTS' layout) and 2"),
        ("header", "corrupt frame header (its checksum does not match)"),
        ("column", "corrupt column 'omegaz' in step 1000 (its checksum does not match)"),  # the last one
    ],
)
def test_corrupt_compressed_frames_name_file_and_byte(tmp_path, where, expect):
    p = _bin(tmp_path, compressed=True)
    second = _frame_starts(p)[1]
    raw = bytearray(p.read_bytes())
    at = {"version": second + 8, "header": second + 20, "column": _frame_starts(p)[2] - 5}[where]
    raw[at] = 3 if where == "version" else raw[at] ^ 0x10
    p.write_bytes(bytes(raw))
    with pytest.raises(DumpError) as e:
        read_frames(p)
    assert str(e.value).startswith(f"{p} at byte ") and expect in str(e.value), str(e.value)
    if where != "column":
        assert f"at byte {second}:" in str(e.value)
    else:  # only the columns read count, as in version 1 and text
        assert len(read_frames(p, columns=["x", "y"])) == 3


def test_a_non_finite_value_written_compressed_is_refused_when_its_column_is_read(tmp_path):
    p = tmp_path / "nan.bin"
    x = np.linspace(0, 1, 50)
    x[17] = np.nan
    write_dump(p, 0, {"x": x, "y": np.zeros(50)}, BOX, binary=True, compressed=True)
    with pytest.raises(DumpError, match=r"corrupt atom row in step 0: not a finite number \(nan\) in column 'x'"):
        read_frames(p)
    assert read_frames(p, columns=["y"])[0].natoms == 50
