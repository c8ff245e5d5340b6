"""The run object: a cached derived scene, one RunFolder per path passed down, the attempt apart."""

from pathlib import Path

from liggghts_drum import scene as scene_mod
from liggghts_drum.scene import derive, load

SMALL = Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes" / "small.toml"


def test_derive_is_computed_once_per_scene_and_equal_to_the_computation(monkeypatch):
    s = load(SMALL)
    calls = []
    inner = scene_mod._derive
    monkeypatch.setattr(scene_mod, "_derive", lambda sc: calls.append(sc) or inner(sc))
    scene_mod._derived_of.cache_clear()
    d = derive(s)
    assert derive(s) is d and derive(load(SMALL)) is d  # an equal scene shares it
    assert d == inner(s) and len(calls) == 1
    other = s.replace(**{"drum.rpm": 20.0})
    assert derive(other).omega_radps == 2 * d.omega_radps and len(calls) == 2
