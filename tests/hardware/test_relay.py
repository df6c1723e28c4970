"""Comparators, on-off elements, backlash circuits and the variable-gain amplifier."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nlservo import Relay
from nlservo.hardware import (
    DeadZoneBacklash,
    Diode,
    DiodeBacklash,
    OnOffDeadZone,
    OpAmp,
    RegenerativeComparator,
    VariableGainAmplifier,
    ideal_backlash,
)

K2W_LIKE = OpAmp(15000.0, pole_hz=4.4 / 2e-6 / (2 * math.pi * 15000.0), output_limit=50.0)


def test_comparator_static_width_to_ideal():
    for a0 in (1e2, 1e4, 1e6):
        c = RegenerativeComparator(10.0, 5.0, 10.0, a0, unity_gain=1e7, slew_rate=1e7)
        assert c.static_half_width() == pytest.approx(5.0 - 10.0 / a0)
    with pytest.raises(ValueError, match="delta"):
        RegenerativeComparator(10.0, 12.0, 10.0, 1e4)
    with pytest.raises(ValueError, match="dc_gain"):
        RegenerativeComparator(10.0, 5.0, 10.0, 1.5)


def test_comparator_drift_mechanism():
    c = RegenerativeComparator.positive_feedback(10.0, 5.0, K2W_LIKE)
    # switching takes ~L/SR; the loop widens by ~ x' L / SR: compare with that estimate
    a, f = 30.0, 100.0
    xdot = 2 * math.pi * f * math.sqrt(a * a - 25.0)
    est = c.static_half_width() + xdot * c.clamp / c.slew_rate
    assert c.apparent_half_width(a, f) == pytest.approx(est, rel=0.05)
    d1, d2 = c.drift(50.0), c.drift(200.0)
    assert 0 < d1 < d2
    # faster element (10x slew): the drift shrinks about tenfold -> ideal relay
    fast = RegenerativeComparator.positive_feedback(10.0, 5.0, K2W_LIKE, load_capacitance=1e-10)
    assert fast.drift(200.0) < 0.5 * d2
    ideal = RegenerativeComparator(10.0, 5.0, 10.0, 1e9, unity_gain=1e10, slew_rate=1e11)
    assert abs(ideal.drift(200.0)) < 1e-3
    sch = RegenerativeComparator.schmitt(10.0, 5.0)
    assert abs(sch.drift(200.0)) < 0.01


def test_onoff_deadzone_reduces_to_ideal():
    x = np.array([-3.0, -1.0, 0.0, 1.0, 3.0])
    sharp = OnOffDeadZone(
        10.0, 2.0, amp=OpAmp(1e9), diode=Diode().scaled(1e-5), bias_resistance=0.0
    )
    yi, _ = Relay(10.0, deadzone=2.0).output(x)
    np.testing.assert_allclose(sharp(x), yi, atol=1e-3)
    off = OnOffDeadZone(10.0, 2.0, mismatch=0.05)
    assert float(off(0.0)) == pytest.approx(0.25, abs=0.02)  # unequal halves: an offset
    with pytest.raises(ValueError, match="mismatch"):
        OnOffDeadZone(10.0, 2.0, mismatch=1.5)


@settings(max_examples=40, deadline=None)
@given(x=st.lists(st.floats(-10, 10), min_size=1, max_size=50), w=st.floats(0.0, 3.0))
def test_ideal_backlash_properties(x, w):
    y = ideal_backlash(np.array(x), w)
    assert np.all(np.abs(y - np.array(x)) <= w + 1e-12)
    # the output moves only when the input pushes it
    dy = np.diff(np.concatenate([[0.0], y]))
    assert np.all((dy == 0) | (np.abs(y - np.array(x)) >= w - 1e-12))


def test_backlash_frequency_limit():
    bl = DeadZoneBacklash(1.0, gain=100.0, time_constant=1.0)
    # tracking lag x' T / K: at omega the peak relative error is omega T / K
    for w in (0.1, 0.5, 1.0):
        assert bl.tracking_error(5.0, w) == pytest.approx(w / 100.0, rel=0.02)
    fast = DeadZoneBacklash(1.0, gain=1e4, time_constant=1.0)
    assert fast.tracking_error(5.0, 1.0) < 2e-4
    with pytest.raises(ValueError, match="gain"):
        DeadZoneBacklash(1.0, gain=0.0, time_constant=1.0)


@pytest.mark.parametrize(
    ("width", "gain", "a", "w"),
    [
        (1.0, 100.0, 5.0, 1.0),
        (1.0, 100.0, 5.0, 10.0),
        (0.5, 20.0, 2.0, 3.0),
        (1.0, 300.0, 1.5, 0.2),
    ],
)
def test_backlash_sine_response_is_the_integrated_one(width, gain, a, w):
    # the exact piecewise solution against LSODA (rtol 1e-10) on the same circuit and samples
    bl = DeadZoneBacklash(width, gain=gain, time_constant=1.0)
    t = np.linspace(0.0, 3 * 2 * math.pi / w, 3001)
    y = bl.sine_response(a, w, t)
    ref = bl.respond(lambda tt: a * math.sin(w * tt), t)
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-8 * a)
    # it holds (constant output) only inside the play |x - y| <= width, and tracks outside
    x = a * np.sin(w * t)
    hold = np.diff(y) == 0.0
    assert np.any(hold) and np.any(~hold)
    assert np.all(np.abs(x[1:] - y[1:])[hold] <= width * (1 + 1e-12))


def test_backlash_tracking_error_hardware_deadzone_and_bad_input():
    # a hardware dead zone goes through respond (LSODA); given the ideal dead zone's law as
    # the "hardware", that route must give the closed form's error
    def law(v):
        return v - 1.0 if v > 1.0 else (v + 1.0 if v < -1.0 else 0.0)

    ideal = DeadZoneBacklash(1.0, gain=100.0, time_constant=1.0)
    soft = DeadZoneBacklash(1.0, gain=100.0, time_constant=1.0, deadzone=law)
    for w in (0.3, 2.0):
        assert soft.tracking_error(5.0, w) == pytest.approx(ideal.tracking_error(5.0, w), rel=1e-6)
    with pytest.raises(ValueError, match="ideal dead zone"):
        soft.sine_response(5.0, 1.0, np.linspace(0, 1, 11))
    with pytest.raises(ValueError, match="increasing"):
        ideal.sine_response(5.0, 1.0, np.array([0.0, 2.0, 1.0]))
    with pytest.raises(ValueError, match="omega"):
        ideal.sine_response(5.0, 0.0, np.linspace(0, 1, 11))


def test_diode_backlash_reduces_to_ideal():
    t = np.linspace(0, 0.1, 2001)
    x = 5 * np.sin(2 * np.pi * 20 * t)
    sharp = DiodeBacklash(1.0, resistance=1.0, diode=Diode().scaled(1e-4))
    y = sharp.respond(lambda tt: 5 * math.sin(2 * math.pi * 20 * tt), t)
    np.testing.assert_allclose(y, ideal_backlash(x, 1.0), atol=2e-2)
    with pytest.raises(ValueError, match="capacitance"):
        DiodeBacklash(1.0, capacitance=0.0)


def test_vga_calibration():
    pytest.importorskip("nlservo.data")
    from nlservo.data import quoted

    amp6 = VariableGainAmplifier("b", r=5e5)
    assert amp6.gain(0.0) == pytest.approx(quoted("i65.amp6_gain_max"))
    assert amp6.gain(1.0) == pytest.approx(quoted("i65.amp6_gain_min"), rel=1e-3)
    curve1 = VariableGainAmplifier("b")
    db = 20 * math.log10(curve1.gain(0.0))
    assert db == pytest.approx(quoted("i65.vga_b_range_db"), abs=0.03)


def test_vga_nonlinearity_limits():
    errs = [VariableGainAmplifier("b", r=r).calibration_error_db() for r in (5e5, 1e5, 1e4, 1e3)]
    assert np.all(np.diff(errs) < 0) and errs[-1] < 1e-4
    a = VariableGainAmplifier("a", rp=1e4)
    assert a.calibration_error_db() == pytest.approx(20 * math.log10(1 + 1e4 / 4e5), rel=1e-3)
    assert VariableGainAmplifier("a", rp=1e-3).calibration_error_db() < 1e-7
    with pytest.raises(ValueError, match="kind"):
        VariableGainAmplifier("c")
    with pytest.raises(ValueError, match="setting"):
        a.gain(0.0)


@pytest.mark.parametrize(
    "make",
    [
        lambda: RegenerativeComparator.positive_feedback(10.0, -5.0, K2W_LIKE),
        lambda: RegenerativeComparator.positive_feedback(10.0, 0.0, K2W_LIKE),
        lambda: RegenerativeComparator.positive_feedback(10.0, float("nan"), K2W_LIKE),
        lambda: RegenerativeComparator.schmitt(10.0, -5.0),
    ],
)
def test_comparator_factories_name_delta(make):
    with pytest.raises(ValueError, match=r"^delta must be a finite (number > 0|real number)"):
        make()


def test_comparator_factory_delta_against_given_clamp():
    with pytest.raises(ValueError, match=r"^delta must lie in \(0, clamp\)"):
        RegenerativeComparator.positive_feedback(10.0, 5.0, K2W_LIKE, clamp=3.0)
    with pytest.raises(ValueError, match="^clamp must be a finite number > 0"):
        RegenerativeComparator.positive_feedback(10.0, 5.0, K2W_LIKE, clamp=-3.0)


def test_switching_delay_slew_limit_and_ideal_limit():
    c = RegenerativeComparator.positive_feedback(10.0, 5.0, K2W_LIKE)
    slew_time = c.clamp / c.slew_rate
    fast = c.switching_delay(1e6)
    slow = c.switching_delay(10.0)
    # a steep input: about L/SR (plus the regeneration); a slow one takes longer, never less
    assert slew_time < fast < 1.2 * slew_time
    assert slow > fast
    # the ideal limit: a faster stage switches proportionally sooner
    quick = RegenerativeComparator(
        10.0, 5.0, 10.0, dc_gain=1e6, unity_gain=2 * math.pi * 1e9, slew_rate=1e10
    )
    assert quick.switching_delay(1e4) < 1e-3 * fast
    with pytest.raises(ValueError, match="^slope must be a finite number > 0"):
        c.switching_delay(-1.0)
    with pytest.raises(ValueError, match="unity_gain"):
        RegenerativeComparator(10.0, 5.0, 10.0, dc_gain=1e4).switching_delay(1.0)


def test_rhs_closure_is_rhs_bit_for_bit():
    # the integrators call RegenerativeComparator._rhs_function(): the same value as rhs
    from nlservo.hardware import OpAmp, RegenerativeComparator

    rng = np.random.default_rng(3)
    for comp in (
        RegenerativeComparator.positive_feedback(10.0, 5.0, OpAmp.from_table1("K2-W")),
        RegenerativeComparator.schmitt(10.0, 1.0),
        RegenerativeComparator(h=1.0, delta=0.5, clamp=1.0, dc_gain=100.0, unity_gain=1e6),
    ):
        fast = comp._rhs_function()
        for y, x in rng.uniform(-3.0, 3.0, size=(200, 2)) * comp.clamp:
            assert fast(y, x) == comp.rhs(y, x)
