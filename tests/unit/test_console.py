"""Logging as the command line configures it: INFO and up on stderr, plain; stdout left alone."""

import logging

import pytest

from liggghts_drum.console import configure


@pytest.fixture
def log():
    configure()
    yield logging.getLogger("liggghts_drum.test_console")
    configure()  # a fresh handler for whichever test comes next


def test_info_is_plain_warnings_and_errors_say_so_once(log, capsys):
    log.debug("not shown")
    log.info("sweep demo: %d points", 4)
    log.warning("point %s: %s", "p", "t_col/5")
    log.error("error: run folder: 'x' — busy")
    log.warning("interrupted: SIGTERM (run folder x); run again to resume")
    out, err = capsys.readouterr()
    assert out == ""
    assert err.splitlines() == [
        "sweep demo: 4 points",
        "warning: point p: t_col/5",
        "error: run folder: 'x' — busy",
        "interrupted: SIGTERM (run folder x); run again to resume",
    ]


def test_a_logged_exception_keeps_its_traceback(log, capsys):
    try:
        raise ZeroDivisionError("boom")
    except ZeroDivisionError:
        log.exception("point p: ZeroDivisionError: boom")
    err = capsys.readouterr().err
    assert err.startswith("error: point p: ZeroDivisionError: boom\nTraceback") and "ZeroDivisionError: boom" in err


def test_configuring_twice_does_not_print_twice(log, capsys):
    configure()
    log.info("once")
    assert capsys.readouterr().err == "once\n"
