"""ParaView series (liggghts_drum/paraview.py): read back with an independent reader, values exact.

The reader (``tests/vtp_reader.py``) knows only the VTK XML format, not the writer's code;
``tests/integration/test_paraview_runs.py`` reads the files of real runs of both engines with it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from vtp_reader import read_pvd, read_vtp

from liggghts_drum import paraview
from liggghts_drum.cli import main
from liggghts_drum.frames import iter_frames, write_dump
from liggghts_drum.runfolder import RunFolder
from liggghts_drum.scene import derive, from_dict


def drum_angle(points: np.ndarray, facets: int) -> float:
    """The shell's turn from its vertices: the vertex nearest angle 0 at t = 0, modulo a facet."""
    phi = np.arctan2(points[:, 1], points[:, 0])
    step = 2 * math.pi / facets
    return float(np.median(np.mod(phi + 0.5 * step, step) - 0.5 * step))


def _scene(**over):
    data = {
        "name": "pv",
        "drum": {"diameter_m": 0.06, "length_m": 0.02, "rpm": 10.0},
        "particles": {"count": 40, "diameter_m": 0.004},
        "run": {"settle_s": 0.1, "revolutions": 0.1, "dump_interval_s": 0.05},
    }
    for dotted, v in over.items():
        sec, _, key = dotted.partition(".")
        data.setdefault(sec, {})[key] = v
    return from_dict(data)


def _fake_run(tmp_path: Path, scene, steps, *, binary=False, clumps=False) -> Path:
    """A run folder as either engine leaves it: scene.toml and one dump per step."""
    folder = RunFolder(tmp_path / "run")
    folder.path.mkdir()
    with folder.lock():
        folder.claim(scene)
    (folder.path / "dumps").mkdir()
    rng = np.random.default_rng(7)
    n = 12
    for step in steps:
        cols = {"id": np.arange(1, n + 1), "type": np.ones(n, dtype=int)}
        if clumps:
            cols["mol"] = np.repeat(np.arange(1, n // 2 + 1), 2)
        for c in ("x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz"):
            cols[c] = rng.uniform(-0.02, 0.02, n)
        cols["radius"] = rng.uniform(0.0019, 0.0021, n)
        cols["mass"] = rng.uniform(1e-4, 2e-4, n)
        ext = "bin" if binary else "txt"
        box = [[-0.04, 0.04], [-0.04, 0.04], [-0.01, 0.01]]
        write_dump(folder.path / "dumps" / f"dump.{step:010d}.{ext}", step, cols, box, binary=binary)
    return folder.path


@pytest.mark.parametrize("binary", [False, True])
def test_particles_come_back_exactly_from_text_and_binary_dumps(tmp_path, binary):
    scene = _scene()
    d = derive(scene)
    steps = [0, d.dump_every_steps, 2 * d.dump_every_steps]
    run = _fake_run(tmp_path, scene, steps, binary=binary, clumps=True)
    result = paraview.write_run(run)
    assert result["frames"] == 3 and result["written"] == 3
    series = read_pvd(run / "paraview" / "particles.pvd")
    assert [t for t, _ in series] == [s * d.dt_s for s in steps]
    frames = list(iter_frames(paraview.run_dumps(run)))
    for (t, path), frame in zip(series, frames):
        v = read_vtp(path)
        n = frame.natoms
        assert v["n_points"] == v["n_verts"] == n and v["n_polys"] == 0
        assert [list(c) for c in v["verts"]] == [[i] for i in range(n)]
        assert np.array_equal(v["points"], np.column_stack([frame["x"], frame["y"], frame["z"]]))
        pd = v["point_data"]
        assert np.array_equal(pd["velocity"], np.column_stack([frame["vx"], frame["vy"], frame["vz"]]))
        assert np.array_equal(
            pd["angular_velocity"], np.column_stack([frame[c] for c in ("omegax", "omegay", "omegaz")])
        )
        assert np.array_equal(pd["id"], frame["id"]) and np.array_equal(pd["body"], frame["mol"])
        assert np.array_equal(pd["radius"], frame["radius"]) and np.array_equal(pd["diameter"], 2 * frame["radius"])
        assert np.array_equal(pd["mass"], frame["mass"])
        assert v["field"]["TimeValue"] == t == frame.step * d.dt_s


def test_written_frames_are_kept_and_only_new_ones_written(tmp_path):
    scene = _scene()
    d = derive(scene)
    run = _fake_run(tmp_path, scene, [0, d.dump_every_steps])
    assert paraview.write_run(run)["written"] == 2
    again = paraview.write_run(run, every=1)
    assert again["written"] == 0 and again["frames"] == 2
    thinned = paraview.write_run(run, output=tmp_path / "thin", every=2)
    assert thinned["frames"] == 1 and len(read_pvd(tmp_path / "thin" / "drum.pvd")) == 1


@pytest.mark.parametrize("rpm", [10.0, -7.0])
def test_drum_turns_by_omega_times_the_time_since_settling(tmp_path, rpm):
    scene = _scene(**{"drum.rpm": rpm})
    d = derive(scene)
    steps = list(range(0, d.total_steps + 1, d.dump_every_steps))
    run = _fake_run(tmp_path, scene, steps)
    paraview.write_run(run)
    series = read_pvd(run / "paraview" / "drum.pvd")
    assert len(series) == len(steps) and (run / "paraview" / "caps.pvd").exists()  # flat end caps
    omega = 2 * math.pi * rpm / 60
    t_settle = d.settle_steps * d.dt_s
    turned = 0
    for (t, path), step in zip(series, steps):
        v = read_vtp(path)
        want = omega * max(0.0, t - t_settle)
        assert t == step * d.dt_s
        assert v["field"]["drum_angle_rad"] == pytest.approx(want, abs=1e-12)
        shell = v["cell_data"]["part"] == paraview.PART_SHELL
        pts = v["points"][np.unique(np.concatenate([v["polys"][i] for i in np.flatnonzero(shell)]))]
        facet = 2 * math.pi / paraview.PRIMITIVE_FACETS
        wrapped = (want + 0.5 * facet) % facet - 0.5 * facet
        assert drum_angle(pts, paraview.PRIMITIVE_FACETS) == pytest.approx(wrapped, abs=1e-9)
        # the panel numbers turn with the drum: panel 0 starts at the drum angle
        p0 = [i for i in np.flatnonzero(shell) if v["cell_data"]["panel"][i] == 0]
        ang0 = np.arctan2(*v["points"][v["polys"][p0[0]]][:, [1, 0]].T)
        assert np.min(np.abs(np.angle(np.exp(1j * (ang0 - want))))) == pytest.approx(0.0, abs=1e-9)
        # the wall moves at omega x r: speed omega R on the shell, counter-clockwise for rpm > 0
        vel = v["point_data"]["velocity"]
        rho = np.hypot(v["points"][:, 0], v["points"][:, 1])
        moving = t > t_settle + 0.5 * d.dt_s
        assert np.allclose(np.linalg.norm(vel, axis=1), abs(omega) * rho if moving else 0.0, rtol=1e-12)
        cross = v["points"][:, 0] * vel[:, 1] - v["points"][:, 1] * vel[:, 0]
        assert np.all(np.sign(cross[rho > 0]) == (np.sign(omega) if moving else 0))
        turned = want
    # the frames covered the whole turn of the run (all but the part after the last dump)
    assert abs(turned) >= abs(omega) * (d.rotate_steps - d.dump_every_steps) * d.dt_s > 0.5


def test_shell_lifters_and_caps_are_the_scene_geometry(tmp_path):
    scene = _scene(**{"lifters.enabled": True, "drum.end_caps": "flat"})
    d = derive(scene)
    radius, half = 0.5 * scene.drum.diameter_m, 0.5 * scene.drum.length_m
    drum = paraview.drum_surface(scene)
    part, panel = drum.cell_data["part"], drum.cell_data["panel"]
    n_lift = 2 * paraview.LIFTER_SIDES * d.n_lifter_lines
    assert np.sum(part == paraview.PART_LIFTER) == n_lift
    assert np.sum(part == paraview.PART_SHELL) == 2 * paraview.PRIMITIVE_FACETS
    assert len(drum.triangles) == len(part) == len(panel)
    shell = drum.points[np.unique(drum.triangles[part == paraview.PART_SHELL])]
    assert len(shell) == 2 * paraview.PRIMITIVE_FACETS
    rv = radius / math.sqrt(
        math.sin(2 * math.pi / paraview.PRIMITIVE_FACETS) * paraview.PRIMITIVE_FACETS / (2 * math.pi)
    )
    assert np.allclose(np.hypot(shell[:, 0], shell[:, 1]), rv) and rv == pytest.approx(radius, rel=1e-4)
    assert sorted(set(np.round(shell[:, 2], 12))) == [-half, half]
    for k in range(d.n_lifter_lines):  # each lifter tube: radius a around its line at D/2, angle 2 pi k / n
        tube = drum.points[np.unique(drum.triangles[(part == paraview.PART_LIFTER) & (panel == k)])]
        centre = radius * np.array(
            [math.cos(2 * math.pi * k / d.n_lifter_lines), math.sin(2 * math.pi * k / d.n_lifter_lines)]
        )
        assert np.allclose(np.hypot(*(tube[:, :2] - centre).T), 0.5 * d.lifter_diameter_m)
        assert tube[:, 2].min() == pytest.approx(-half) and tube[:, 2].max() == pytest.approx(half)
    caps = paraview.caps_surface(scene)
    assert len(caps.triangles) == 2 * paraview.PRIMITIVE_FACETS
    assert sorted(set(np.round(caps.points[:, 2], 12))) == [-half, half]
    assert np.hypot(caps.points[:, 0], caps.points[:, 1]).max() == pytest.approx(rv)
    assert paraview.caps_surface(scene.replace(**{"drum.end_caps": "periodic"})) is None


def test_mesh_wall_is_drawn_with_the_decks_facets(tmp_path):
    from liggghts_drum.deck.render import render

    scene = _scene(**{"drum.wall": "mesh", "drum.facets": 24})
    paths = render(scene, tmp_path)  # the deck's files only: a pure writer into the folder it is given
    stl = np.array(
        [ln.split()[1:] for ln in paths["mesh"].read_text().splitlines() if ln.strip().startswith("vertex")],
        dtype=float,
    )
    drum = paraview.drum_surface(scene)
    assert len(drum.triangles) == len(stl) // 3
    mine = np.unique(np.round(drum.points, 9), axis=0)
    theirs = np.unique(np.round(stl, 9), axis=0)
    assert np.array_equal(mine, theirs)


def test_vtk_command_converts_a_run_and_refuses_bad_input(tmp_path, capsys):
    scene = _scene()
    d = derive(scene)
    run = _fake_run(tmp_path, scene, [0, d.dump_every_steps, 2 * d.dump_every_steps])
    assert main(["vtk", str(run), "-o", str(tmp_path / "pv"), "--every", "2"]) == 0
    out = capsys.readouterr().out
    assert "2 frames" in out and f"particles: {tmp_path / 'pv' / 'particles.pvd'}" in out
    assert "caps:" in out  # flat end caps: their own series
    assert len(read_pvd(tmp_path / "pv" / "caps.pvd")) == 2
    assert main(["vtk", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: RUN_DIR: '{tmp_path / 'nothing'}' — a run folder holding scene.toml"]
    with pytest.raises(SystemExit) as exc:
        main(["vtk", str(run), "--every", "0"])
    assert exc.value.code == 2
    for p in (run / "dumps").iterdir():
        p.unlink()
    assert main(["vtk", str(run)]) == 2
    assert "a run folder with dumps/dump.*.txt" in capsys.readouterr().err


def test_run_and_sweep_flags_default_on_for_run_off_for_sweep_and_reproduce():
    from liggghts_drum.cli import build_parser

    p = build_parser()
    assert p.parse_args(["run", "s.toml", "-o", "x"]).vtk is True
    assert p.parse_args(["run", "s.toml", "-o", "x", "--no-vtk"]).vtk is False
    assert p.parse_args(["sweep"]).vtk is False and p.parse_args(["sweep", "--vtk"]).vtk is True
    assert p.parse_args(["reproduce"]).vtk is False and p.parse_args(["reproduce", "--vtk"]).vtk is True
