"""Pell's construction on Hopkins' servo: convergence orders, the graphical step response."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nlservo import HysteresisLimiter, Linear, Saturation, pell_trajectory, simulate
from nlservo.hopkins import (
    ServoAcceleration,
    hopkins_plant,
    pell_convergence,
    pell_response,
    servo_acceleration,
)

CENTERS = ("start", "midpoint", "chord")


@settings(max_examples=60, deadline=None)
@given(
    e0=st.floats(-2, 2),
    v0=st.floats(-2, 2),
    drive=st.floats(-1, 1),
    step=st.floats(0.01, 1.0),
    center=st.sampled_from(CENTERS),
)
def test_undamped_oscillator_with_constant_force_is_exact(e0, v0, drive, step, center):
    # e'' = -e - drive: Pell's centre is fixed at (-drive, 0); the arcs are the exact circles,
    # traversed at unit angular rate, for any step and any centre rule.
    acc = ServoAcceleration(0.0, 1.0, drive)
    tr = pell_trajectory(acc, e0, v0, step, t_end=3.0, center=center)
    t = tr.t
    exact = -drive + (e0 + drive) * np.cos(t) + v0 * np.sin(t)
    np.testing.assert_allclose(tr.e, exact, atol=1e-12)
    np.testing.assert_allclose(tr.centers, -drive, atol=1e-12)


@pytest.mark.parametrize("saturated", [None, 0.5])
@pytest.mark.parametrize(("center", "order"), [("start", 1), ("midpoint", 2), ("chord", 2)])
def test_convergence_order(saturated, center, order):
    acc = servo_acceleration(0.8, saturated=saturated)
    cv = pell_convergence(acc, 1.0, 0.0, 4.0, [0.1, 0.05, 0.025, 0.0125], center=center)
    assert abs(cv.order - order) < 0.2
    assert np.all(np.diff(cv.error) < 0)


def test_exact_reference_flow_matches_closed_form():
    acc = servo_acceleration(0.8)
    t = np.linspace(0, 5, 11)
    x = acc.flow().states([1.0, 0.0], t)
    exact = np.exp(-0.8 * t) * (np.cos(0.6 * t) + (0.8 / 0.6) * np.sin(0.6 * t))
    np.testing.assert_allclose(x[:, 0], exact, atol=1e-13)


def test_stop_on_level_lands_exactly():
    acc = servo_acceleration(0.8, saturated=0.5)
    tr = pell_trajectory(acc, 1.0, 0.0, 0.4, stop_e=0.5)
    assert tr.e[-1] == 0.5
    assert np.all(tr.e[:-1] > 0.5)
    assert tr.t[-1] - tr.t[-2] <= 0.4 + 1e-15
    # against the exact desaturation instant (a construction error of order step^2)
    exact_t = simulate(hopkins_plant(0.8), Saturation(0.5), r=1.0, t_end=5).events[0].time
    assert abs(tr.t[-1] - exact_t) < 0.1


@pytest.mark.parametrize(
    "element", [Saturation(0.5), HysteresisLimiter(0.5, 0.14), Linear(1.0)], ids=repr
)
def test_pell_response_converges_to_the_exact_response(element):
    exact = simulate(hopkins_plant(0.8), element, r=1.0, t_end=8.0)
    T = np.linspace(0, 8, 33)
    errs = []
    for h in (0.04, 0.02):
        tr = pell_response(0.8, element, 1.0, h, 8.0, center="midpoint")
        errs.append(np.max(np.abs(tr.at(T)[0] - exact.e_at(T))))
    assert errs[1] < errs[0] / 3  # second order
    assert errs[1] < 1e-3


def test_pell_response_lands_on_the_switching_points():
    tr = pell_response(0.8, HysteresisLimiter(0.5, 0.14), 1.0, 0.4, 6.0)
    assert 0.14 in tr.e.tolist()
    k = tr.e.tolist().index(0.14)
    # after the dropout the steps restart at 0.4 from the switching instant
    assert abs(tr.t[k + 1] - tr.t[k] - 0.4) < 1e-12


def test_errors_name_the_parameter():
    acc = servo_acceleration(0.8)
    with pytest.raises(ValueError, match="step must be"):
        pell_trajectory(acc, 1, 0, 0.0, t_end=1)
    with pytest.raises(ValueError, match="stop condition"):
        pell_trajectory(acc, 1, 0, 0.1)
    with pytest.raises(ValueError, match="center must be one of"):
        pell_trajectory(acc, 1, 0, 0.1, t_end=1, center="end")
    with pytest.raises(ValueError, match="max_steps"):
        pell_trajectory(servo_acceleration(3.0), 1, 0, 0.05, stop_at_turn=True, max_steps=50)
    with pytest.raises(ValueError, match="zeta must be"):
        servo_acceleration(-0.1)
    with pytest.raises(ValueError, match="steps must"):
        pell_convergence(acc, 1, 0, 1, [0.1])
    with pytest.raises(ValueError, match="ServoAcceleration"):
        pell_convergence(lambda e, v: -e, 1, 0, 1, [0.1, 0.05])
    with pytest.raises(ValueError, match="element must be"):
        pell_response(0.8, "saturation", 1.0, 0.4, 1.0)
