"""The code style CI enforces: ruff's linter and formatter, configured in pyproject.toml."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _ruff() -> list[str]:
    exe = Path(sys.executable).with_name("ruff")
    if exe.exists():
        return [str(exe)]
    found = shutil.which("ruff")
    if found is None:
        pytest.fail("ruff is not installed: run ./setup.sh (it installs the test extras, ruff among them)")
    return [found]


def test_ruff_lint_is_clean():
    res = subprocess.run(
        [*_ruff(), "check", "--no-cache", "--output-format", "concise", "."], cwd=ROOT, capture_output=True, text=True
    )
    assert res.returncode == 0, res.stdout + res.stderr


def test_ruff_format_leaves_every_file_unchanged():
    res = subprocess.run([*_ruff(), "format", "--no-cache", "--check", "."], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, "run `.venv/bin/ruff format .`:\n" + res.stdout + res.stderr
