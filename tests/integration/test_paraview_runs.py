"""``run`` writes ParaView series by default, for both engines; the drum turns as LIGGGHTS turns it.

A small drum with an STL wall and lifters, run by the real ``liggghts`` binary (a few seconds) and by
the numpy engine (the same scene and steps). The files are read back with the independent reader
``tests/vtp_reader.py``.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from vtp_reader import read_pvd, read_vtp

from liggghts_drum import paraview
from liggghts_drum.cli import main
from liggghts_drum.frames import iter_frames
from liggghts_drum.scene import derive, load

SCENE = """
name = "pv_small"
[drum]
diameter_m = 0.060
length_m = 0.016
rpm = 10.0
wall = "mesh"
facets = 60
end_caps = "periodic"
[lifters]
enabled = true
[particles]
count = 120
diameter_m = 0.004
[run]
settle_s = 0.06
revolutions = 0.03
dump_interval_s = 0.03
restart_interval_s = 1.0
dump_mesh = true
"""


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("pv")
    toml = root / "scene.toml"
    toml.write_text(SCENE)
    out = {}
    for engine in ("liggghts", "numpy"):
        out[engine] = root / engine
        assert main(["run", str(toml), "-o", str(out[engine]), "--engine", engine, "-q", "--no-analysis"]) == 0
    return load(toml), out


@pytest.mark.liggghts
def test_run_writes_the_particles_of_every_dump_exactly(runs):
    scene, out = runs
    d = derive(scene)
    for engine, run in out.items():
        frames = list(iter_frames(paraview.run_dumps(run)))
        series = read_pvd(run / "paraview" / "particles.pvd")
        assert len(series) == len(frames) == d.total_steps // d.dump_every_steps + 1, engine
        n_lifters = d.n_lifter_lines * d.n_lifter_per_line
        for (t, path), frame in zip(series, frames):
            v = read_vtp(path)
            assert t == frame.step * d.dt_s
            grains = v["point_data"]["type"] != paraview.LIFTER_TYPE
            assert v["n_points"] == v["n_verts"] == d.n_particles + n_lifters and grains.sum() == frame.natoms
            assert np.array_equal(v["points"][grains], np.column_stack([frame["x"], frame["y"], frame["z"]]))
            vel = np.column_stack([frame["vx"], frame["vy"], frame["vz"]])
            assert np.array_equal(v["point_data"]["velocity"][grains], vel)
            # the lifter spheres: centres on the wall, turned with the drum, moving with it, ids after the grains'
            lp, lv = v["points"][~grains], v["point_data"]["velocity"][~grains]
            assert np.allclose(np.hypot(lp[:, 0], lp[:, 1]), 0.5 * scene.drum.diameter_m)
            omega = paraview._model(scene).drum_omega(frame.step)
            assert np.allclose(lv[:, :2], omega * np.column_stack([-lp[:, 1], lp[:, 0]]))
            assert set(v["point_data"]["body"][~grains]) == {paraview.LIFTER_BODY}
            assert v["point_data"]["id"][~grains].min() > v["point_data"]["id"][grains].max()
            angle = v["field"]["drum_angle_rad"]
            first = paraview.LifterSpheres.of(scene).points[0]
            c, s_ = math.cos(angle), math.sin(angle)
            assert np.allclose(lp[0], [c * first[0] - s_ * first[1], s_ * first[0] + c * first[1], first[2]])
        # the bed moved: the last frame is not the first
        assert not np.array_equal(read_vtp(series[0][1])["points"], read_vtp(series[-1][1])["points"])


@pytest.mark.liggghts
def test_drum_series_matches_the_mesh_liggghts_turned(runs):
    """Our drum at each dump step has the vertices of LIGGGHTS' own ``dump mesh/stl`` of that step."""
    scene, out = runs
    d = derive(scene)
    run = out["liggghts"]
    series = read_pvd(run / "paraview" / "drum.pvd")
    compared = 0
    for t, path in series:
        step = round(t / d.dt_s)
        stl = run / "dumps" / f"drum.{step}.stl"
        if not stl.exists():
            continue
        theirs = np.array(
            [ln.split()[1:] for ln in stl.read_text().splitlines() if ln.strip().startswith("vertex")], dtype=float
        )
        v = read_vtp(path)
        shell = v["cell_data"]["part"] == paraview.PART_SHELL
        mine = v["points"][np.unique(np.concatenate([v["polys"][i] for i in np.flatnonzero(shell)]))]
        # every vertex LIGGGHTS has is one of ours, to its STL print precision
        gap = np.min(np.linalg.norm(theirs[:, None, :] - mine[None, :, :], axis=2), axis=1)
        assert gap.max() < 1e-6, (t, gap.max())
        assert len(np.unique(np.round(theirs, 6), axis=0)) == len(mine)
        want = 2 * math.pi * scene.drum.rpm / 60 * max(0.0, t - d.settle_steps * d.dt_s)
        assert v["field"]["drum_angle_rad"] == pytest.approx(want, abs=1e-12)
        compared += 1
    assert compared == len(series) >= 3
    assert read_vtp(series[-1][1])["field"]["drum_angle_rad"] > 0.1  # it turned


@pytest.mark.liggghts
def test_numpy_engine_gives_the_same_series_shape(runs):
    _, out = runs
    a, b = (out[e] / "paraview" for e in ("liggghts", "numpy"))
    assert (
        sorted(p.name for p in a.iterdir())
        == sorted(p.name for p in b.iterdir())
        == [
            "drum",
            "drum.pvd",
            "particles",
            "particles.pvd",
        ]
    )
    for role in ("particles", "drum"):
        sa, sb = read_pvd(a / f"{role}.pvd"), read_pvd(b / f"{role}.pvd")
        assert [t for t, _ in sa] == [t for t, _ in sb]
        for (_, pa), (_, pb) in zip(sa, sb):
            va, vb = read_vtp(pa), read_vtp(pb)
            assert (va["n_points"], va["n_verts"], va["n_polys"]) == (vb["n_points"], vb["n_verts"], vb["n_polys"])
            assert sorted(va["point_data"]) == sorted(vb["point_data"])
            if role == "drum":  # the same scene turns the same geometry
                assert np.array_equal(va["points"], vb["points"])


PVPYTHON_SCRIPT = """
import json, sys
from paraview.simple import PVDReader
out = {}
for role in ("particles", "drum"):
    r = PVDReader(FileName=sys.argv[1] + "/" + role + ".pvd")
    ts = list(r.TimestepValues)
    r.UpdatePipeline(ts[-1])
    info = r.GetDataInformation()
    out[role] = {"times": ts, "points": info.GetNumberOfPoints(), "cells": info.GetNumberOfCells(),
                 "arrays": sorted(r.PointData.keys()), "bounds": list(info.GetBounds())}
print(json.dumps(out))
"""


@pytest.mark.liggghts
@pytest.mark.skipif(shutil.which("pvpython") is None, reason="ParaView (pvpython) not installed (optional)")
def test_paraview_itself_reads_the_series(runs, tmp_path):
    """ParaView's own PVDReader: our times, the last frame's point count, arrays and extent."""
    scene, out = runs
    script = tmp_path / "read.py"
    script.write_text(PVPYTHON_SCRIPT)
    folder = out["liggghts"] / "paraview"
    r = subprocess.run(["pvpython", str(script), str(folder)], capture_output=True, text=True, timeout=300)
    got = json.loads(r.stdout.strip().splitlines()[-1])
    for role in ("particles", "drum"):
        series = read_pvd(folder / f"{role}.pvd")
        assert got[role]["times"] == [t for t, _ in series]
        last = read_vtp(series[-1][1])
        assert got[role]["points"] == last["n_points"] and got[role]["cells"] == last["n_verts"] + last["n_polys"]
        assert set(last["point_data"]) <= set(got[role]["arrays"])
        lo, hi = last["points"].min(axis=0), last["points"].max(axis=0)
        assert np.allclose(got[role]["bounds"], np.column_stack([lo, hi]).ravel(), rtol=0, atol=1e-12)
    assert got["particles"]["points"] == derive(scene).n_particles


_CLIENT = """
import json, sys
out = {}
try:
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(sys.argv[2])
    r.Update()
    o = r.GetOutput()
    out["vtk"] = {"n": o.GetNumberOfPoints(), "x0": vtk_to_numpy(o.GetPoints().GetData())[0].tolist(),
                  "types": sorted(set(vtk_to_numpy(o.GetPointData().GetArray("type")).tolist()))}
except ImportError:
    pass
try:
    from ovito.io import import_file
    p = import_file(sys.argv[1])
    d = p.compute(p.source.num_frames - 1)
    out["ovito"] = {"frames": p.source.num_frames, "n": d.particles.count,
                    "x0": [float(c) for c in d.particles.positions[0]]}
except ImportError:
    pass
print(json.dumps(out))
"""


@pytest.mark.liggghts
def test_real_clients_read_the_series(runs):
    """VTK's own reader and OVITO's read our files (each where it is installed: CLIENT_PYTHON, or this one).

    ``CLIENT_PYTHON=/path/to/python`` names an interpreter with ``vtk`` and ``ovito``; by default
    ``.venv-clients`` (``./setup.sh --with-clients``: ~600 MB, so neither is a dependency); without
    either, the test skips.
    """
    import json
    import os
    import subprocess

    scene, out = runs
    run = out["liggghts"]
    series = read_pvd(run / "paraview" / "particles.pvd")
    last = read_vtp(series[-1][1])
    local = Path(__file__).resolve().parents[2] / ".venv-clients" / "bin" / "python"  # ./setup.sh --with-clients
    py = os.environ.get("CLIENT_PYTHON") or (str(local) if local.exists() else sys.executable)
    res = subprocess.run(
        [py, "-c", _CLIENT, str(run / "paraview" / "particles.pvd"), str(series[-1][1])],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    got = json.loads(res.stdout)
    if not got:
        pytest.skip("neither vtk nor ovito is importable (set CLIENT_PYTHON to an interpreter that has them)")
    if "vtk" in got:
        assert got["vtk"]["n"] == last["n_points"] and got["vtk"]["x0"] == last["points"][0].tolist()
        assert got["vtk"]["types"] == sorted(set(last["point_data"]["type"].tolist()))
    if "ovito" in got:
        assert got["ovito"]["frames"] == len(series) and got["ovito"]["n"] == last["n_points"]
        assert got["ovito"]["x0"] == pytest.approx(last["points"][0].tolist(), abs=0)
