"""Dump reader/writer: round trips, globs, .gz, changing atom counts, truncated/corrupt/empty
files, clumps."""

import gzip
import shutil
from pathlib import Path

import numpy as np
import pytest

from liggghts_drum.frames import DumpError, expand_paths, iter_frames, read_frames, text, write_dump
from liggghts_drum.frames.bodies import collapse_bodies

DATA = Path(__file__).resolve().parents[1] / "data"
TINY = DATA / "liggghts_tiny" / "dump.tiny.txt.gz"
BOX = [[-0.05, 0.05], [-0.05, 0.05], [-0.01, 0.01]]


def cols(n, seed=0):
    rng = np.random.default_rng(seed)
    return {
        "id": np.arange(1, n + 1),
        "type": np.ones(n, dtype=int),
        "x": rng.normal(size=n) * 0.01,
        "y": rng.normal(size=n) * 0.01,
        "z": rng.normal(size=n) * 0.01,
        "vx": rng.normal(size=n),
        "radius": np.full(n, 0.0015),
    }


@pytest.fixture(params=["numpy", "pandas"])
def parser(request, monkeypatch):
    """Each block parsed by numpy's loadtxt (small blocks) or by pandas (large ones): same answers."""
    monkeypatch.setattr(text, "SMALL_BLOCK_VALUES", 10**12 if request.param == "numpy" else 0)
    return request.param


def frames_file(path, n_frames, n_atoms) -> bytes:
    """Write ``n_frames`` frames of ``n_atoms`` rows (steps 0, 1, ...) and return the bytes."""
    for k in range(n_frames):
        write_dump(path, k, cols(n_atoms, k), BOX, append=k > 0)
    return Path(path).read_bytes()


@pytest.mark.usefixtures("parser")
def test_round_trip_and_changing_atom_counts(tmp_path):
    p = tmp_path / "d.txt"
    for k, n in enumerate([5, 3, 0, 7]):
        write_dump(p, 100 * k, cols(n, k), BOX, boundary=("ff", "ff", "pp"), append=k > 0, float_format="%.17g")
    frames = read_frames(p)
    assert [f.step for f in frames] == [0, 100, 200, 300]
    assert [f.natoms for f in frames] == [5, 3, 0, 7]
    f = frames[3]
    ref = cols(7, 3)
    np.testing.assert_array_equal(f["x"], ref["x"])  # %.17g is exact
    assert f["id"].dtype == np.int64 and f["x"].dtype == np.float64
    assert f.periodic(2) and not f.periodic(0)
    np.testing.assert_allclose(f.box, BOX)
    assert f.line == 1 + (9 + 5) + (9 + 3) + (9 + 0)


def test_columns_by_name_and_subset(tmp_path):
    p = tmp_path / "d.txt"
    c = cols(4)
    reordered = {k: c[k] for k in ["vx", "radius", "x", "id", "type", "y", "z"]}
    write_dump(p, 1, reordered, BOX)
    (f,) = read_frames(p, columns=["x", "id"])
    assert f.names == ["x", "id"]
    np.testing.assert_allclose(f["x"], c["x"], rtol=1e-5)
    with pytest.raises(DumpError, match="lacks column"):
        read_frames(p, columns=["mass"])
    (g,) = list(iter_frames(p, columns=["x"], optional=["mass", "vx"]))
    assert set(g.names) == {"x", "vx"}


def test_glob_natural_order_and_gz(tmp_path):
    for step in (1000, 200, 30):
        write_dump(tmp_path / f"dump.{step}.txt", step, cols(3), BOX)
    gz = tmp_path / "dump.5000.txt.gz"
    write_dump(gz, 5000, cols(3), BOX)
    assert gz.read_bytes()[:2] == b"\x1f\x8b"
    steps = [f.step for f in iter_frames(str(tmp_path / "dump.*.txt*"))]
    assert steps == [30, 200, 1000, 5000]
    # a shell-expanded (lexicographic) list is put back in step order
    lex = [str(tmp_path / f"dump.{s}.txt") for s in (1000, 200, 30)]
    assert expand_paths(lex) == [lex[2], lex[1], lex[0]]
    with pytest.raises(FileNotFoundError):
        expand_paths(str(tmp_path / "nothing*.txt"))


def test_truncated_last_frame_is_dropped_with_warning(tmp_path):
    p = tmp_path / "d.txt"
    text = frames_file(p, 3, 50)
    box = text.rfind(b"ITEM: BOX")
    for cut in (len(text) - 37, len(text) - 50 * 30, box, box + 32, text.rfind(b"ITEM: ATOMS") + 20):
        q = tmp_path / f"t{cut}.txt"
        q.write_bytes(text[:cut])
        with pytest.warns(UserWarning, match="truncated last frame"):
            frames = read_frames(q)
        assert [f.step for f in frames] == [0, 1]
        assert frames[-1].natoms == 50


def test_truncated_gz_member(tmp_path):
    p = tmp_path / "d.txt"
    text = frames_file(p, 3, 40)
    gz = tmp_path / "d.txt.gz"
    gz.write_bytes(gzip.compress(text[: len(text) - 100]))
    with pytest.warns(UserWarning, match="truncated"):
        assert [f.step for f in read_frames(gz)] == [0, 1]


@pytest.mark.usefixtures("parser")
def test_corrupt_frame_names_file_and_line(tmp_path):
    p = tmp_path / "d.txt"
    frames_file(p, 3, 10)
    lines = p.read_text().splitlines(keepends=True)
    bad = 19 + 9 + 4  # 1-based line of the 4th atom row of frame 2
    assert not lines[bad - 1].startswith("ITEM")
    lines[bad - 1] = lines[bad - 1].replace(" ", " x", 1)
    q = tmp_path / "bad.txt"
    q.write_text("".join(lines))
    with pytest.raises(DumpError) as e:
        read_frames(q)
    assert e.value.line == bad and e.value.path == str(q)
    assert f"bad.txt:{bad}:" in str(e.value)
    assert isinstance(e.value, ValueError)


@pytest.mark.usefixtures("parser")
def test_corrupt_extra_field_and_missing_rows(tmp_path):
    p = tmp_path / "d.txt"
    frames_file(p, 2, 6)
    lines = p.read_text().splitlines(keepends=True)
    extra = lines.copy()
    extra[11] = extra[11].rstrip("\n") + "7.0 \n"  # 3rd row of frame 1 gains a field
    q = tmp_path / "extra.txt"
    q.write_text("".join(extra))
    with pytest.raises(DumpError) as e:
        read_frames(q)
    assert e.value.line == 12
    short = lines[:12] + lines[13:]  # frame 1 loses a row but frame 2 follows: not a truncation
    q.write_text("".join(short))
    with pytest.raises(DumpError, match="5 atom rows, header says 6"):
        read_frames(q)
    more = lines[:12] + [lines[12]] + lines[12:]  # frame 1 gains a row
    q.write_text("".join(more))
    with pytest.raises(DumpError, match="7 atom rows, header says 6") as e:
        read_frames(q)
    assert e.value.line == 10


@pytest.mark.usefixtures("parser")
def test_a_hash_in_a_row_is_corrupt_not_a_comment(tmp_path):
    p = tmp_path / "d.txt"
    write_dump(p, 0, cols(4), BOX)
    lines = p.read_text().splitlines(keepends=True)
    lines[10] = lines[10].replace(" ", " #", 1)  # 2nd atom row
    p.write_text("".join(lines))
    with pytest.raises(DumpError, match=r"d.txt:11: .*not a finite number"):
        read_frames(p)


@pytest.mark.usefixtures("parser")
def test_nan_value_is_corrupt(tmp_path):
    p = tmp_path / "d.txt"
    c = cols(4)
    c["vx"][2] = np.nan
    write_dump(p, 0, c, BOX)
    with pytest.raises(DumpError, match=r"d.txt:12: .*not a finite number"):
        read_frames(p)


def test_empty_and_blank_files(tmp_path):
    (tmp_path / "empty.txt").write_bytes(b"")
    assert read_frames(tmp_path / "empty.txt") == []
    gz = tmp_path / "empty.txt.gz"
    gz.write_bytes(gzip.compress(b""))
    assert read_frames(gz) == []
    (tmp_path / "junk.txt").write_text("hello\n")
    with pytest.raises(DumpError, match="junk.txt:1: expected 'ITEM: TIMESTEP'"):
        read_frames(tmp_path / "junk.txt")


@pytest.mark.usefixtures("parser")
def test_whitespace_variants_parse(tmp_path):
    p = tmp_path / "w.txt"
    p.write_text(
        "ITEM: TIMESTEP\n7\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n"
        "0 1\n0 1\n0 1\nITEM: ATOMS id x y\n  1   0.5 0.25\n2 0.125\t0.75\n"
    )
    (f,) = read_frames(p)
    np.testing.assert_allclose(f["y"], [0.25, 0.75])


@pytest.mark.usefixtures("parser")
def test_real_liggghts_dump():
    frames = read_frames(TINY)
    assert len(frames) == 26
    assert frames[0].step == 0 and frames[-1].step == 50000
    assert {f.natoms for f in frames} == {162}
    f = frames[-1]
    assert f.names == ["id", "type", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz", "radius", "mass"]
    assert f.boundary == ("ff", "ff", "pp")
    rho = np.hypot(f["x"], f["y"])
    assert rho.max() + f["radius"].max() < 0.0252  # inside the 25 mm drum (soft overlap)
    np.testing.assert_allclose(f["mass"], 2500 * 4 / 3 * np.pi * 0.0015**3, rtol=1e-5)
    assert sorted(f["id"]) == list(range(1, 163))


def test_collapse_bodies_volume_weighted_with_body_mass_rows():
    from liggghts_drum.frames import Frame

    # body 1: spheres of volume 1 : 3 straddling the periodic z boundary at ±0.01; body 2 single.
    # As LIGGGHTS writes it, every row of a body carries the whole body's mass (here 4).
    r2 = 0.001 * 3 ** (1 / 3)
    c = {
        "id": np.array([1, 2, 3, 4]),
        "mol": np.array([1, 1, 0, 2]),
        "x": np.array([0.0, 0.004, 0.02, 0.03]),
        "y": np.zeros(4),
        "z": np.array([0.0095, -0.0095, 0.0, 0.0]),
        "vx": np.array([1.0, 2.0, 5.0, 7.0]),
        "omegaz": np.array([3.0, 3.0, 0.0, 1.0]),
        "radius": np.array([0.001, r2, 0.001, 0.001]),
        "mass": np.array([4.0, 4.0, 1.0, 2.0]),
    }
    fr = Frame(step=0, box=np.array(BOX), boundary=("ff", "ff", "pp"), columns=c)
    b = collapse_bodies(fr)
    assert b.natoms == 3
    i1 = list(b["id"]).index(1)
    assert b["x"][i1] == pytest.approx(0.003)
    assert b["z"][i1] == pytest.approx(-0.0095 + 0.25 * 0.001) or b["z"][i1] == pytest.approx(0.0095 + 0.75 * 0.001)
    assert b["vx"][i1] == pytest.approx(1.75)
    assert b["omegaz"][i1] == pytest.approx(3.0)
    assert b["mass"][i1] == pytest.approx(4.0)
    assert b["radius"][i1] == pytest.approx((0.001**3 + r2**3) ** (1 / 3))
    assert sorted(b["vx"]) == [1.75, 5.0, 7.0]


def test_gz_file_cut_short_is_an_error_at_the_line_where_it_ends(tmp_path):
    """A .gz whose compressed stream itself ends early is an incomplete copy: how much it lost is
    unknown, so it is refused (DumpError, exit 2) at the line where the readable data ends."""
    p = tmp_path / "d.txt.gz"
    data = frames_file(p, 4, 3000)
    q = tmp_path / "cut.txt.gz"
    q.write_bytes(data[: int(len(data) * 0.9)])
    with pytest.raises(DumpError, match=r"cut\.txt\.gz:\d+: the compressed stream ends here") as e:
        read_frames(q)
    assert 3 * 3009 < e.value.line <= 4 * 3009
    (tmp_path / "notgz.txt.gz").write_bytes(b"plain text\n")
    with pytest.raises(DumpError, match=r"notgz\.txt\.gz:1: not a valid gzip file"):
        read_frames(tmp_path / "notgz.txt.gz")


@pytest.mark.liggghts
def test_tiny_deck_reproduces_committed_dump(tmp_path):
    """The committed dump is what tests/data/liggghts_tiny/in.liggghts makes (< 1 s CPU)."""
    from proc import run

    deck = TINY.parent / "in.liggghts"
    shutil.copy(deck, tmp_path / "in.liggghts")
    run(["liggghts", "-in", "in.liggghts", "-log", "log.liggghts", "-echo", "none"], cwd=tmp_path, timeout=120)
    new, old = read_frames(tmp_path / "dump.tiny.txt"), read_frames(TINY)
    assert [f.step for f in new] == [f.step for f in old]
    for a, b in zip(new, old):
        ia, ib = np.argsort(a["id"]), np.argsort(b["id"])
        for c in ("x", "y", "vx", "omegaz"):
            np.testing.assert_allclose(a[c][ia], b[c][ib], rtol=1e-4, atol=1e-7)
