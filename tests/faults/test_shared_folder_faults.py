"""Class: results in a shared project folder are as readable as the user's umask allows (issue 24 § 4).

Every record goes through :func:`liggghts_drum.io.atomic_write_text` (tmp file + rename); its tmp file
came from ``mkstemp``, mode 0600, so collaborators could not read ``summary.csv``, ``run.json`` or
``summary.json``. The mode is now what ``open()`` would give: 0666 less the umask.
"""

import os
import stat

import pytest

from liggghts_drum.io import atomic_write_text, write_json


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o002, 0o664), (0o077, 0o600)])
def test_records_get_the_mode_the_umask_gives(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        a = write_json(tmp_path / "run.json", {"status": "ok"})
        b = atomic_write_text(tmp_path / "summary.csv", "x\n")
    finally:
        os.umask(old)
    for f in (a, b):
        assert stat.S_IMODE(f.stat().st_mode) == mode, f
    assert os.umask(old) == old  # the umask itself is left as it was
    os.umask(old)
