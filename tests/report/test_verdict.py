"""The verdict scale and the functions that derive verdicts."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from nlservo.report import Verdict, combine, compare, judge_checks


def test_scalar_verdicts():
    assert compare(1.0, 1.004, 0.005).verdict is Verdict.CONFIRMED
    assert compare(1.0, 1.006, 0.005).verdict is Verdict.NOT_CONFIRMED
    c = compare(0.659, 0.680, 0.005, corrected=0.681)
    assert c.verdict is Verdict.CORRECTED
    assert c.corrected_deviation == pytest.approx(0.001)
    # a correction that does not help leaves the claim refuted
    assert compare(0.659, 0.680, 0.005, corrected=0.7).verdict is Verdict.NOT_CONFIRMED


def test_array_deviation_is_the_largest_and_half_refuted_is_partly():
    c = compare([1.0, 2.0, 3.0], [1.0, 2.2, 3.01], 0.05)
    assert c.deviation == pytest.approx(0.2)
    assert c.within == 2 and c.count == 3
    assert c.verdict is Verdict.PARTLY
    assert c.margin == pytest.approx((0.05 - 0.2) / 0.05)


def test_relative():
    c = compare([10.0, 100.0], [10.1, 100.5], 0.011, relative=True)
    assert c.deviation == pytest.approx(0.01)
    assert c.verdict is Verdict.CONFIRMED
    with pytest.raises(ValueError, match="non-zero"):
        compare(0.0, 1.0, 0.1, relative=True)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"thesis": 1.0, "recomputed": 1.0, "tolerance": 0.0}, "tolerance must be"),
        ({"thesis": 1.0, "recomputed": 1.0, "tolerance": True}, "tolerance must be"),
        ({"thesis": np.nan, "recomputed": 1.0, "tolerance": 0.1}, "thesis must be finite"),
        ({"thesis": [1, 2], "recomputed": [1.0], "tolerance": 0.1}, "one shape"),
        ({"thesis": True, "recomputed": 1.0, "tolerance": 0.1}, "bool"),
        ({"thesis": [], "recomputed": [], "tolerance": 0.1}, "at least one"),
    ],
)
def test_compare_rejects(kwargs, match):
    with pytest.raises(ValueError, match=match):
        compare(**kwargs)


def test_judge_checks_and_combine():
    assert judge_checks([True, True]) is Verdict.CONFIRMED
    assert judge_checks({"a": True, "b": False}) is Verdict.PARTLY
    assert judge_checks([np.False_]) is Verdict.NOT_CONFIRMED
    with pytest.raises(ValueError, match="booleans"):
        judge_checks([1, 0])
    with pytest.raises(ValueError, match="at least one"):
        judge_checks([])
    assert combine([Verdict.CONFIRMED, compare(1, 1, 0.1)]) is Verdict.CONFIRMED
    assert combine([Verdict.CORRECTED, Verdict.CONFIRMED]) is Verdict.CORRECTED
    assert combine([Verdict.NOT_CONFIRMED] * 2) is Verdict.NOT_CONFIRMED
    assert combine([Verdict.CORRECTED, Verdict.NOT_CONFIRMED]) is Verdict.PARTLY
    assert combine([Verdict.PARTLY]) is Verdict.PARTLY


def _dyadic(x: float) -> float:
    """``x`` rounded to a multiple of 2**-20: then ``t + shift - t == shift`` exactly for the
    values and shifts below, so one shift gives every entry the same deviation (with arbitrary
    floats, rounding in ``t + shift`` can put one entry a hair above ``tol`` and another on it)."""
    return round(x * 2.0**20) / 2.0**20


@given(
    st.lists(st.floats(-1e3, 1e3).map(_dyadic), min_size=1, max_size=8),
    st.floats(1e-6, 10.0),
    st.floats(-20.0, 20.0).map(_dyadic),
)
def test_verdict_follows_the_deviation(values, tol, shift):
    t = np.array(values)
    c = compare(t, t + shift, tol)
    assert c.deviation == pytest.approx(abs(shift), abs=1e-9)
    assert (c.verdict is Verdict.CONFIRMED) == (c.deviation <= tol)
    assert c.verdict in (Verdict.CONFIRMED, Verdict.NOT_CONFIRMED)  # one shift: all or none


def test_every_verdict_has_a_meaning():
    assert all(v.meaning.endswith(".") for v in Verdict)
    assert "contradicts" in Verdict.NOT_CONFIRMED.meaning
