"""CI runs README's test command, on both cores: the plugin that spreads it is installed and pinned."""

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _readme_test_command() -> str:
    text = (ROOT / "README.md").read_text()
    (cmd,) = re.findall(r"^(\./setup\.sh && \.venv/bin/python -m pytest\b.*)$", text, flags=re.M)
    return cmd


def test_ci_runs_readmes_test_command():
    ci = [ln for ln in (ROOT / ".ci" / "run").read_text().splitlines() if ln.startswith("./setup.sh")]
    assert ci == [_readme_test_command()]


def test_the_parallel_run_keeps_a_file_on_one_worker_and_its_plugin_is_pinned():
    """``-n`` is pytest-xdist's: in the test extra and pinned exactly (with execnet, which it runs on);
    ``--dist loadfile`` keeps a module's LIGGGHTS fixture from running once per worker."""
    assert re.search(r"\s-n\s+\d+", _readme_test_command())
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "pytest-xdist" in project["project"]["optional-dependencies"]["test"]
    addopts = project["tool"]["pytest"]["ini_options"]["addopts"].split()
    assert addopts[addopts.index("--dist") + 1] == "loadfile"
    pins = dict(ln.split("==", 1) for ln in (ROOT / "constraints.txt").read_text().splitlines() if "==" in ln)
    assert "pytest-xdist" in pins and "execnet" in pins
