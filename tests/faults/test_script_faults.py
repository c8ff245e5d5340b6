"""Script generation with hostile values (``sweep --launcher slurm``, issue 13).

Every value that reaches ``array.sbatch``, ``collect.sbatch`` or ``submit.sh`` is either refused
(exit status 2, one ``error:`` line naming the key and value, no script written) or inert: the
scripts pass ``bash -n``, have no line the values injected, and running them runs nothing of the
values. No simulation runs.
"""

import os
import shlex
import subprocess
from pathlib import Path

import pytest

from liggghts_drum.errors import InputError
from liggghts_drum.sweep import parse_sweep
from liggghts_drum.sweep.slurm import write_slurm
from liggghts_drum.sweep.workspace import Workspace

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "reference" / "third2010" / "scenes"
SCRIPTS = ("array.sbatch", "collect.sbatch", "submit.sh")


def workspace(root: Path):
    """A prepared two-point workspace of the small scene (point folders with their identities)."""
    sw = parse_sweep(
        {"sweep": {"name": "s", "base": "small.toml", "workspace": str(root), "product": {"contact.mu_p": [0.3, 0.7]}}},
        folder=SCENES,
    )
    ws = Workspace(sw.workspace)
    ws.prepare(sw)
    return ws, [p.digest for p in sw.points]


@pytest.fixture
def ws(tmp_path):
    return workspace(tmp_path / "ws")


def bash_n(path: Path) -> None:
    r = subprocess.run(["bash", "-n", str(path)], capture_output=True, text=True)
    assert r.returncode == 0, (path, r.stderr)


HOSTILE = {
    "name": ["s\nrm -rf ~", "s\r\nrm -rf ~", "s$(touch PWNED)", "s'; touch PWNED; '", "s `touch PWNED`", "s x", ""],
    "time_limit": [
        "24:00:00\nrm -rf ~",
        "1:00:00; touch PWNED",
        "$(touch PWNED)",
        "1h",
        "24:00:00\r",
        "١:٠٠",
    ],  # the last: Arabic-Indic digits, which \d would take
    "partition": ["short\nrm -rf ~", "short$(touch PWNED)", "short partition", "a'b", "short\r"],
    "account": ["acc\nrm -rf ~", "acc;touch PWNED", "acc\x00"],
}


@pytest.mark.parametrize("key,value", [(k, v) for k, vs in HOSTILE.items() for v in vs])
def test_hostile_sbatch_values_are_refused_before_any_script_is_written(ws, key, value):
    root, digests = ws
    with pytest.raises(InputError) as e:
        write_slurm(root, digests, **{"name": "s", key: value})
    assert e.value.value == value and e.value.key in (
        "sweep.name",
        "--slurm-time",
        "--slurm-partition",
        "--slurm-account",
    )
    assert "\n" not in str(e.value) and "\r" not in str(e.value)  # one line
    assert not (root.root / "slurm").exists()


@pytest.mark.parametrize(
    "opt", ["--mem=4G\nrm -rf ~", "--mem=4G\r", "--mem=4G\ttouch", "mem=4G", "", "--comment=\u2028touch PWNED"]
)
def test_hostile_extra_options_are_refused(ws, opt):
    root, digests = ws
    with pytest.raises(InputError, match="^--sbatch: "):
        write_slurm(root, digests, name="s", extra=[opt])
    assert not (root.root / "slurm").exists()


def test_an_interpreter_path_with_a_line_break_is_refused(ws):
    root, digests = ws
    with pytest.raises(InputError, match="^python: "):
        write_slurm(root, digests, name="s", python="/usr/bin/python3\nrm -rf ~")
    assert not (root.root / "slurm").exists()


def test_a_workspace_path_that_would_break_an_sbatch_line_is_refused(tmp_path):
    for bad in ("ws\nrm -rf ~", "my ws", "ws%j", "ws'x"):
        root, digests = workspace(tmp_path / bad)
        with pytest.raises(InputError, match="^workspace: "):
            write_slurm(root, digests, name="s")
        assert not (root.root / "slurm").exists()


def test_values_that_pass_are_inert_in_the_scripts(tmp_path):
    """Shell syntax where bash never reads it (an #SBATCH comment) or quoted: nothing runs."""
    marker = tmp_path / "PWNED"
    root, digests = workspace(tmp_path / "ws$(touch${IFS}PWNED)")  # no whitespace: allowed, and quoted
    hostile_python = f"/nonexistent/py'$(touch {marker})'; echo injected > {marker}"
    paths = write_slurm(
        root,
        digests,
        name="s.1+x",
        time_limit="2-12:30",
        partition="short,long",
        account="proj-1",
        extra=[f"--comment=$(touch {marker}) `touch {marker}`", '--constraint="a&b"', "-N 1"],
        timeout_s=60.0,
        python=hostile_python,
    )
    for name in SCRIPTS:
        bash_n(paths[name.split(".")[0]])
    array = paths["array"].read_text()
    sbatch = [ln for ln in array.splitlines() if ln.startswith("#SBATCH")]
    assert f"#SBATCH --comment=$(touch {marker}) `touch {marker}`" in sbatch
    assert "#SBATCH --time=2-12:30" in sbatch and "#SBATCH --partition=short,long" in sbatch
    # every line is one the generator writes: comments, set, assignments, the fixed commands
    for text in (paths[k].read_text() for k in ("array", "collect", "submit")):
        for ln in text.splitlines():
            assert not ln.startswith(("echo injected", "rm ", "touch")), ln
    assert f"PY={shlex.quote(hostile_python)}" in array.splitlines()
    # run the array task (no point for task 99: it stops there) and the collect step (no python)
    env = dict(os.environ, SLURM_ARRAY_TASK_ID="99")
    r = subprocess.run(["bash", str(paths["array"])], env=env, capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert r.returncode == 2 and "no point for task 99" in r.stderr
    r = subprocess.run(["bash", str(paths["collect"])], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert r.returncode == 127  # the quoted python path, taken as one word, does not exist
    assert not list(tmp_path.rglob("PWNED"))


@pytest.mark.parametrize(
    "option,value",
    [
        ("--slurm-partition", "short\nrm -rf ~"),
        ("--slurm-time", "24:00:00\n#SBATCH --wrap=x"),
        ("--slurm-account", "a$(id)"),
        ("--sbatch", "--mem=1G\ntouch x"),
    ],
)
def test_command_line_refuses_hostile_values_in_one_line(tmp_path, capsys, option, value):
    from liggghts_drum.cli import main

    f = tmp_path / "s.toml"
    f.write_text(
        f'[sweep]\nname = "s"\nbase = "{SCENES / "small.toml"}"\nworkspace = "{tmp_path / "ws"}"\n'
        '[sweep.product]\n"contact.mu_p" = [0.3, 0.7]\n'
    )
    status = main(["sweep", str(f), "--launcher", "slurm", f"{option}={value}"])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and lines[0].startswith(f"error: {option}: "), err
    assert "Traceback" not in err
    assert not (tmp_path / "ws" / "slurm").exists()


def test_command_line_refuses_a_sweep_name_that_injects_lines(tmp_path, capsys):
    from liggghts_drum.cli import main

    f = tmp_path / "s.toml"
    f.write_text(
        '[sweep]\nname = "s\\nrm -rf ~"\n'
        f'base = "{SCENES / "small.toml"}"\nworkspace = "{tmp_path / "ws"}"\n'
        '[sweep.product]\n"contact.mu_p" = [0.3]\n'
    )
    status = main(["sweep", str(f), "--launcher", "slurm"])
    err = capsys.readouterr().err
    assert status == 2 and err.startswith("error: sweep.name: 's\\nrm -rf ~'") and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "ws" / "slurm").exists()
