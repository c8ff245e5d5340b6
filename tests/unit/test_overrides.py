"""One override rule (scene.set_dotted): every caller sets count/fill_level and rejects keys alike."""

from pathlib import Path

import pytest

from liggghts_drum import overrides
from liggghts_drum.errors import InputError
from liggghts_drum.scene import apply_overrides, derive, from_dict, load, set_dotted
from liggghts_drum.sweep import parse_sweep
from liggghts_drum.tradeoff import study

SCENES = Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes"
SMALL = load(SCENES / "small.toml")  # gives particles.count
FILLED = apply_overrides(SMALL, {"particles.fill_level": 0.3, "name": "filled"})


def _sweep_point(base: Path, key: str, value) -> object:
    data = {"sweep": {"name": "t", "base": str(base), "product": {key: [value]}}}
    (point,) = parse_sweep(data, folder=SCENES).points
    return point.scene


def test_count_on_a_fill_level_scene_removes_the_fill_level():
    assert SMALL.particles.count is not None and FILLED.particles.count is None
    s = apply_overrides(FILLED, {"particles.count": 123})
    assert (s.particles.count, s.particles.fill_level) == (123, None)
    assert derive(s).n_particles == 123
    assert FILLED.replace(**{"particles.count": 123}) == s


def test_fill_level_on_a_count_scene_removes_the_count():
    s = SMALL.replace(**{"particles.fill_level": 0.3})
    assert (s.particles.count, s.particles.fill_level) == (None, 0.3)
    assert derive(s).fill_level == pytest.approx(0.3)
    assert s == FILLED.replace(name=SMALL.name)


def test_every_caller_applies_the_same_rule(tmp_path):
    base = tmp_path / "filled.toml"
    base.write_text(
        "name = 'filled'\n[particles]\nfill_level = 0.3\n[drum]\ndiameter_m = 0.06\nlength_m = 0.016\n"
        "end_caps = 'periodic'\n"
    )
    filled = load(base)
    by_sweep = _sweep_point(base, "particles.count", 77)
    by_apply = apply_overrides(filled, {"particles.count": 77, "name": by_sweep.name})
    by_replace = filled.replace(**{"particles.count": 77, "name": by_sweep.name})
    assert by_sweep.particles.count == 77 and by_sweep.particles.fill_level is None
    assert by_sweep.digest() == by_apply.digest() == by_replace.digest()
    # the tradeoff's knob overrides go through the same function
    assert overrides.apply_overrides is study.apply_overrides is apply_overrides
    sl = apply_overrides(filled, overrides.knob_overrides(filled, {"slice_dp": 4}))
    assert sl.particles.fill_level is None and sl.particles.count >= 1


def test_both_amounts_at_once_are_refused_naming_the_key():
    with pytest.raises(InputError) as err:
        apply_overrides(SMALL, {"particles.count": 10, "particles.fill_level": 0.3})
    assert err.value.key == "particles.fill_level"
    assert "not both" in err.value.allowed


@pytest.mark.parametrize(
    ("key", "value"),
    [("drum.rpmm", 5.0), ("drums.rpm", 5.0), ("rpm", 5.0), ("particles.fill_levle", None), ("drum", {})],
)
def test_an_unknown_key_is_an_error_naming_it(key, value):
    with pytest.raises(InputError) as err:
        apply_overrides(SMALL, {key: value})
    assert err.value.key == key
    assert "section.key" in err.value.allowed


def test_a_close_key_gets_a_suggestion():
    with pytest.raises(InputError) as err:
        SMALL.replace(**{"drum.rpmm": 5.0})
    assert "did you mean 'drum.rpm'" in err.value.allowed


def test_none_restores_the_default_and_values_are_still_validated():
    fast = SMALL.replace(**{"drum.rpm": 30.0})
    assert fast.replace(**{"drum.rpm": None}).drum.rpm == from_dict({"particles": {"count": 1}}).drum.rpm
    with pytest.raises(InputError) as err:
        SMALL.replace(**{"drum.rpm": 0.0})
    assert err.value.key == "drum.rpm"


def test_set_dotted_copies_its_input():
    data = SMALL.to_dict()
    before = repr(data)
    out = set_dotted(data, {"particles.fill_level": 0.2, "contact.mu_p": 0.1})
    assert repr(data) == before
    assert out["particles"]["fill_level"] == 0.2 and "count" not in out["particles"]
    assert out["contact"]["mu_p"] == 0.1


def test_no_override_changes_a_scene_or_its_digest():
    for f in sorted(SCENES.glob("*.toml")):
        s = load(f)
        assert apply_overrides(s, {}).digest() == s.digest()
        assert s.replace(**{"drum.rpm": s.drum.rpm}).digest() == s.digest()
