"""Post-run checks on a LIGGGHTS log: small objects, each ``check(log) -> Finding | None``.

In the style of custodian's error handlers: every check reads only the log text (and the numbers
the run expected), so each is unit-tested against a saved failing log without the binary.
:func:`run_checks` applies them in order of how well they explain a failure.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Finding:
    """What a check found: a one-line reason and the log line that shows it (if any)."""

    check: str
    reason: str
    line: str = ""


@dataclass
class LogContext:
    """What the run expected, for checks that compare against it."""

    expected_grains: int | None = None
    expected_steps: int | None = None
    exit_code: int | None = None
    timed_out: bool = False
    extra: dict = field(default_factory=dict)


class Check:
    """Base class: subclasses implement :meth:`check`."""

    name = "check"

    def check(self, log: str, ctx: LogContext) -> Finding | None:  # pragma: no cover - interface
        raise NotImplementedError


class LostAtoms(Check):
    """``ERROR: Lost atoms: ...`` — particles left the box (blow-up or a leaking wall).

    LIGGGHTS 3.8 prints the current count twice in this message ("original 116 current 116" with
    140 read), so the numbers are not quoted as counts.
    """

    name = "lost_atoms"
    _re = re.compile(r"^ERROR.*Lost atoms.*$", re.M)

    def check(self, log, ctx):
        m = self._re.search(log)
        if m:
            return Finding(
                self.name,
                "particles left the simulation box (LIGGGHTS: lost atoms): the timestep "
                "may be too large for the stiffness, or a wall leaks",
                m.group(0).strip(),
            )
        return None


class NaNThermo(Check):
    """A thermo line with ``nan`` or ``inf``: the integration blew up."""

    name = "nan"
    _re = re.compile(r"^\s*\d+\s+.*\b(-?nan|-?inf)\b.*$", re.M | re.I)

    def check(self, log, ctx):
        m = self._re.search(log)
        if m:
            return Finding(
                self.name,
                "NaN or infinite energy in the thermo output: the integration blew up "
                "(timestep too large for the stiffness?)",
                m.group(0).strip(),
            )
        return None


class ErrorLine(Check):
    """Any other ``ERROR:`` line LIGGGHTS printed."""

    name = "error"
    _re = re.compile(r"^ERROR.*$", re.M)

    def check(self, log, ctx):
        m = self._re.search(log)
        if m:
            return Finding(self.name, f"LIGGGHTS stopped: {m.group(0).strip()}", m.group(0).strip())
        return None


class ParticleCount(Check):
    """The deck must hold exactly the particles asked for (never silently fewer)."""

    name = "particle_count"
    # The deck prints LD_GRAINS after creating the particles (clumps are inserted after the
    # groups are made); older logs only have the group line.
    _re = re.compile(r"^LD_GRAINS (\d+)\s*$|^\s*(\d+) atoms in group grains\s*$", re.M)

    def check(self, log, ctx):
        if ctx.expected_grains is None:
            return None
        found = list(self._re.finditer(log))
        printed = [m for m in found if m.group(1) is not None]
        m = printed[-1] if printed else (found[-1] if found else None)
        if m is None:
            return None  # the run died before the groups were made; another check explains why
        got = int(m.group(1) or m.group(2))
        if got != ctx.expected_grains:
            return Finding(
                self.name,
                f"the deck holds {got} particle spheres, {ctx.expected_grains} were asked for",
                m.group(0).strip(),
            )
        return None


class Timeout(Check):
    """The run exceeded its time limit and was stopped."""

    name = "timeout"

    def check(self, log, ctx):
        if ctx.timed_out:
            return Finding(
                self.name,
                "the run exceeded its time limit and was stopped (it resumes from its "
                "last restart file when run again)",
            )
        return None


class Interrupted(Check):
    """The run was stopped by a signal sent to the Python process (forwarded to the solver)."""

    name = "interrupted"

    def check(self, log, ctx):
        sig = ctx.extra.get("signal")
        if sig:
            return Finding(self.name, f"stopped by {sig} (it resumes from its last restart file when run again)")
        return None


class NonZeroExit(Check):
    """The process exited with a non-zero status."""

    name = "exit_status"

    def check(self, log, ctx):
        if ctx.exit_code not in (None, 0):
            return Finding(self.name, f"liggghts exited with status {ctx.exit_code}")
        return None


class NotFinished(Check):
    """The deck prints ``LD_DONE <steps>`` at its end; without it the run did not complete."""

    name = "not_finished"
    _re = re.compile(r"^LD_DONE (\d+)\s*$", re.M)

    def check(self, log, ctx):
        m = self._re.search(log)
        if m is None:
            return Finding(self.name, "the log ends before the deck's last command (LD_DONE missing)")
        if ctx.expected_steps is not None and int(m.group(1)) != ctx.expected_steps:
            return Finding(self.name, f"the run ended at step {m.group(1)}, expected {ctx.expected_steps}", m.group(0))
        return None


#: In order: specific explanations first, generic ones last.
DEFAULT_CHECKS: tuple[Check, ...] = (
    Timeout(),
    LostAtoms(),
    NaNThermo(),
    ParticleCount(),
    ErrorLine(),
    NonZeroExit(),
    NotFinished(),
)


def run_checks(log: str, ctx: LogContext, checks=DEFAULT_CHECKS) -> list[Finding]:
    """All findings, most specific first; an empty list means the run looks sound."""
    return [f for f in (c.check(log, ctx) for c in checks) if f is not None]


#: Checks whose finding means the run failed whatever else happened (a timeout or a signal too).
FATAL = ("lost_atoms", "nan", "particle_count")
#: Checks that need only the log text: run on the growing log while the solver runs, to stop it early.
LIVE_CHECKS: tuple[Check, ...] = (LostAtoms(), NaNThermo())


def verdict(log: str, ctx: LogContext) -> tuple[str, list[Finding]]:
    """``("ok" | "failed" | "interrupted", findings)``: a failure finding wins over an interruption."""
    found = run_checks(log, ctx, (Interrupted(),) + DEFAULT_CHECKS)
    if not found:
        return "ok", found
    fatal = [f for f in found if f.check in FATAL]
    if fatal:
        return "failed", fatal + [f for f in found if f not in fatal]
    if found[0].check in ("timeout", "interrupted"):
        return "interrupted", found
    return "failed", found


class LiveLog:
    """Reads a growing log incrementally; each call returns the new complete lines' text."""

    def __init__(self, path):
        self.path, self.offset, self.partial = path, 0, b""

    def read(self) -> str:
        try:
            with open(self.path, "rb") as fh:
                fh.seek(self.offset)
                data = fh.read()
        except OSError:
            return ""
        self.offset += len(data)
        data = self.partial + data
        head, sep, self.partial = data.rpartition(b"\n")
        return (head + sep).decode(errors="replace")


def live_finding(text: str, checks=LIVE_CHECKS) -> Finding | None:
    """The first finding of the log-only failure checks in ``text`` (new lines of a running log)."""
    ctx = LogContext()
    return next((f for f in (c.check(text, ctx) for c in checks) if f is not None), None)


_THERMO_HEAD = re.compile(r"^\s*Step\s+Atoms\b.*$", re.M)


def thermo_rows(log: str) -> list[dict]:
    """Parse every thermo table in a log into dicts keyed by column name (``Step``, ``Atoms``, ...)."""
    rows = []
    lines = log.splitlines()
    header = None
    for ln in lines:
        if _THERMO_HEAD.match(ln):
            header = ln.split()
            continue
        if header is None:
            continue
        parts = ln.split()
        if len(parts) != len(header) or not parts[0].isdigit():
            if ln.startswith("Loop time"):
                header = None
            continue
        try:
            rows.append({h: float(v) for h, v in zip(header, parts)})
        except ValueError:
            continue
    return rows


def last_step(log: str) -> int | None:
    """The last timestep printed in a thermo table, or None."""
    rows = thermo_rows(log)
    return int(rows[-1]["Step"]) if rows else None


def tail(text: str, n: int = 25) -> str:
    """The last ``n`` lines of a text."""
    return "\n".join(text.rstrip().splitlines()[-n:])
