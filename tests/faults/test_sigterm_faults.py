"""Class: SIGTERM outside a simulation is an interruption, not a silent exit 143 (issue 24 § 3).

A simulation records SIGTERM as ``interrupted`` (its own handlers); the analysis, a ParaView export
or a plan had none, so SIGTERM killed the process with status 143 and no word. The command line now
handles SIGTERM and SIGHUP there like Ctrl-C: one line saying how to resume, exit 130.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from liggghts_drum.analysis.synthetic import rigid_beds, write_bed_dump


def test_sigterm_during_the_analysis_says_how_to_resume(tmp_path):
    make = rigid_beds(7, 20000)
    write_bed_dump(tmp_path / "dump.txt", 100, make, step0=0, dstep=1000)  # some seconds of analysis
    p = subprocess.Popen(
        [sys.executable, "-m", "liggghts_drum", "analyze", str(tmp_path / "dump.txt"), "-o", str(tmp_path / "a")]
        + ["--rpm", "10", "--drum-diameter-m", "0.1"],
        stderr=subprocess.PIPE,
        text=True,
    )
    dump = str(tmp_path / "dump.txt")

    def reading() -> bool:  # the dump is open: past the imports (and main's handlers), into the frames
        try:
            return any(os.readlink(f) == dump for f in Path(f"/proc/{p.pid}/fd").iterdir())
        except OSError:
            return False

    t0 = time.monotonic()
    while not reading() and p.poll() is None and time.monotonic() - t0 < 120:
        time.sleep(0.05)
    assert p.poll() is None, "the analysis finished before the signal: make the dump larger"
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, (p.returncode, err[-2000:])
    assert err.strip().splitlines()[-1] == "error: interrupted; run the same command again to resume"
    assert "Traceback" not in err
