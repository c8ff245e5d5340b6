"""The real Debian liggghts binary on small scenes, asserting physics rather than exit codes."""

import math

import numpy as np
import pytest

from liggghts_drum.deck.render import DUMP_COLUMNS
from liggghts_drum.liggghts.runner import run_liggghts
from liggghts_drum.scene import derive, from_dict, load
from liggghts_drum.workflow import run_scene

pytestmark = pytest.mark.liggghts


def read_dump(path):
    """Minimal independent reader (the analysis package has its own): columns by name."""
    lines = open(path).read().splitlines()
    head = lines.index(next(ln for ln in lines if ln.startswith("ITEM: ATOMS")))
    cols = lines[head].split()[2:]
    data = np.loadtxt(lines[head + 1 :], ndmin=2)
    return {c: data[:, i] for i, c in enumerate(cols)}


@pytest.fixture(scope="module")
def small_run(tmp_path_factory, request):
    root = request.config.rootpath
    # one revolution, not the scene's three, dumped twice as often: 252 dumps, of which the steady ones
    # still number well over 100
    scene = load(root / "reference" / "third2010" / "scenes" / "small.toml").replace(
        **{"run.revolutions": 1.0, "run.dump_interval_s": 0.025}
    )
    out = tmp_path_factory.mktemp("small")
    record = run_scene(scene, out, progress=False)  # LIGGGHTS, then the shared analysis
    return scene, out, record


def test_small_scene_runs_to_completion(small_run):
    scene, out, record = small_run
    d = derive(scene)
    assert record["status"] == "ok"
    assert record["particle_steps"] == d.n_particles * d.total_steps
    dumps = sorted((out / "dumps").glob("dump.*.txt"))
    assert len(dumps) == d.total_steps // d.dump_every_steps + 1


def test_every_frame_holds_the_particles_inside_the_drum(small_run):
    scene, out, _ = small_run
    d = derive(scene)
    radius = 0.5 * scene.drum.diameter_m
    for path in sorted((out / "dumps").glob("dump.*.txt"))[::10]:
        f = read_dump(path)
        assert list(f) == DUMP_COLUMNS
        assert len(f["id"]) == d.n_particles
        assert sorted(f["id"].astype(int)) == list(range(1, d.n_particles + 1))
        rho = np.hypot(f["x"], f["y"])
        # Soft contacts overlap a little; never more than 5 % of a radius into the wall.
        assert np.all(rho + f["radius"] <= radius + 0.05 * f["radius"])
        # Periodic z: LIGGGHTS wraps atoms only when it rebuilds neighbour lists, so an atom may
        # stand up to half the skin beyond the box between rebuilds.
        assert np.all(np.abs(f["z"]) <= 0.5 * scene.drum.length_m + 0.5 * d.skin_m)
        assert np.all((f["radius"] >= d.d_min_m / 2 - 1e-9) & (f["radius"] <= d.d_max_m / 2 + 1e-9))


def _rotation_stats(scene, out, skip_s=1.0):
    """Mean wall-contact tangential speed / (omega R) and bed angular velocity / omega (rotating phase)."""
    d = derive(scene)
    radius = 0.5 * scene.drum.diameter_m
    first = d.settle_steps + int(skip_s / d.dt_s)
    wall, bed = [], []
    for path in sorted((out / "dumps").glob("dump.*.txt")):
        if int(path.name.split(".")[1]) < first:
            continue
        f = read_dump(path)
        rho = np.hypot(f["x"], f["y"])
        vt = (f["x"] * f["vy"] - f["y"] * f["vx"]) / rho  # counter-clockwise positive
        touching = rho + f["radius"] > radius - 0.02 * f["radius"]
        wall.append(vt[touching].mean() / (d.omega_radps * radius))
        lz = np.sum(f["mass"] * (f["x"] * f["vy"] - f["y"] * f["vx"]))
        iz = np.sum(f["mass"] * rho**2)
        bed.append(lz / iz / d.omega_radps)
    return np.array(wall), np.array(bed)


def test_bed_follows_the_drum(small_run):
    scene, out, _ = small_run
    wall, bed = _rotation_stats(scene, out)
    # rpm > 0 turns counter-clockwise: wall-contact particles move that way, slower than the wall.
    assert 0.5 < wall.mean() < 1.02, wall.mean()
    assert np.all(wall > 0)
    # The whole bed turns the same way at a fraction of the drum's rate (the free surface flows back).
    assert 0.2 < bed.mean() < 1.0, bed.mean()


def test_analysis_of_the_small_run(small_run):
    """The run ends with the paper's analysis: a steady bed, a TVP that is rigid rotation at the wall."""
    scene, out, record = small_run
    s = record["analysis_summary"]
    assert s["steady"] and s["n_frames"] > 100
    assert 20.0 < s["angle_of_repose_deg"] < 45.0
    prof = np.genfromtxt(out / "analysis" / "profile.csv", delimiter=",", names=True)
    omega = derive(scene).omega_radps
    outer = (prof["r_m"] > 0.02) & (prof["count"] > 20)
    # Near the wall the bed turns with the drum, downslope velocity -Omega r (within the wall slip).
    ratio = prof["v_t_mps"][outer] / (-omega * prof["r_m"][outer])
    assert np.all((ratio > 0.5) & (ratio < 1.1)), ratio
    # At the free surface the flow runs downslope, fast.
    top = (prof["r_m"] > 0) & (prof["r_m"] < s["r_s_m"] + 0.002) & (prof["count"] > 5)
    assert np.all(prof["v_t_mps"][top] > 0.03)
    assert (out / "analysis" / "fig3_tvp.png").exists()


@pytest.mark.parametrize("wall", ["primitive", "mesh"])
def test_wall_speed_at_contact_is_omega_r(tmp_path, wall):
    """Pins the wall's real speed: a few spheres rolling on the bottom of the turning drum.

    A sphere rolling without slip has its contact point moving with the wall, so the contact-point
    velocity v + w x (a n) (n outward) must read omega R. For the primitive wall this fixes the
    semantics of ``shear x V`` (angular velocity at the particle centre, measured).
    """
    scene = from_dict(
        {
            "name": f"rolling_{wall}",
            "drum": {
                "diameter_m": 0.06,
                "length_m": 0.03,
                "rpm": 10.0,
                "wall": wall,
                "facets": 240,
                "end_caps": "flat",
                "mu_wall": 1.0,
            },
            "particles": {"count": 6, "diameter_m": 0.004, "d_min_ratio": 1.0, "d_max_ratio": 1.0},
            "contact": {"mu_p": 0.0},
            "run": {"settle_s": 0.3, "revolutions": 0.1, "dump_interval_s": 0.02},
        }
    )
    run_liggghts(scene, tmp_path, progress=False)
    d = derive(scene)
    radius = 0.5 * scene.drum.diameter_m
    speeds = []
    for path in sorted((tmp_path / "dumps").glob("dump.*.txt")):
        if int(path.name.split(".")[1]) < d.settle_steps + int(0.2 / d.dt_s):
            continue
        f = read_dump(path)
        rho = np.hypot(f["x"], f["y"])
        n = np.stack([f["x"] / rho, f["y"] / rho], 1)
        a = f["radius"]
        # contact-point velocity: v + omega x (a n), tangential (counter-clockwise) component
        vcx = f["vx"] - f["omegaz"] * a * n[:, 1]
        vcy = f["vy"] + f["omegaz"] * a * n[:, 0]
        speeds.extend(n[:, 0] * vcy - n[:, 1] * vcx)
    speeds = np.array(speeds)
    assert len(speeds) >= 30
    assert np.median(speeds) == pytest.approx(d.omega_radps * radius, rel=0.01)


def test_mpi_two_ranks(tmp_path, request):
    root = request.config.rootpath
    scene = load(root / "reference" / "third2010" / "scenes" / "small.toml")
    scene = scene.replace(**{"engine.np": 2, "drum.wall": "mesh"})
    record = run_liggghts(scene, tmp_path, progress=False, stop_at_step=3000)
    assert record["status"] == "stopped" and record["np"] == 2
    assert "mpirun" in record["command"][0] or "mpirun" in " ".join(record["command"])
    f = read_dump(sorted((tmp_path / "dumps").glob("dump.*.txt"))[-1])
    assert len(f["id"]) == derive(scene).n_particles


def test_vtk_and_mesh_dumps_on_request(tmp_path, request):
    """``run.vtk`` and ``run.dump_mesh`` add ParaView files: particle VTK and the turning STL."""
    root = request.config.rootpath
    scene = load(root / "reference" / "third2010" / "scenes" / "small.toml")
    scene = scene.replace(**{"drum.wall": "mesh", "run.vtk": True, "run.dump_mesh": True})
    d = derive(scene)
    run_liggghts(scene, tmp_path, progress=False, stop_at_step=d.settle_steps + 3 * d.dump_every_steps)
    by_step = lambda p: int(p.name.split(".")[1])  # noqa: E731
    vtk = sorted((tmp_path / "dumps").glob("grains.[0-9]*.vtk"), key=by_step)
    stl = sorted((tmp_path / "dumps").glob("drum.[0-9]*.stl"), key=by_step)
    assert len(vtk) >= 4 and len(stl) >= 4
    assert f"POINTS {d.n_particles} " in vtk[-1].read_text()

    # The dumped mesh turned with the drum: compare a vertex at two times.
    def first_vertex(path):
        ln = next(ln for ln in path.read_text().splitlines() if ln.strip().startswith("vertex"))
        return np.array(ln.split()[1:], dtype=float)

    a, b = first_vertex(stl[-2]), first_vertex(stl[-1])
    turned = math.atan2(a[0] * b[1] - a[1] * b[0], a[:2] @ b[:2])  # counter-clockwise, about +z
    assert turned == pytest.approx(d.omega_radps * d.dump_every_steps * d.dt_s, rel=1e-3)


def test_clumps_collapse_to_the_bodies_python_placed(tmp_path, request):
    """LIGGGHTS clump rows merge back into the bodies of the initial state: centre of mass, mass."""
    from liggghts_drum import physics
    from liggghts_drum.frames import read_frames
    from liggghts_drum.frames.bodies import collapse_bodies

    root = request.config.rootpath
    scene = load(root / "reference" / "third2010" / "scenes" / "small.toml").replace(
        **{"particles.shape": "clump", "particles.count": 120, "particles.db_ratio": 0.5}
    )
    run_liggghts(scene, tmp_path, progress=False, stop_at_step=10)
    bodies = collapse_bodies(read_frames(tmp_path / "initial_placed.txt")[0])
    init = np.load(tmp_path / "initial.npz")
    order = np.argsort(bodies["id"])
    com = np.column_stack([bodies[c][order] for c in "xyz"])
    assert np.abs(com - init["centre_m"]).max() < 1e-6
    d = derive(scene)
    expected = [physics.clump_properties(s * d.d_p_m, s * d.d_b_m, 2500.0)["mass_kg"] for s in init["scale"]]
    np.testing.assert_allclose(bodies["mass"][order], expected, rtol=1e-5)
