"""Fixtures of the fault-injection suite (helpers in faultkit.py)."""

import pytest
from faultkit import Runs, short_small_toml


@pytest.fixture
def runs(tmp_path):
    r = Runs(tmp_path)
    yield r
    r.cleanup()


@pytest.fixture
def scene_file(tmp_path):
    p = tmp_path / "scene.toml"
    p.write_text(short_small_toml(), encoding="utf-8")
    return p
