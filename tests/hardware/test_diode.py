"""Diodes, diode limiters, dead-zone and feedback limiters, against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nlservo import Relay, Saturation
from nlservo.hardware import (
    DeadZoneLimiter,
    Diode,
    DiodeLimiter,
    FeedbackLimiter,
    OpAmp,
)


@settings(max_examples=50, deadline=None)
@given(i=st.floats(1e-9, 1e-2), extra=st.floats(0.0, 1e4))
def test_diode_current_inverts_voltage(i, extra):
    d = Diode()
    v = d.voltage(i) + i * extra
    assert d.current(v, extra) == pytest.approx(i, rel=1e-9)


def test_diode_rejects_bad_values():
    for kw in ({"saturation_current": 0.0}, {"emission": -1.0}, {"series_resistance": -1.0}):
        with pytest.raises(ValueError):
            Diode(**kw)


def test_limiter_reduces_to_saturation():
    x = np.linspace(-60, 60, 241)
    ideal = Saturation(25.0, 1.0)
    yi, _ = ideal.output(x)
    errs = []
    for f in (1.0, 1e-2, 1e-4):
        lim = DiodeLimiter(25.0, diode=Diode().scaled(f), bias_resistance=250.0 * f)
        errs.append(np.max(np.abs(lim(x) - yi)))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-3 and errs[0] > 0.2  # the real diode's corner is visibly soft


def test_limiter_node_against_lambert_w():
    # Beyond the corner only the upper clamp conducts; the node voltage then follows from the
    # diode law in closed form (Lambert W), independently of the solver.
    from scipy.special import lambertw

    lim = DiodeLimiter(25.0)
    d = lim.diode
    R = lim.thevenin_resistance
    r = lim.bias_resistance + d.series_resistance
    for x in (24.0, 25.0, 26.0, 40.0):
        Is, nvt = d.saturation_current, d.nvt
        # the reverse-biased lower diode leaks I_s out of the node
        vth = x * lim.load_resistance / (lim.input_resistance + lim.load_resistance) - Is * R
        Rt = R + r
        y = (nvt / Rt) * lambertw((Is * Rt / nvt) * np.exp((vth - lim.bias + Is * Rt) / nvt)).real
        i = y - Is
        v = vth - i * R
        assert lim.node_voltage(x) == pytest.approx(v, rel=1e-9)


def test_corner_width_closed_form_against_numeric():
    lim = DiodeLimiter(25.0)
    x = np.linspace(20.0, 30.0, 40001)
    slope = np.gradient(np.asarray(lim(x)), x) / lim.slope
    x90 = x[np.argmin(np.abs(slope - 0.9))]
    x10 = x[np.argmin(np.abs(slope - 0.1))]
    assert x10 - x90 == pytest.approx(lim.corner_width(), abs=2e-3)


def test_corner_width_scales_with_diode_law():
    widths = [
        DiodeLimiter(25.0, diode=Diode().scaled(f), bias_resistance=0.0).corner_width()
        for f in (1.0, 0.5, 0.25)
    ]
    # ~ 2 (9 - 1/9 + ln 81) n V_T for r -> 0: halving n V_T halves the width
    nvt = Diode().nvt
    assert widths[0] == pytest.approx(2 * (9 - 1 / 9 + math.log(81)) * nvt, rel=5e-3)
    assert widths[1] / widths[0] == pytest.approx(0.5, rel=1e-2)
    assert widths[2] / widths[1] == pytest.approx(0.5, rel=1e-2)


@pytest.mark.parametrize(
    "kwargs",
    [{"level": 0.0}, {"level": 10.0, "slope": -1.0}, {"level": 10.0, "input_resistance": 0.0}],
)
def test_limiter_rejects_bad_values(kwargs):
    with pytest.raises(ValueError):
        DiodeLimiter(**kwargs)


def test_residual_slope_too_big_for_corner():
    lim = DiodeLimiter(10.0, bias_resistance=1e4)
    with pytest.raises(ValueError, match="residual slope"):
        lim.corner_width()


def test_deadzone_reduces_to_ideal():
    x = np.linspace(-30, 30, 121)
    ideal = np.where(np.abs(x) > 10, x - np.sign(x) * 10, 0.0)
    sharp = DeadZoneLimiter(
        10.0, limiter=DiodeLimiter(10.0, diode=Diode().scaled(1e-5), bias_resistance=0.0)
    )
    np.testing.assert_allclose(sharp(x), ideal, atol=1e-3)
    with pytest.raises(ValueError, match="slope"):
        DeadZoneLimiter(10.0, limiter=DiodeLimiter(10.0, slope=2.0))


def test_feedback_limiter_limits():
    x = np.linspace(-60, 60, 121)
    yi, _ = Saturation(25.0, 0.5).output(x)
    sharp = FeedbackLimiter(25.0, 0.5, diode=Diode().scaled(1e-5), bias_resistance=0.0)
    np.testing.assert_allclose(sharp(x), yi, atol=1e-3)
    # on-off: with A0 -> inf and a sharp zener the element is the ideal relay
    xs = np.array([-1.0, -1e-3, 1e-3, 1.0])
    for a0, tol in ((1e4, 0.5), (1e8, 1e-3)):
        relay = FeedbackLimiter(
            10.0, None, amp=OpAmp(a0), diode=Diode().scaled(1e-5), bias_resistance=0.0
        )
        np.testing.assert_allclose(relay(xs), 10.0 * np.sign(xs), atol=tol)
    assert isinstance(relay.ideal(), Relay)


def test_calibration_and_evaluation_memos_give_the_fresh_values():
    # the remembered trim and tabulation against a fresh calibration and solve (memos cleared)
    from nlservo.hardware import _diode

    amp = OpAmp(15000.0)
    x = np.linspace(-3.0, 3.0, 501)
    first = FeedbackLimiter(5.0, None, amp=amp)
    y1 = first(x)
    y1[0] = 99.0  # the caller's copy: the memo is not touched
    again = FeedbackLimiter(5.0, None, amp=amp)
    assert again.bias == first.bias
    y2 = again(x)
    _diode._CALIBRATED.clear()
    _diode._EVALUATED.clear()
    fresh = FeedbackLimiter(5.0, None, amp=amp)
    assert fresh.bias == first.bias
    np.testing.assert_array_equal(y2, fresh(x))
    assert y2[0] != 99.0
    # another limiter (or another bias) is not a hit
    other = FeedbackLimiter(5.25, None, amp=amp)
    assert other.bias != first.bias and not np.array_equal(other(x), y2)
    lim = DiodeLimiter(10.0)
    y_lim = lim(x * 5.0)
    np.testing.assert_array_equal(DiodeLimiter(10.0)(x * 5.0), y_lim)  # both memos hit
    _diode._CALIBRATED.clear()
    _diode._EVALUATED.clear()
    fresh_lim = DiodeLimiter(10.0)
    assert fresh_lim.bias == lim.bias
    np.testing.assert_array_equal(fresh_lim(x * 5.0), y_lim)


def test_diode_current_float_path_is_the_array_path_bit_for_bit():
    rng = np.random.default_rng(4)
    vs = np.concatenate([rng.uniform(-5, 5, 300), rng.uniform(-0.8, 0.8, 300), [0.0, 700.0]])
    for d in (Diode(), Diode().scaled(1e-3)):
        for extra in (0.0, 250.0, 1e3):
            ref = np.asarray(d.current(vs, extra))
            got = [d.current(v, extra) for v in vs.tolist()]
            assert all(type(g) is float for g in got)
            np.testing.assert_array_equal(got, ref)


def test_shared_currents_solve_is_the_separate_f_and_df_solve(monkeypatch):
    # fdf (the currents computed once per iterate) against f and df called separately
    from nlservo.hardware import _diode

    x = np.linspace(-40.0, 40.0, 401)
    limiters = (DiodeLimiter(10.0), FeedbackLimiter(5.0, None, amp=OpAmp(15000.0)))
    fast = [np.asarray(lim._output(x)) for lim in limiters]
    separate = _diode._solve_monotone

    def without_fdf(f, df, lo, hi, iters=200, tol=1e-13, fdf=None):
        return separate(f, df, lo, hi, iters, tol)

    monkeypatch.setattr(_diode, "_solve_monotone", without_fdf)
    for lim, y in zip(limiters, fast, strict=True):
        np.testing.assert_array_equal(np.asarray(lim._output(x)), y)
