"""Pell's graphical construction: exact cases, convergence orders, independent ODE checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from nlservo import (
    mean_velocity_times,
    pell_center,
    pell_step,
    pell_trajectory,
)
from nlservo.hopkins import servo_acceleration


@settings(max_examples=50, deadline=None)
@given(e=st.floats(-2, 2), v=st.floats(-2, 2), zeta=st.floats(0.0, 2.0), sat=st.booleans())
def test_centre_lies_on_the_normal(e, v, zeta, sat):
    # (P - C) is perpendicular to the trajectory's tangent (e', e'') at P
    acc = servo_acceleration(zeta, saturated=0.5 if sat else None)
    xc = pell_center(acc, e, v)
    tangent = np.array([v, acc(e, v)])
    radius = np.array([e - xc, v])
    assert abs(radius @ tangent) <= 1e-12 * (1 + np.linalg.norm(tangent) ** 2)


def test_quarter_turn_and_backward_step():
    e1, v1, _ = pell_step(lambda e, v: -e, 1.0, 0.0, math.pi / 2)
    assert abs(e1) < 1e-15 and abs(v1 + 1.0) < 1e-15
    e2, v2, _ = pell_step(lambda e, v: -e, e1, v1, -math.pi / 2)  # back again
    assert abs(e2 - 1.0) < 1e-15 and abs(v2) < 1e-15


def test_against_solve_ivp():
    # independent check: a fine Pell construction against an adaptive ODE solver
    zeta = 0.5
    acc = servo_acceleration(zeta)
    tr = pell_trajectory(acc, 1.0, 0.0, 0.005, t_end=6.0, center="midpoint")
    sol = solve_ivp(
        lambda t, y: [y[1], -2 * zeta * y[1] - y[0]],
        (0, 6.0),
        [1.0, 0.0],
        t_eval=tr.t,
        rtol=1e-11,
        atol=1e-12,
    )
    np.testing.assert_allclose(tr.e, sol.y[0], atol=5e-5)
    np.testing.assert_allclose(tr.edot, sol.y[1], atol=5e-5)


def test_stop_at_turn_finds_the_first_overshoot():
    acc = servo_acceleration(0.5)
    tr = pell_trajectory(acc, 1.0, 0.0, 0.05, stop_at_turn=True)
    t_os = math.pi / math.sqrt(1 - 0.25)
    assert tr.edot[-1] == 0.0
    assert abs(tr.t[-1] - t_os) < 1e-3
    assert abs(tr.e[-1] + math.exp(-0.5 * t_os)) < 1e-3


def test_backward_then_forward_returns():
    acc = servo_acceleration(0.8)
    back = pell_trajectory(acc, -0.05, 0.0, 0.01, t_end=3.0, backward=True)
    assert np.all(np.diff(back.t) < 0)
    fwd = pell_trajectory(acc, back.e[-1], back.edot[-1], 0.01, t_end=3.0)
    assert abs(fwd.e[-1] + 0.05) < 1e-5 and abs(fwd.edot[-1]) < 1e-5


def test_mean_velocity_rule_is_exact_for_constant_acceleration():
    # e'' = -0.5 (zeta = 0, saturated): de = e'_mean dt holds exactly
    t = np.linspace(0, 3, 13)
    e = 1 - 0.25 * t**2
    v = -0.5 * t
    np.testing.assert_allclose(mean_velocity_times(e, v), t, atol=1e-12)


def test_mean_velocity_rule_fails_loudly_at_a_turning_point():
    with pytest.raises(ValueError, match="zero mean velocity"):
        mean_velocity_times([0.0, 0.1, 0.0], [1.0, 0.0, -0.0 + 0.0])
    with pytest.raises(ValueError, match="same length"):
        mean_velocity_times([0.0, 1.0], [1.0])


def test_at_reads_the_drawn_arcs():
    tr = pell_trajectory(servo_acceleration(0.8), 1.0, 0.0, 0.4, t_end=2.0)
    e, v = tr.at(tr.t)
    np.testing.assert_allclose(e, tr.e, atol=1e-14)
    np.testing.assert_allclose(v, tr.edot, atol=1e-14)
    with pytest.raises(ValueError, match="constructed range"):
        tr.at(2.5)
