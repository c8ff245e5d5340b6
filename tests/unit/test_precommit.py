"""The pre-commit hooks run the ruff the tests run: same version, linter with --fix and formatter."""

import re
import subprocess

from packaging.specifiers import SpecifierSet
from test_style import ROOT, _ruff

CONFIG = ROOT / ".pre-commit-config.yaml"


def _pyproject_ruff_spec() -> SpecifierSet:
    import tomllib

    test_extra = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]["test"]
    (req,) = [r for r in test_extra if re.match(r"ruff\b", r)]
    return SpecifierSet(req[len("ruff") :])


def test_precommit_runs_ruff_lint_and_format_at_the_installed_version():
    text = CONFIG.read_text()
    assert "repo: https://github.com/astral-sh/ruff-pre-commit" in text
    (rev,) = re.findall(r"^\s*rev:\s*v?(\S+)", text, flags=re.M)
    ids = re.findall(r"^\s*-\s*id:\s*(\S+)", text, flags=re.M)
    assert ids == ["ruff", "ruff-format"]
    assert re.search(r"id: ruff\n\s+args: \[--fix\]", text)
    installed = subprocess.run([*_ruff(), "--version"], capture_output=True, text=True, check=True).stdout.split()[1]
    assert rev == installed, f".pre-commit-config.yaml pins ruff {rev}, the test extra installed {installed}"
    assert rev in _pyproject_ruff_spec()


def test_the_tools_the_tests_check_are_pinned_exactly():
    """A new ruff release must not fail a fresh clone: the test extra and constraints.txt pin the hook's rev."""
    (rev,) = re.findall(r"^\s*rev:\s*v?(\S+)", CONFIG.read_text(), flags=re.M)
    assert str(_pyproject_ruff_spec()) == f"=={rev}"
    pins = dict(line.split("==", 1) for line in (ROOT / "constraints.txt").read_text().splitlines() if "==" in line)
    assert pins.get("ruff") == rev
    for tool in ("numpy", "scipy", "pytest", "matplotlib", "pandas"):  # whose output the tests check
        assert tool in pins, f"constraints.txt does not pin {tool}"
    assert "-c constraints.txt" in (ROOT / "setup.sh").read_text()


def test_readme_names_the_hooks():
    assert ".pre-commit-config.yaml" in (ROOT / "README.md").read_text()
