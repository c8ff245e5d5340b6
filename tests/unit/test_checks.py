"""Each post-run check against a saved log from a real (failing) LIGGGHTS run; no binary needed."""

from pathlib import Path

from liggghts_drum.liggghts import checks

LOGS = Path(__file__).resolve().parent.parent / "data" / "logs"


def _findings(name, **ctx):
    return checks.run_checks((LOGS / name).read_text(errors="replace"), checks.LogContext(**ctx))


def test_complete_log_has_no_findings():
    assert _findings("ok_small.log", expected_grains=300, expected_steps=309678, exit_code=0) == []


def test_lost_atoms():
    f = _findings("lost_atoms.log", expected_grains=300, exit_code=1)
    assert f[0].check == "lost_atoms" and "left the simulation box" in f[0].reason
    assert "Lost atoms" in f[0].line


def test_blow_up_reported_as_lost_atoms():
    assert _findings("blowup_dt_equals_tcol.log", exit_code=1)[0].check == "lost_atoms"


def test_illegal_command():
    f = _findings("illegal_command.log", exit_code=1)
    assert f[0].check == "error" and "Illegal neigh_modify command" in f[0].reason


def test_nan_found_before_the_error_line():
    f = _findings("nan_thermo.log", exit_code=1)
    assert [x.check for x in f][:2] == ["lost_atoms", "nan"]
    assert "-nan" in f[1].line


def test_truncated_log_is_not_finished():
    f = _findings("truncated.log", expected_grains=300, expected_steps=309678, exit_code=0)
    assert [x.check for x in f] == ["not_finished"]


def test_wrong_particle_count():
    f = _findings("ok_small.log", expected_grains=301, expected_steps=309678, exit_code=0)
    assert f[0].check == "particle_count" and "300" in f[0].reason and "301" in f[0].reason


def test_wrong_end_step_and_timeout():
    f = _findings("ok_small.log", expected_grains=300, expected_steps=1000, exit_code=0)
    assert f[0].check == "not_finished"
    f = _findings("truncated.log", timed_out=True, exit_code=-15)
    assert f[0].check == "timeout"


def test_thermo_parsing():
    rows = checks.thermo_rows((LOGS / "ok_small.log").read_text())
    assert rows[0]["Step"] == 0 and rows[-1]["Step"] == 309678
    assert all(r["Atoms"] == 300 for r in rows)
    steps = [r["Step"] for r in rows]
    assert steps == sorted(steps)
    assert checks.last_step((LOGS / "truncated.log").read_text()) < 309678
