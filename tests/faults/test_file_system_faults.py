"""Class: every file-system failure is a one-line error, never a traceback (issue 24 § 2).

One handler (:func:`liggghts_drum.cli._file_system_error`, in ``main``) prints every ``OSError``
that reaches the command line as ``error: <path>: <reason>``: exit status 2 when it came before any
work (a read-only ``-o``, ``-o`` under a regular file, a symlink loop), 1 when it stopped a run. A
run's layer (:meth:`liggghts_drum.engines.Engine.run`) records the attempt ``interrupted`` first and
names its folder, and ``run.json`` is written in place when the disk has no room for the atomic
copy (:meth:`liggghts_drum.runfolder.RunFolder.write`), so it is never left ``running``. LIGGGHTS
does not check its writes: an attempt that left empty dumps or restarts, or a full disk, lost
output (:func:`liggghts_drum.engines.lost_output`) and resumes from its newest complete restart.

A read-only folder is a read-only tmpfs as root (root writes through mode bits), else mode 0555;
the disk-full run is a 600 kB tmpfs (root only, both engines), and a monkeypatched ENOSPC everywhere.
"""

import errno
import json
import os
import subprocess

import pytest
from faultkit import ROOT, SMALL, short_small_toml

from liggghts_drum.analysis.synthetic import rigid_beds, write_bed_dump
from liggghts_drum.cli import main
from liggghts_drum.runfolder import RunFolder
from liggghts_drum.scene import load, write_identity

DEMO = ROOT / "reference" / "third2010" / "demo.toml"


def _mount_tmpfs(path, options):
    path.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True)
    return r.returncode == 0


@pytest.fixture
def read_only(tmp_path):
    """A folder nothing can be written into, also by root."""
    ro = tmp_path / "ro"
    if os.geteuid() != 0:
        ro.mkdir()
        ro.chmod(0o555)
        yield ro
        ro.chmod(0o755)
        return
    if not _mount_tmpfs(ro, "ro,size=64k"):
        pytest.skip("cannot mount a read-only tmpfs here")
    yield ro
    subprocess.run(["umount", str(ro)], check=True)


@pytest.fixture
def tiny_disk(tmp_path):
    """A 600 kB file system (root only): a short run of the small scene fills it, on either engine."""
    disk = tmp_path / "disk"
    if os.geteuid() != 0 or not _mount_tmpfs(disk, "size=600k"):
        pytest.skip("needs root to mount a 600 kB tmpfs")
    yield disk
    subprocess.run(["umount", "-l", str(disk)], check=True)


@pytest.fixture
def inputs(tmp_path):
    """A few dumps, a run folder of them (for vtk), a regular file and a symlink loop."""
    (tmp_path / "d").mkdir()
    for s in range(0, 3000, 1000):
        write_bed_dump(tmp_path / "d" / f"dump.{s}.txt", 1, rigid_beds(0, 300), step0=s)
    run = tmp_path / "run"
    (run / "dumps").mkdir(parents=True)
    write_identity(run, load(SMALL))
    for f in (tmp_path / "d").iterdir():
        (run / "dumps" / f.name).write_bytes(f.read_bytes())
    (tmp_path / "afile").write_text("")
    os.symlink(tmp_path / "loop2", tmp_path / "loop1")
    os.symlink(tmp_path / "loop1", tmp_path / "loop2")
    (tmp_path / "scene.toml").write_text(short_small_toml())
    return tmp_path


def _argv(case, tmp, out):
    return {
        "convert-dumps": ["convert-dumps", str(tmp / "d" / "dump.0.txt"), "-o", out],
        "vtk": ["vtk", str(tmp / "run"), "-o", out],
        "sweep -w": ["sweep", str(DEMO), "-w", out, "-q"],
        "slipmap --criterion": ["slipmap", "--criterion", "-o", out],
        "crosscheck": ["crosscheck", "--quick", "-o", out],
        "render": ["render", str(tmp / "scene.toml"), "-o", out],
    }[case]


def _refused(capsys, argv, path_in_line):
    status = main(argv)
    err = capsys.readouterr().err
    errors = [ln for ln in err.splitlines() if ln.startswith("error: ")]
    assert status == 2, err
    assert len(errors) == 1 and errors[0] == err.strip().splitlines()[-1], err  # one line, the last
    assert "Traceback" not in err
    assert path_in_line in errors[0], errors[0]
    return errors[0]


READ_ONLY_CASES = ["convert-dumps", "vtk", "sweep -w", "slipmap --criterion", "crosscheck"]


@pytest.mark.parametrize("case", READ_ONLY_CASES)
def test_a_read_only_output_folder_is_one_line_exit_2(capsys, inputs, read_only, case):
    out = str(read_only / "out")
    line = _refused(capsys, _argv(case, inputs, out), "out")
    assert line.endswith(("Read-only file system", "Permission denied")), line
    assert not os.listdir(read_only)


@pytest.mark.parametrize("case", ["convert-dumps", "vtk", "sweep -w", "slipmap --criterion", "render"])
def test_output_under_a_regular_file_is_one_line_exit_2(capsys, inputs, case):
    line = _refused(capsys, _argv(case, inputs, str(inputs / "afile" / "out")), "afile")
    assert "Not a directory" in line or "this is a file" in line or "(Not a directory)" in line, line


@pytest.mark.parametrize("case", ["convert-dumps", "vtk", "sweep -w", "slipmap --criterion", "render"])
def test_output_through_a_symlink_loop_is_one_line_exit_2(capsys, inputs, case):
    line = _refused(capsys, _argv(case, inputs, str(inputs / "loop1")), "loop1")
    assert "Too many levels of symbolic links" in line or "leads nowhere" in line, line


@pytest.mark.parametrize(
    "argv",
    [["vtk", "{t}/loop1"], ["analyze", "{t}/loop1", "-o", "{t}/out", "--rpm", "10", "--drum-diameter-m", "0.1"]],
    ids=["vtk", "analyze"],
)
def test_input_through_a_symlink_loop_is_one_line_exit_2(capsys, inputs, argv):
    line = _refused(capsys, [a.format(t=inputs) for a in argv], "loop1")
    assert "Too many levels of symbolic links" in line


# ----------------------------------------------------------------------------- during a run


def test_run_json_is_written_in_place_when_the_disk_has_no_room_for_a_copy(tmp_path, monkeypatch, caplog):
    import liggghts_drum.runfolder as rf

    folder = RunFolder(tmp_path / "run")
    folder.path.mkdir()
    big = {"status": "running", "scene": {f"key{i}": [i, i + 1] for i in range(100)}}
    rf.write_json(folder.record_file, big)
    size = folder.record_file.stat().st_size

    def full(path, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(rf, "write_json", full)
    folder.write({**big, "status": "interrupted", "reason": "disk full"})
    assert json.loads(folder.record_file.read_text())["status"] == "interrupted"
    assert "written in place, compact (No space left on device)" in caplog.text
    # The file keeps its size: a longer record (the attempt's end after a compact tally) fits too.
    assert folder.record_file.stat().st_size == size
    folder.write({**big, "status": "interrupted", "reason": "disk full " + "x" * 500, "attempts": [{"n": 1}] * 20})
    assert json.loads(folder.record_file.read_text())["attempts"] == [{"n": 1}] * 20
    # A record longer than the old file is never written half over it: the error is raised.
    with pytest.raises(OSError):
        folder.write({**big, "more": "x" * 10_000})
    assert json.loads(folder.record_file.read_text())["status"] == "interrupted"


def test_a_disk_error_during_a_run_is_recorded_and_exit_1(tmp_path, capsys, monkeypatch):
    """The numpy engine's solver writing into a full disk: the attempt is interrupted, not running."""
    from liggghts_drum.engine.runner import NumpyEngine

    def execute(self, scene, folder, job, **kw):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(folder.path / "dumps" / "dump.100.txt"))

    monkeypatch.setattr(NumpyEngine, "execute", execute)
    scene = tmp_path / "scene.toml"
    scene.write_text(short_small_toml())
    out = tmp_path / "run"
    status = main(["run", str(scene), "-o", str(out), "--engine", "numpy", "-q", "--no-vtk"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 1 and "Traceback" not in "\n".join(err)
    assert err[-1] == (
        f"error: {out / 'dumps' / 'dump.100.txt'}: No space left on device (run folder {out} left resumable: "
        "run the same command again)"
    )
    rec = json.loads((out / "run.json").read_text())
    assert rec["status"] == "interrupted" and "No space left on device" in rec["reason"]
    assert RunFolder(out).state()[0] == "interrupted"  # a sweep resumes it, never counts it failed


@pytest.mark.parametrize(
    "engine, why",
    [
        pytest.param("liggghts", "output of this attempt lost", marks=pytest.mark.liggghts),  # LIGGGHTS writes on
        ("numpy", "No space left on device"),  # Python's own write raises
    ],
)
def test_disk_full_during_a_run_is_exit_1_recorded_and_resumes(runs, tmp_path, tiny_disk, engine, why):
    scene = tmp_path / "scene.toml"
    text = short_small_toml()
    if engine == "numpy":
        # the numpy engine takes ~15x LIGGGHTS' time a step: half the run, written twice as often, fills the
        # disk as soon (after its first restart, so that it resumes from a step > 0)
        text = text.replace("revolutions = 0.2", "revolutions = 0.1").replace(
            "dump_interval_s = 0.05", "dump_interval_s = 0.025"
        )
        text = text.replace("restart_interval_s = 0.5", "restart_interval_s = 0.2")
        assert "revolutions = 0.1" in text and "dump_interval_s = 0.025" in text and "restart_interval_s = 0.2" in text
    scene.write_text(text)
    out = tiny_disk / "run"
    r = runs.run("run", scene, "-o", out, "--engine", engine, "-q", "--no-vtk", timeout=600)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[-1].startswith(f"error: {out}: No space left on device"), r.stderr
    assert lines[-1].endswith(f"(run folder {out} left resumable: run the same command again)")
    rec = json.loads((out / "run.json").read_text())
    assert rec["status"] == "interrupted" and why in rec["reason"]
    # Room again: it resumes from its newest complete restart (not the cut one) and finishes.
    if engine == "liggghts":
        assert rec["attempts"][-1]["wall_s"] > 0  # its cost is kept (the solver ended)
    subprocess.run(["mount", "-o", "remount,size=16m", str(tiny_disk)], check=True)
    again = runs.run("run", scene, "-o", out, "--engine", engine, "-q", "--no-vtk", timeout=600)
    assert again.returncode == 0, again.stderr
    rec = json.loads((out / "run.json").read_text())
    assert rec["status"] == "ok" and rec["attempts"][-1]["resumed_from_step"] > 0
    assert (out / "analysis" / "summary.json").exists()
    assert all(p.stat().st_size > 0 for p in (out / "dumps").glob("dump.*.txt"))


def test_a_sweep_point_stopped_by_the_disk_is_resumable_not_failed(tmp_path, monkeypatch, caplog):
    """A sweep's worker records the point interrupted (exit 3 to its pool), never failed with a traceback."""
    import liggghts_drum.sweep.execute as execute
    import liggghts_drum.workflow as workflow
    from liggghts_drum.sweep import Workspace, load_sweep

    sweep = load_sweep(DEMO, workspace=tmp_path / "ws")
    ws = Workspace(sweep.workspace)
    ws.prepare(sweep)
    digest = sweep.points[0].digest

    def full(scene, folder, **kw):  # the point's RunFolder, passed down with its lock
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(folder.path / "dumps"))

    monkeypatch.setattr(workflow, "run_scene", full)
    assert execute.run_point(ws.point_dir(digest)) == 3
    point = json.loads((ws.point_dir(digest) / "point.json").read_text())
    assert point["status"] == "interrupted" and point["reason"].endswith("dumps: No space left on device")
    assert ws.status(digest)[0] == "interrupted"
    assert "Traceback" not in caplog.text and "No space left on device (point folder" in caplog.text
