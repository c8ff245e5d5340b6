"""Scene loading: every invalid value names its key; unknown keys are rejected with a suggestion."""

import tomllib

import pytest

from liggghts_drum import scene as sc
from liggghts_drum.errors import InputError

BAD = [
    ({"drum": {"diameter_m": -0.1}}, "drum.diameter_m"),
    ({"drum": {"diameter_m": "big"}}, "drum.diameter_m"),
    ({"drum": {"length_m": 0}}, "drum.length_m"),
    ({"drum": {"rpm": 0}}, "drum.rpm"),
    ({"drum": {"wall": "brick"}}, "drum.wall"),
    ({"drum": {"facets": 5}}, "drum.facets"),
    ({"drum": {"facets": 60.5}}, "drum.facets"),
    ({"drum": {"wall": "mesh", "facets": 36, "curvature_deg": 5.0}}, "drum.curvature_deg"),
    ({"drum": {"end_caps": "round"}}, "drum.end_caps"),
    ({"drum": {"mu_wall": -1}}, "drum.mu_wall"),
    ({"drum": {"end_caps": "periodic", "length_m": 0.005}}, "drum.length_m"),
    ({"lifters": {"enabled": "yes"}}, "lifters.enabled"),
    ({"lifters": {"spacing_dp": 0.5}}, "lifters.spacing_dp"),
    ({"lifters": {"diameter_m": 0}}, "lifters.diameter_m"),
    ({"particles": {"count": 0}}, "particles.count"),
    ({"particles": {"count": True}}, "particles.count"),
    ({"particles": {"fill_level": 0.95, "count": None}}, "particles.fill_level"),
    ({"particles": {"count": 10, "fill_level": 0.3}}, "particles.count"),
    ({"particles": {"diameter_m": 0.05}}, "particles.diameter_m"),
    ({"particles": {"d_min_ratio": 0.3}}, "particles.d_min_ratio"),
    ({"particles": {"d_max_ratio": 3}}, "particles.d_max_ratio"),
    ({"particles": {"density_kgpm3": -5}}, "particles.density_kgpm3"),
    ({"particles": {"shape": "cube"}}, "particles.shape"),
    ({"particles": {"shape": "clump", "db_ratio": 1.5}}, "particles.db_ratio"),
    ({"particles": {"equal_volume_diameter_m": 0.003}}, "particles.equal_volume_diameter_m"),
    ({"particles": {"packing_fraction": 0.9}}, "particles.packing_fraction"),
    ({"contact": {"kn_npm": 0}}, "contact.kn_npm"),
    ({"contact": {"kt_npm": -1}}, "contact.kt_npm"),
    ({"contact": {"eta_n": 1.0}}, "contact.eta_n"),
    ({"contact": {"eta_t": -0.1}}, "contact.eta_t"),
    ({"contact": {"mu_p": -0.1}}, "contact.mu_p"),
    ({"run": {"gravity_mps2": 0}}, "run.gravity_mps2"),
    ({"run": {"dt_fraction": 2}}, "run.dt_fraction"),
    ({"run": {"settle_s": -1}}, "run.settle_s"),
    ({"run": {"revolutions": 0}}, "run.revolutions"),
    ({"run": {"dump_interval_s": 1e-9}}, "run.dump_interval_s"),
    ({"run": {"restart_interval_s": 0}}, "run.restart_interval_s"),
    ({"run": {"seed": -4}}, "run.seed"),
    ({"run": {"vtk": 1}}, "run.vtk"),
    ({"engine": {"name": "gromacs"}}, "engine.name"),
    ({"engine": {"integrator": "euler"}}, "engine.integrator"),
    ({"engine": {"np": 0}}, "engine.np"),
    ({"name": "a/b"}, "name"),
]


def _with_count(data):
    data = {k: dict(v) if isinstance(v, dict) else v for k, v in data.items()}
    p = data.setdefault("particles", {})
    if "fill_level" not in p:
        p.setdefault("count", 100)
    p = {k: v for k, v in p.items() if v is not None}
    data["particles"] = p
    return data


@pytest.mark.parametrize("data,key", BAD, ids=[k for _, k in BAD])
def test_each_bad_value_names_its_key(data, key):
    with pytest.raises(InputError) as err:
        sc.from_dict(_with_count(data))
    assert err.value.key == key
    msg = str(err.value)
    assert msg.startswith(f"{key}: ") and " — " in msg


def test_unknown_key_suggests():
    with pytest.raises(InputError, match=r"did you mean 'rpm'"):
        sc.from_dict({"drum": {"rmp": 10}, "particles": {"count": 5}})
    with pytest.raises(InputError, match=r"did you mean 'particles'"):
        sc.from_dict({"particle": {"count": 5}})


def test_toml_round_trip_and_digest(scenes_dir):
    for path in sorted(scenes_dir.glob("*.toml")):
        s = sc.load(path)
        again = sc.from_dict(tomllib.loads(sc.dumps_toml(s)))
        assert again == s
        assert again.digest() == s.digest()
    a = sc.load(scenes_dir / "base.toml")
    assert a.replace(**{"drum.rpm": 20.0}).digest() != a.digest()


def test_bad_files(tmp_path):
    with pytest.raises(InputError, match="scene file"):
        sc.load(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[drum\n")
    with pytest.raises(InputError, match="valid TOML"):
        sc.load(bad)


def test_reference_scenes_match_the_paper(scenes_dir):
    base = sc.derive(sc.load(scenes_dir / "base.toml"))
    assert base.n_particles == 19380 and abs(base.fill_level - 0.42) < 0.01
    low = sc.derive(sc.load(scenes_dir / "f26_mu0.7.toml"))
    assert low.n_particles == 11220 and 0.23 < low.fill_level < 0.27
    clump = sc.derive(sc.load(scenes_dir / "clumps_mu0.7.toml"))
    assert clump.d_p_m == pytest.approx(2.88e-3, abs=5e-6) and clump.mu_wall == 0.7
    lift = sc.derive(sc.load(scenes_dir / "f26_mu0.7_lifters.toml"))
    assert lift.n_lifter_lines == 21  # pi * 100 mm / (5 * 3 mm) = 20.9 -> 21 lines


def test_write_identity_writes_the_canonical_scene_once(tmp_path):
    scene = sc.load(sc.Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes" / "small.toml")
    path = sc.write_identity(tmp_path / "run", scene)
    assert path == tmp_path / "run" / "scene.toml"
    assert sc.load(path).digest() == scene.digest()
    stamp = path.stat().st_mtime_ns
    sc.write_identity(tmp_path / "run", scene)  # same scene: left alone
    assert path.stat().st_mtime_ns == stamp
    assert [p.name for p in (tmp_path / "run").iterdir()] == ["scene.toml"]  # no temporary left behind
