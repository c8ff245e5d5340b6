"""``reproduce --launcher slurm``: the sweep's SLURM options reach the job array (no simulation runs)."""

import subprocess
from pathlib import Path

import pytest

from liggghts_drum.campaign.reproduce import PlannedPoint, _slurm
from liggghts_drum.cli import build_parser
from liggghts_drum.cli.options import SlurmOptions
from liggghts_drum.errors import InputError
from liggghts_drum.scene import load

SMALL = load(Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes" / "small.toml")


def _planned() -> list[PlannedPoint]:
    mu3 = SMALL.replace(**{"name": "small_mu0.3", "contact.mu_p": 0.3})
    done = SMALL.replace(**{"name": "small_done", "contact.mu_p": 0.5})
    return [
        PlannedPoint("small", SMALL, SMALL, {"name": "as written"}, False),
        PlannedPoint("small_mu0.3", mu3, mu3, {"name": "as written"}, False),
        PlannedPoint("small_done", done, done, {"name": "as written"}, True),  # in the store: not in the array
    ]


def test_reproduce_passes_the_sweeps_slurm_options_into_the_scripts(tmp_path):
    setup = tmp_path / "setup.sh"
    setup.write_text("module load openmpi\nexport OMP_NUM_THREADS=1\n")
    args = build_parser().parse_args(
        ["reproduce", "--launcher", "slurm", "--mpi", "srun", "--slurm-setup", str(setup), "--requeue"]
        + ["--slurm-time", "2:00:00", "--slurm-partition", "short", "--sbatch=--mem=2G"]
    )
    opts = SlurmOptions.from_args(args).keywords()
    assert opts == {
        "time_limit": "2:00:00",
        "partition": "short",
        "account": None,
        "extra": ("--mem=2G",),
        "mpi": "srun",
        "setup": str(setup),
        "requeue": True,
        "requeue_lead_s": None,
    }
    out = tmp_path / "campaign"
    assert _slurm(_planned(), out, jobs=2, timeout_s=3600.0, **opts) == 0
    array = (out / "slurm" / "array.sbatch").read_text()
    for line in (
        "#SBATCH --time=2:00:00",
        "#SBATCH --partition=short",
        "#SBATCH --mem=2G",
        "#SBATCH --requeue",
        "#SBATCH --signal=B:USR1@300",
        "export LIGGGHTS_DRUM_MPI=srun",
        "module load openmpi",
        "export OMP_NUM_THREADS=1",
        "#SBATCH --array=0-1%2",
    ):
        assert line in array.splitlines(), line
    assert "scontrol requeue" in array and "--timeout-s 3600" in array
    points = (out / "slurm" / "points.txt").read_text().split()
    assert points == [SMALL.digest(), _planned()[1].scene.digest()]
    assert subprocess.run(["bash", "-n", str(out / "slurm" / "array.sbatch")]).returncode == 0


def test_reproduce_slurm_defaults_and_refusals(tmp_path):
    args = build_parser().parse_args(["reproduce", "--launcher", "slurm"])
    assert _slurm(_planned(), tmp_path / "a", jobs=None, timeout_s=None, **SlurmOptions.from_args(args).keywords()) == 0
    array = (tmp_path / "a" / "slurm" / "array.sbatch").read_text()
    assert "#SBATCH --time=24:00:00" in array and "export LIGGGHTS_DRUM_MPI=mpirun" in array
    assert "#SBATCH --requeue" not in array
    # the sweep's checks hold for reproduce too: a --timeout-s the time limit cannot hold
    bad = build_parser().parse_args(["reproduce", "--launcher", "slurm", "--slurm-time", "1:00:00", "--requeue"])
    with pytest.raises(InputError, match="--timeout-s"):
        _slurm(_planned(), tmp_path / "b", jobs=None, timeout_s=3590.0, **SlurmOptions.from_args(bad).keywords())
    with pytest.raises(SystemExit):
        build_parser().parse_args(["reproduce", "--launcher", "slurm", "--mpi", "srun;rm"])
