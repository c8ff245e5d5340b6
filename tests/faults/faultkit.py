"""Helpers for fault injection on real LIGGGHTS runs of the small scene, shortened (a few CPU seconds each).

Helpers start ``python -m liggghts_drum run`` as a separate process (as a user would), wait for
its solver, and find processes by their working directory in /proc, so a test can tell whether a
solver outlived its parent. Every process a test started, or left behind in its tmp folder, is
killed at teardown.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "reference" / "third2010" / "scenes" / "small.toml"


def short_small_toml(name: str = "small") -> str:
    """small.toml, shortened: 0.05 s settling, 0.2 revolutions (about 1.25 s simulated)."""
    import tomli_w

    from liggghts_drum.scene import load

    scene = load(SMALL).replace(
        **{"name": name, "run.revolutions": 0.2, "run.settle_s": 0.05, "run.restart_interval_s": 0.5}
    )
    return tomli_w.dumps(scene.to_dict())


def procs_in(folder: Path) -> list[tuple[int, str]]:
    """``[(pid, command)]`` of every process whose working directory is ``folder`` (or below it)."""
    folder = str(Path(folder).resolve())
    found = []
    for p in Path("/proc").iterdir():
        if not p.name.isdigit():
            continue
        try:
            cwd = os.readlink(p / "cwd")
            cmd = (p / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
        except OSError:
            continue
        if (cwd == folder or cwd.startswith(folder + "/")) and cmd:
            found.append((int(p.name), cmd))
    return found


def solvers_in(folder: Path) -> list[int]:
    return [pid for pid, cmd in procs_in(folder) if "liggghts" in cmd.split(" ")[0] or " -in " in cmd]


def wait_for(pred, timeout_s: float = 120.0, what: str = "condition"):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        v = pred()
        if v:
            return v
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}")


def record(folder: Path) -> dict:
    try:
        return json.loads((Path(folder) / "run.json").read_text())
    except (OSError, ValueError):
        return {}


def last_step(folder: Path) -> int:
    from liggghts_drum.liggghts import checks

    steps = [checks.last_step(p.read_text(errors="replace")) or 0 for p in Path(folder).glob("log*.liggghts")]
    return max(steps, default=0)


class Runs:
    """Start ``python -m liggghts_drum ...`` processes; kill leftovers at teardown."""

    def __init__(self, tmp_path: Path):
        self.tmp, self.procs = tmp_path, []

    def cmd(self, *args) -> list[str]:
        return [sys.executable, "-m", "liggghts_drum", *map(str, args)]

    def start(self, *args) -> subprocess.Popen:
        p = subprocess.Popen(
            self.cmd(*args),
            cwd=self.tmp,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=dict(os.environ, PYTHONUNBUFFERED="1"),
        )
        self.procs.append(p)
        return p

    def run(self, *args, timeout: float = 1800.0, env: dict | None = None) -> subprocess.CompletedProcess:
        return subprocess.run(self.cmd(*args), cwd=self.tmp, capture_output=True, text=True, timeout=timeout, env=env)

    def cleanup(self):
        for p in self.procs:
            if p.poll() is None:
                p.kill()
                p.wait()
        for pid, _ in procs_in(self.tmp):
            if pid != os.getpid():
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
