import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "reference" / "third2010" / "scenes"
DATA = Path(__file__).resolve().parent / "data"


def pytest_collection_modifyitems(config, items):
    if shutil.which("liggghts") is None:
        skip = pytest.mark.skip(reason="liggghts binary not on PATH (run ./setup.sh)")
        for item in items:
            if "liggghts" in item.keywords:
                item.add_marker(skip)


@pytest.fixture
def scenes_dir():
    return SCENES
