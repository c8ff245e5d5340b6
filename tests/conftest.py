import os
import shutil
from pathlib import Path

import pytest

# A single-rank liggghts is an MPI singleton: Open MPI starts a helper daemon (orted) for it, about
# half a second per launch on this machine, which nothing here uses (a singleton never spawns; the
# two-rank tests go through mpirun, which ignores this). Set for the tests and their subprocesses.
os.environ.setdefault("OMPI_MCA_ess_singleton_isolated", "1")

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
