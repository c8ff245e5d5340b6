"""Sweep files → state points: product, zip, series, names, dedup, and InputError keys."""

from pathlib import Path

import pytest

from liggghts_drum.errors import InputError
from liggghts_drum.scene import load
from liggghts_drum.sweep import DEMO, PAPER, load_sweep, parse_sweep, with_np
from liggghts_drum.sweep.execute import plan_jobs

SCENES = Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes"


def sweep(text_or_dict, tmp_path=None):
    import tomllib

    data = tomllib.loads(text_or_dict) if isinstance(text_or_dict, str) else text_or_dict
    return parse_sweep(data, folder=SCENES.parent)


BASE = 'base = "scenes/small.toml"\n'


def test_product_of_two_lists_with_default_names():
    sw = sweep(
        '[sweep]\nname = "t"\n' + BASE + '[sweep.set]\n"run.revolutions" = 0.5\n'
        '[sweep.product]\n"contact.mu_p" = [0.3, 0.7]\nlifters.enabled = [false, true]\n'
    )
    assert [p.scene.name for p in sw.points] == [
        "small_mu_p0.3_nolifters",
        "small_mu_p0.3_lifters",
        "small_mu_p0.7_nolifters",
        "small_mu_p0.7_lifters",
    ]
    assert {p.scene.run.revolutions for p in sw.points} == {0.5}
    assert sw.points[3].scene.contact.mu_p == 0.7 and sw.points[3].scene.lifters.enabled
    assert len({p.digest for p in sw.points}) == 4
    assert sw.series[0].swept == ("contact.mu_p", "lifters.enabled")
    assert str(sw.workspace) == "runs/t"


def test_nested_tables_and_zip_with_names():
    sw = sweep(
        '[sweep]\nname = "z"\n' + BASE + "[sweep.product.run]\nseed = [1, 2]\n"
        '[sweep.zip]\n"drum.rpm" = [5.0, 20.0]\nname = ["slow", "fast"]\n'
    )
    assert len(sw.points) == 4 and len({p.digest for p in sw.points}) == 4  # names repeat, seeds differ
    assert {(p.scene.name, p.scene.drum.rpm) for p in sw.points} == {("slow", 5.0), ("fast", 20.0)}


def test_zip_groups_take_values_together():
    sw = sweep(
        '[sweep]\nname = "z"\n' + BASE + '[sweep.product]\n"run.seed" = [1, 2]\n'
        '[sweep.zip]\n"drum.rpm" = [5.0, 20.0]\n"contact.mu_p" = [0.3, 0.9]\n'
    )
    combos = sorted((p.scene.run.seed, p.scene.drum.rpm, p.scene.contact.mu_p) for p in sw.points)
    assert combos == [(1, 5.0, 0.3), (1, 20.0, 0.9), (2, 5.0, 0.3), (2, 20.0, 0.9)]


def test_fill_level_replaces_count():
    sw = sweep('[sweep]\nname = "f"\n' + BASE + '[sweep.product]\n"particles.fill_level" = [0.2, 0.3]\n')
    assert [p.scene.particles.count for p in sw.points] == [None, None]
    assert [p.scene.particles.fill_level for p in sw.points] == [0.2, 0.3]


def test_name_format_and_dedup_across_series():
    sw = sweep(
        {
            "sweep": {
                "name": "s",
                "series": [
                    {
                        "name": "a",
                        "base": "scenes/f26_mu0.7.toml",
                        "name_format": "f26_mu{contact.mu_p}",
                        "product": {"contact.mu_p": [0.3, 0.7]},
                    },
                    {"name": "b", "bases": ["scenes/f26_mu0.7.toml", "scenes/f26_mu0.7_lifters.toml"]},
                ],
            }
        }
    )
    names = [p.scene.name for p in sw.points]
    assert names == ["f26_mu0.3", "f26_mu0.7", "f26_mu0.7_lifters"]
    assert sw.points[1].series == ("a", "b")
    assert sw.points[0].digest == load(SCENES / "f26_mu0.3.toml").digest()


def test_paper_sweep_holds_every_reference_scene_exactly():
    sw = load_sweep(PAPER)
    digests = {p.scene.name: p.digest for p in sw.points}
    for f in SCENES.glob("*.toml"):
        s = load(f)
        if s.name != "small":
            assert digests[s.name] == s.digest(), s.name
    assert {"fill_n4500", "clumps_db0.1", "clumps_muw0.3"} <= set(digests)
    assert len(digests) == len(sw.points)


def test_demo_sweep_is_small():
    sw = load_sweep(DEMO)
    assert len(sw.points) == 4 and all(p.scene.particles.count == 300 for p in sw.points)
    assert sum(p.scene.run.revolutions for p in sw.points) <= 8


@pytest.mark.parametrize(
    "body,key",
    [
        ('[sweep.product]\n"particles.mu_p" = [0.3]\n', "sweep.product.particles.mu_p"),
        ("[sweep.product.particles]\nmu_p = [0.3]\n", "sweep.product.particles.mu_p"),
        ('[sweep.product]\n"contact.mu_p" = [0.3, -1.0]\n', "sweep.product.contact.mu_p"),
        ('[sweep.product]\n"contact.mu_p" = []\n', "sweep.product.contact.mu_p"),
        ('[sweep.product]\n"contact.mu_p" = 0.3\n', "sweep.product.contact.mu_p"),
        ('[sweep.set]\n"drum.rpm" = [1.0]\n', "sweep.set.drum.rpm"),
        ('[sweep.zip]\n"drum.rpm" = [1.0, 2.0]\n"run.seed" = [1]\n', "sweep.zip.run.seed"),
        ('[sweep.product]\n"drum.rpm" = [1.0]\n[sweep.set]\n"drum.rpm" = 2.0\n', "sweep.set.drum.rpm"),
        ('[sweep.prodcut]\n"drum.rpm" = [1.0]\n', "sweep.prodcut"),
        ('figures_x = "drum.rpm"\n', "sweep.figures_x"),
    ],
)
def test_bad_sweeps_name_the_dotted_key(body, key):
    with pytest.raises(InputError) as exc:
        sweep('[sweep]\nname = "bad"\n' + BASE + body)
    assert exc.value.key == key, exc.value


def test_missing_base_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError) as exc:
        sweep('[sweep]\nname = "x"\nbase = "scenes/nope.toml"\n')
    assert exc.value.key.startswith("sweep.base")
    with pytest.raises(InputError):
        load_sweep(tmp_path / "missing.toml")


def test_with_np_leaves_clumps_on_one_rank():
    sw = with_np(load_sweep(PAPER), 2)
    for p in sw.points:
        want = 1 if p.scene.particles.shape == "clump" else 2
        assert p.scene.engine.np == want, p.scene.name


def test_jobs_times_ranks_never_exceed_cores():
    assert plan_jobs(None, 1, oversubscribe=False, cores=2) == 2
    assert plan_jobs(None, 2, oversubscribe=False, cores=2) == 1
    with pytest.raises(InputError) as exc:
        plan_jobs(2, 2, oversubscribe=False, cores=2)
    assert exc.value.key == "--jobs"
    with pytest.raises(InputError) as exc:
        plan_jobs(None, 4, oversubscribe=False, cores=2)
    assert exc.value.key == "--np"
    assert plan_jobs(4, 2, oversubscribe=True, cores=2) == 4
