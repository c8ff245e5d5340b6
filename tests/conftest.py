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


@pytest.fixture
def unsaved_figures(monkeypatch):
    """Figures built but not rendered: ``figstyle.save`` closes them and writes placeholder files.

    For tests whose subject is which files are written and when, not what a figure shows. The
    figure's code still runs on the test's data (every artist, label and page text); only the
    layout and rendering of PNG and SVG, most of a figure's CPU, is skipped.
    """
    import matplotlib.pyplot as plt

    from liggghts_drum import figstyle

    def save(fig, path, *, formats=figstyle.FORMATS):
        out = [Path(path).with_suffix("." + ext) for ext in formats]
        out[0].parent.mkdir(parents=True, exist_ok=True)
        for f in out:
            f.write_bytes(b"unsaved figure")
        plt.close(fig)
        return out

    monkeypatch.setattr(figstyle, "save", save)
