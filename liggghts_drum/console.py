"""What a command shows on the terminal: logging, configured once by the command line.

The package's modules log (``log = logging.getLogger(__name__)``) and never print to stderr;
:func:`configure` (called by :func:`liggghts_drum.cli.main`) sends INFO and above to stderr in a
plain format: the message alone, warnings and errors prefixed ``warning: `` / ``error: `` unless
they start with a status word already (``error:``, ``warning:``, ``interrupted:``, ``stopped at step``, the one-line
forms the exit statuses document). stdout is kept for what a command produces and a user pipes: tables, plans,
listings, result lines (``check``'s table, ``sweep --dry-run``, ``reproduce``'s plan).

A library user who configures nothing sees warnings and errors only (Python's last-resort
handler), and progress not at all.

>>> import logging
>>> record = logging.LogRecord("liggghts_drum.x", logging.WARNING, __file__, 1, "a %s", ("b",), None)
>>> PlainFormatter().format(record)
'warning: a b'
"""

from __future__ import annotations

import logging
import sys
import warnings

__all__ = ["PlainFormatter", "configure"]


STATUS_WORDS = ("error:", "warning:", "interrupted:", "stopped ")


class PlainFormatter(logging.Formatter):
    """``message`` for INFO and below; ``warning: message`` / ``error: message`` above; then any traceback."""

    def format(self, record: logging.LogRecord) -> str:
        msg = record.getMessage()
        if record.levelno >= logging.WARNING and not msg.startswith(STATUS_WORDS):
            msg = ("warning: " if record.levelno < logging.ERROR else "error: ") + msg
        if record.exc_info:
            msg += "\n" + self.formatException(record.exc_info)
        return msg


class _StderrHandler(logging.StreamHandler):
    """Writes to whatever ``sys.stderr`` is when a record comes (tests swap it, so does pytest)."""

    def __init__(self):
        super().__init__(sys.stderr)

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value):  # StreamHandler.__init__ sets it; the property reads sys.stderr instead
        pass


def configure(level: int = logging.INFO) -> None:
    """Send the package's log records at ``level`` and above to stderr, plainly; safe to call again."""
    logger = logging.getLogger("liggghts_drum")
    for h in [h for h in logger.handlers if isinstance(h, _StderrHandler)]:
        logger.removeHandler(h)
    handler = _StderrHandler()
    handler.setFormatter(PlainFormatter())
    logger.addHandler(handler)
    logger.setLevel(level)  # records still propagate: pytest's caplog and an application's root handler see them
    # Python warnings (numpy's RuntimeWarning in a blown-up run, a library's UserWarning) reach the
    # user as one line, ``warning: <category>: <message>``, not as ``file.py:723: UserWarning: ...``
    # with the source line under it.
    warnings.showwarning = _show_warning


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    logging.getLogger("liggghts_drum.warnings").warning("%s: %s", category.__name__, str(message).splitlines()[0])
