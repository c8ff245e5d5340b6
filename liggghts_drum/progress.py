"""One progress display for long work: steps done / total, rate, ETA.

On a terminal it redraws one line; otherwise (CI, a log file) it prints a line at every 10 % so a
log stays short.
"""

from __future__ import annotations

import sys
import time


def _hms(seconds: float) -> str:
    seconds = max(0, int(seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class Progress:
    """Report progress of a run towards ``total`` steps.

    Parameters
    ----------
    total : int
        Steps to reach.
    label : str
        Shown before the bar.
    start : int
        Step the work starts from (a resumed run starts part-way).
    per_step : float
        Work per step (e.g. particles) for the rate, in particle-steps per second.
    stream : file, optional
        Where to write (default: stderr).
    """

    def __init__(
        self, total: int, label: str = "", start: int = 0, per_step: float = 1.0, stream=None, enabled: bool = True
    ):
        self.total, self.label, self.start, self.per_step = max(1, total), label, start, per_step
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.t0 = time.monotonic()
        self._last_decile = -1
        self.step = start

    def update(self, step: int) -> None:
        """Record that ``step`` has been reached and redraw if due."""
        self.step = step
        if not self.enabled:
            return
        frac = min(1.0, step / self.total)
        elapsed = time.monotonic() - self.t0
        done = step - self.start
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - step) / rate if rate > 0 else float("nan")
        width = 28
        bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
        msg = (
            f"{self.label} [{bar}] {100 * frac:5.1f}% step {step}/{self.total} "
            f"{rate * self.per_step:.3g} particle-steps/s ETA {_hms(eta) if rate > 0 else '?'}"
        )
        if self.tty:
            self.stream.write("\r" + msg)
            self.stream.flush()
        else:
            decile = int(10 * frac)
            if decile > self._last_decile:
                self._last_decile = decile
                self.stream.write(msg + "\n")
                self.stream.flush()

    def close(self) -> None:
        """Finish the display line."""
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()
