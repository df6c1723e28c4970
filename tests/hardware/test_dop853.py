"""SmallDOP853 (scipy's DOP853 in Python floats) against scipy's DOP853, and the circuit loops'
straight-line right-hand side against the array one."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from nlservo.hardware import (
    ComparatorElement,
    DiodeLimiter,
    LatchedCurve,
    RegenerativeComparator,
    StaticCurve,
    simulate_circuit,
)
from nlservo.hardware._dop853 import SmallDOP853, _source
from nlservo.hardware._loop import _inline_element, _list_rhs


def _forced(t, y):
    return [y[1], -y[0] - 0.1 * y[1] + math.sin(3.0 * t)]


@pytest.mark.parametrize("rtol", [1e-6, 1e-10])
def test_same_steps_as_scipy_dop853(rtol):
    kw = dict(rtol=rtol, atol=1e-12, dense_output=True)
    ref = solve_ivp(_forced, (0.0, 100.0), [1.0, 0.0], method="DOP853", **kw)
    got = solve_ivp(_forced, (0.0, 100.0), [1.0, 0.0], method=SmallDOP853, **kw)
    assert ref.t.size > 100 and got.t.size == ref.t.size and got.nfev == ref.nfev
    # the error estimates cancel (small differences of stages): rounding shows at ~1e-10
    np.testing.assert_allclose(got.t[:20], ref.t[:20], rtol=1e-8, atol=0)
    tt = np.linspace(0.0, 100.0, 777)
    np.testing.assert_allclose(got.sol(tt), ref.sol(tt), rtol=0, atol=1e-2 * rtol)


def test_list_fun_gives_the_array_route_and_closed_form():
    def osc(t, y):
        return [y[1], -4.0 * y[0]]

    kw = dict(rtol=1e-10, atol=1e-12, dense_output=True)
    a = solve_ivp(osc, (0.0, 10.0), [1.0, 0.0], method=SmallDOP853, **kw)
    b = solve_ivp(osc, (0.0, 10.0), [1.0, 0.0], method=SmallDOP853, list_fun=osc, **kw)
    np.testing.assert_array_equal(a.y, b.y)
    tt = np.linspace(0.0, 10.0, 301)
    np.testing.assert_allclose(b.sol(tt)[0], np.cos(2.0 * tt), rtol=0, atol=1e-8)


def test_one_and_four_states_and_events():
    # a scalar decay (with a terminal event) and a 4-state chain, each against scipy
    def decay(t, y):
        return [-2.0 * y[0] + math.cos(t)]

    def half(t, y):
        return y[0] - 0.25

    half.terminal = True
    kw = dict(rtol=1e-10, atol=1e-12, events=half)
    ref = solve_ivp(decay, (0.0, 5.0), [1.0], method="DOP853", **kw)
    got = solve_ivp(decay, (0.0, 5.0), [1.0], method=SmallDOP853, **kw)
    assert ref.status == 1 and got.status == 1
    np.testing.assert_allclose(got.t_events[0], ref.t_events[0], rtol=1e-12)
    A = np.diag([-1.0, -2.0, -3.0, -4.0]) + np.diag([1.0, 1.0, 1.0], 1)

    def chain(t, y):
        return A @ y

    y0 = np.array([1.0, 0.5, -0.5, 2.0])
    ref = solve_ivp(chain, (0.0, 3.0), y0, method="DOP853", rtol=1e-10, atol=1e-12)
    got = solve_ivp(chain, (0.0, 3.0), y0, method=SmallDOP853, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(got.y[:, -1], ref.y[:, -1], rtol=1e-12, atol=1e-14)


def test_generated_source_uses_scipys_coefficients():
    from scipy.integrate._ivp import dop853_coefficients as dc

    src = _source(1)
    for c in dc.C[1 : dc.N_STAGES]:
        assert repr(float(c)) in src
    assert src.count("fun(") == (dc.N_STAGES - 1) + 1 + 3  # 11 stages, f_new, 3 extra stages


@pytest.mark.parametrize("which", ["static", "latched", "comparator"])
def test_list_rhs_equals_the_array_rhs(which):
    soft = StaticCurve(DiodeLimiter(25.0), x_range=1.5, scale_in=50.0, scale_out=50.0)
    plant = control.ss(control.tf([-1.0, 1.0], [1.0, 2.0, 1.0]))
    A, B, C = (np.asarray(m, dtype=float) for m in (plant.A, plant.B, plant.C))
    b, c = B[:, 0], C.reshape(-1)
    el = {
        "static": soft,
        "latched": LatchedCurve(soft, 0.5, 0.2),
        "comparator": ComparatorElement(RegenerativeComparator.schmitt(10.0, 1.0), 10.0, 1e-3),
    }[which]
    r = 0.7
    make = _list_rhs(A, b, c, r, el)
    rng = np.random.default_rng(5)
    for mode in (-1, 0, 1) if which == "latched" else (0,):
        fast = make(mode)
        for s in rng.uniform(-2.0, 2.0, size=(50, 2 + el.n_states)):
            x, zz = s[:2], s[2:]
            e = r - float(c @ x)
            ref = list(A @ x + b * el.output(e, zz, mode)) + list(el.deriv(e, zz, mode))
            np.testing.assert_allclose(fast(0.0, s.tolist()), ref, rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("which", ["static", "latched", "comparator", "comparator_no_slew"])
def test_inlined_element_rhs_is_the_calling_rhs_bit_for_bit(which):
    # the element's output and derivative written into the rhs: the calls' values exactly
    soft = StaticCurve(DiodeLimiter(25.0), x_range=1.5, scale_in=50.0, scale_out=50.0)
    plant = control.ss(control.tf([-1.0, 1.0], [1.0, 2.0, 1.0]))
    A, B, C = (np.asarray(m, dtype=float) for m in (plant.A, plant.B, plant.C))
    b, c = B[:, 0], C.reshape(-1)
    no_slew = RegenerativeComparator(10.0, 1.0, 2.0, 50.0, unity_gain=1e8)
    el = {
        "static": soft,
        "latched": LatchedCurve(soft, 0.5, 0.2),
        "comparator": ComparatorElement(RegenerativeComparator.schmitt(10.0, 1.0), 10.0, 1e-3),
        "comparator_no_slew": ComparatorElement(no_slew, 10.0, 1e-3),
    }[which]
    assert _inline_element(el, 2, {}) is not None  # the inlined route is the one tested
    fast, slow = _list_rhs(A, b, c, 0.7, el), _list_rhs(A, b, c, 0.7, el, inline=False)
    rng = np.random.default_rng(8)
    pts = rng.uniform(-3.0, 3.0, size=(400, 2 + el.n_states))
    pts[:40, 2:] *= 10.0  # the comparator's clamp and reshaping limits
    for mode in (-1, 0, 1) if which == "latched" else (0,):
        f, g = fast(mode), slow(mode)
        for s in pts.tolist():
            assert f(0.0, s) == g(0.0, s)


def test_circuit_loop_agrees_with_scipys_dop853(monkeypatch):
    from nlservo.hardware import _loop

    soft = StaticCurve(DiodeLimiter(25.0), x_range=1.5, scale_in=50.0, scale_out=50.0)
    G = control.tf([1.0], [1.0, 1.6, 0.0])
    got = simulate_circuit(G, LatchedCurve(soft, 0.5, 0.2), r=1.0, t_end=30.0)
    monkeypatch.setitem(_loop._SMALL, "DOP853", "DOP853")  # scipy's own class
    ref = simulate_circuit(G, LatchedCurve(soft, 0.5, 0.2), r=1.0, t_end=30.0)
    assert len(got.pieces) == len(ref.pieces) >= 2
    t = np.linspace(0.0, 30.0, 3001)
    np.testing.assert_allclose(got.states_at(t), ref.states_at(t), rtol=0, atol=1e-9)
    mg, mr = got.metrics(), ref.metrics()
    for k in ("delay_time", "rise_time", "settling_time", "overshoot"):
        assert abs(getattr(mg, k) - getattr(mr, k)) < 1e-9


def test_non_finite_plant_is_refused():
    soft = StaticCurve(DiodeLimiter(25.0), x_range=1.5, scale_in=50.0, scale_out=50.0)
    with pytest.raises(ValueError, match="finite"):
        _list_rhs(np.array([[np.inf]]), np.array([1.0]), np.array([1.0]), 1.0, soft)
