"""tests/proc.py: a failing command names itself, its exit status and its stderr tail."""

import sys

import pytest
from proc import require, run


def test_a_failing_command_is_described():
    res = run([sys.executable, "-c", "import sys; print('out'); sys.exit('boom: the cause')"], ok=None)
    with pytest.raises(pytest.fail.Exception) as exc:
        require(res)
    text = str(exc.value)
    assert "exit status: 1" in text and "boom: the cause" in text and "-c" in text


def test_a_missing_file_is_named_even_at_status_0(tmp_path):
    with pytest.raises(pytest.fail.Exception, match="missing .*never.json"):
        run([sys.executable, "-c", "pass"], files=[tmp_path / "never.json"])


def test_success_returns_the_result():
    assert run([sys.executable, "-c", "print(42)"]).stdout.strip() == "42"
