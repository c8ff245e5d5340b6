# pre-commit (https://pre-commit.com): `pip install pre-commit && pre-commit install`, then every
# commit runs ruff's linter (with --fix) and formatter with pyproject.toml's [tool.ruff] settings.
# rev is the ruff the test extra installs in .venv (tests/unit/test_precommit.py keeps them equal).
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.7
    hooks:
      - id: ruff
        args: [--fix]
      - id: ruff-format
