"""LapackRadau: scipy's Radau with direct LAPACK calls gives scipy's solution bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from nlservo.hardware._radau import LapackRadau


def _van_der_pol(t, y, mu=1e3):
    return [y[1], mu * (1.0 - y[0] ** 2) * y[1] - y[0]]


@pytest.mark.parametrize("rtol", [1e-6, 1e-9])
def test_same_steps_and_values_as_scipy_radau(rtol):
    kw = dict(rtol=rtol, atol=1e-9, dense_output=True)
    ref = solve_ivp(_van_der_pol, (0.0, 1500.0), [2.0, 0.0], method="Radau", **kw)
    got = solve_ivp(_van_der_pol, (0.0, 1500.0), [2.0, 0.0], method=LapackRadau, **kw)
    assert ref.success and got.success and ref.t.size > 100
    np.testing.assert_array_equal(got.t, ref.t)
    np.testing.assert_array_equal(got.y, ref.y)
    assert (got.nfev, got.njev, got.nlu) == (ref.nfev, ref.njev, ref.nlu)
    tt = np.linspace(0.0, 1500.0, 777)
    np.testing.assert_array_equal(got.sol(tt), ref.sol(tt))


def test_events_and_a_comparator_unchanged():
    # the hardware's own use: a regenerative comparator driven by a sinusoid, with events
    from nlservo.hardware import OpAmp, RegenerativeComparator

    comp = RegenerativeComparator.positive_feedback(10.0, 5.0, OpAmp.from_table1("K2-W"))
    w = 2 * math.pi * 200.0

    def f(t, z):
        return [comp.rhs(z[0], 20.0 * math.sin(w * t))]

    def cross(t, z):
        return z[0]

    kw = dict(rtol=1e-9, atol=1e-8, events=cross, max_step=1e-4)
    with np.errstate(divide="ignore"):
        ref = solve_ivp(f, (0.0, 0.01), [-10.0], method="Radau", **kw)
        got = solve_ivp(f, (0.0, 0.01), [-10.0], method=LapackRadau, **kw)
    assert ref.t_events[0].size >= 3
    np.testing.assert_array_equal(got.t_events[0], ref.t_events[0])
    np.testing.assert_array_equal(got.y, ref.y)


def test_non_finite_values_are_refused_as_scipy_does():
    def bad(t, y):
        return [np.nan * y[0]]

    with pytest.raises(ValueError, match="infs or NaNs"):
        solve_ivp(bad, (0.0, 1.0), [1.0], method=LapackRadau)
    with pytest.raises(ValueError, match="infs or NaNs"):
        solve_ivp(bad, (0.0, 1.0), [1.0], method="Radau")
