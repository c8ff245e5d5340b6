"""Class: Python warnings reach the user as one-line log messages (issue 24 § 3).

Before, a numpy RuntimeWarning in a blown-up numpy run, or any library's UserWarning, was printed by
Python itself as ``/path/file.py:723: UserWarning: ...`` plus the source line. The command line's
console configuration now routes every warning through the package's log: one line,
``warning: <category>: <message>``.
"""

import subprocess
import sys


def test_a_warning_during_a_command_is_one_plain_line():
    code = (
        "import warnings, sys\n"
        "from liggghts_drum.console import configure\n"
        "configure()\n"
        "warnings.warn('the bed left the drum\\nsecond line', UserWarning)\n"
        "import numpy as np\n"
        "np.array([1.0]) / np.array([0.0])\n"
    )
    res = subprocess.run([sys.executable, "-W", "always", "-c", code], capture_output=True, text=True, timeout=60)
    lines = res.stderr.splitlines()
    assert lines[0] == "warning: UserWarning: the bed left the drum"
    assert lines[1] == "warning: RuntimeWarning: divide by zero encountered in divide"
    assert len(lines) == 2 and ".py:" not in res.stderr
