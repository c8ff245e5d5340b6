"""crosscheck's exit rule on record lists: 0 for pass/info/unstable/known limits, 1 on a regression."""

import math
import re
from pathlib import Path

import pytest

from liggghts_drum.crosscheck import common, format_table
from liggghts_drum.crosscheck.common import FAIL, INFO, KNOWN, KNOWN_LIMITS, PASS, Record

DOCS = Path(__file__).resolve().parents[2] / "docs"
LIMIT_CASE = "stability e, eta = 0.98, numpy AB3"
LIMIT_Q = "rel. error of e at dt/t_col = 0.0333"


def _scan_record(case: str, quantity: str, err: float, tol: float = 0.205) -> Record:
    """A stability record at the scene's dt, judged as stability.py judges it."""
    r = Record(4, case, quantity, None, err, None, tol, relative=False)
    r.verdict = PASS if abs(err) <= tol else FAIL
    return r


def _checked(value: float, reference: float = 1.0, tol: float = 0.01) -> Record:
    return Record(1, "head-on pair", "e", value, value, reference, tol).judge()


def _status(records):
    return common.exit_status(common.mark_known(records))


def test_pass_info_and_unstable_exit_0():
    unstable = Record(4, "stability e, eta = 0.22, LIGGGHTS", "x", math.nan, None, None, None, verdict="unstable")
    info = Record(2, "trajectories", "rate", 3.0, 3.1, None, None).judge()
    recs = [_checked(1.001), info, unstable]
    assert [r.verdict for r in recs] == [PASS, INFO, "unstable"]
    assert _status(recs) == 0


def test_a_failed_check_is_a_regression():
    recs = [_checked(1.001), _checked(1.05)]
    assert recs[1].verdict == FAIL
    assert _status(recs) == 1
    assert common.regressions(recs) == [recs[1]]


def test_the_documented_limit_exits_0_and_says_why():
    recs = [
        _checked(1.0),
        _scan_record(LIMIT_CASE, LIMIT_Q, 0.81),
        _scan_record(LIMIT_CASE[:-9] + "LIGGGHTS", LIMIT_Q, 0.48),
    ]
    assert [r.verdict for r in recs] == [PASS, FAIL, FAIL]
    assert _status(recs) == 0
    assert [r.verdict for r in recs] == [PASS, KNOWN, KNOWN]
    assert "docs/crosscheck.md#known-limits" in recs[1].detail
    assert "known limit" in format_table(recs)


@pytest.mark.parametrize(
    ("case", "quantity", "err"),
    [
        (LIMIT_CASE, LIMIT_Q, 1.5),  # the limit grew past what is documented
        (LIMIT_CASE, LIMIT_Q, math.nan),  # the run failed outright
        (LIMIT_CASE, "rel. error of e at dt/t_col = 0.01", 0.3),  # another dt
        ("stability e, eta = 0.9, numpy AB3", LIMIT_Q, 0.3),  # another damping
    ],
)
def test_a_fail_outside_the_limit_is_still_a_regression(case, quantity, err):
    r = _scan_record(case, quantity, err)
    if math.isnan(err):
        r.verdict = FAIL
    assert _status([r]) == 1
    assert r.verdict == FAIL


def test_a_passing_record_is_never_relabelled():
    r = _scan_record(LIMIT_CASE, LIMIT_Q, 0.1)
    assert _status([r]) == 0 and r.verdict == PASS


def test_every_known_limit_is_documented_with_a_reason():
    text = (DOCS / "crosscheck.md").read_text()
    assert "## Known limits" in text
    for k in KNOWN_LIMITS:
        path, _, anchor = k.doc.partition("#")
        assert (DOCS.parent / path).exists()
        assert anchor == re.sub(r"[^a-z0-9 -]", "", "Known limits".lower()).replace(" ", "-")
        assert k.quantity in text and k.case_prefix.rstrip(", ") in text
        assert len(k.reason) > 40 and k.worst > 0
