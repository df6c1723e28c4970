"""integrate (solve_ivp's loop for the float solvers) against solve_ivp itself."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from nlservo.hardware._dop853 import SmallDOP853
from nlservo.hardware._drive import StepDense, integrate
from nlservo.hardware._radau import SmallRadau


def _osc(t, y):
    return [y[1], -y[0] - 0.3 * y[1] + math.sin(2.0 * t)]


def _stiff(t, y):
    return [-200.0 * (y[0] - math.cos(t)) + y[1], -y[1]]


@pytest.mark.parametrize(("method", "fun"), [(SmallDOP853, _osc), (SmallRadau, _stiff)])
def test_integrate_is_solve_ivp_with_dense_output_and_events(method, fun):
    def cross(t, y):
        return y[0] - 0.2

    def rising(t, y):
        return y[1]

    rising.direction = 1
    kw = dict(rtol=1e-9, atol=1e-12, dense_output=True, events=(cross, rising), list_fun=fun)
    a = integrate(fun, (0.0, 12.0), [1.0, 0.5], method, **kw)
    b = solve_ivp(fun, (0.0, 12.0), [1.0, 0.5], method=method, **kw)
    assert isinstance(a.sol, StepDense) and a.status == b.status == 0
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.y, b.y)
    assert a.nfev == b.nfev and a.njev == b.njev and a.nlu == b.nlu
    assert sum(te.size for te in b.t_events) > 2
    for ta, tb, ya, yb in zip(a.t_events, b.t_events, a.y_events, b.y_events, strict=True):
        np.testing.assert_array_equal(ta, tb)
        np.testing.assert_array_equal(ya, yb)
    # the batched dense output against OdeSolution, arrays, scalars and the time stamps
    tt = np.concatenate([np.linspace(0.0, 12.0, 2001), b.t[::7]])
    np.testing.assert_allclose(a.sol(tt), b.sol(tt), rtol=1e-13, atol=1e-14)
    for t in (0.0, float(b.t[5]), 3.3, 12.0):
        np.testing.assert_allclose(a.sol(t), b.sol(t), rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("method", [SmallDOP853, SmallRadau])
def test_integrate_terminal_event_and_t_eval_are_solve_ivps(method):
    def hit(t, y):
        return y[0] + 0.5

    hit.terminal = True
    hit.direction = -1
    kw = dict(rtol=1e-10, atol=1e-12, list_fun=_osc)
    a = integrate(_osc, (0.0, 20.0), [1.0, 0.0], method, events=hit, dense_output=True, **kw)
    b = solve_ivp(_osc, (0.0, 20.0), [1.0, 0.0], method=method, events=hit, dense_output=True, **kw)
    assert a.status == b.status == 1 and a.message == b.message
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.y, b.y)
    np.testing.assert_array_equal(a.t_events[0], b.t_events[0])
    te = float(b.t_events[0][0])
    np.testing.assert_allclose(a.sol(np.linspace(0, te, 301)), b.sol(np.linspace(0, te, 301)),
                               rtol=1e-13, atol=1e-14)  # fmt: skip
    t_eval = np.linspace(0.0, 6.0, 301)
    a = integrate(_osc, (0.0, 6.0), [1.0, 0.0], method, t_eval=t_eval, **kw)
    b = solve_ivp(_osc, (0.0, 6.0), [1.0, 0.0], method=method, t_eval=t_eval, **kw)
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.y, b.y)


def test_integrate_args_and_bad_input():
    def f(t, y, k):
        return [-k * y[0]]

    a = integrate(f, (0.0, 1.0), [1.0], SmallRadau, args=(3.0,), rtol=1e-10, atol=1e-12)
    assert abs(a.y[0, -1] - math.exp(-3.0)) < 1e-8
    # another method is solve_ivp's own run
    ref = solve_ivp(f, (0.0, 1.0), [1.0], method="Radau", args=(3.0,), rtol=1e-10, atol=1e-12)
    other = integrate(f, (0.0, 1.0), [1.0], "Radau", args=(3.0,), rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(other.t, ref.t)
    np.testing.assert_array_equal(other.y, ref.y)
    with pytest.raises(ValueError, match="forward"):
        integrate(f, (1.0, 0.0), [1.0], SmallRadau, args=(1.0,))
    with pytest.raises(ValueError, match="t_eval and dense_output"):
        integrate(f, (0.0, 1.0), [1.0], SmallRadau, t_eval=[0.5], dense_output=True)
    with pytest.raises(ValueError, match="kind"):
        StepDense([0.0, 1.0], "rk45", [0.0], [1.0], [[0.0]], [[[0.0] * 3]])


def test_dop853_dense_stages_are_computed_when_read_and_equal_solve_ivps():
    # the DOP853 interpolants wait until a call reads their step; then they are scipy's F
    kw = dict(rtol=1e-10, atol=1e-12, dense_output=True, list_fun=_osc)
    a = integrate(_osc, (0.0, 20.0), [1.0, 0.0], SmallDOP853, **kw)
    b = solve_ivp(_osc, (0.0, 20.0), [1.0, 0.0], method=SmallDOP853, **kw)
    assert a.nfev == b.nfev  # counted as solve_ivp does, computed or not
    steps = a.sol.n_segments
    assert steps == len(b.sol.interpolants) > 50 and len(a.sol._pending) == steps
    tt = np.linspace(10.0, 20.0, 501)  # the second half only
    np.testing.assert_allclose(a.sol(tt), b.sol(tt), rtol=1e-13, atol=1e-14)
    read = set(np.unique(a.sol._segments(tt)).tolist())
    assert set(a.sol._pending) == set(range(steps)) - read and 0 in a.sol._pending
    for k in sorted(read):
        np.testing.assert_array_equal(a.sol.coef[k], b.sol.interpolants[k].F)
    # a scalar query fills its own step; the rest on a full array call
    k0 = int(np.searchsorted(b.t, 3.3)) - 1
    np.testing.assert_allclose(a.sol(3.3), b.sol(3.3), rtol=1e-13, atol=1e-14)
    assert k0 not in a.sol._pending
    np.testing.assert_allclose(a.sol(b.t), b.sol(b.t), rtol=1e-13, atol=1e-14)
    assert not a.sol._pending
    for k in range(steps):
        np.testing.assert_array_equal(a.sol.coef[k], b.sol.interpolants[k].F)
    with pytest.raises(ValueError, match="pending"):
        StepDense([0.0, 1.0], "radau", [0.0], [1.0], [[0.0]], [[[0.0] * 3]], pending={0: None})
