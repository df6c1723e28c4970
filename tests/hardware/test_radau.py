"""SmallRadau (scipy's Radau algorithm in Python floats) agrees with scipy's Radau to
rounding, step for step."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp


def _van_der_pol(t, y, mu=1e3):
    return [y[1], mu * (1.0 - y[0] ** 2) * y[1] - y[0]]


# -- SmallRadau: scipy's algorithm in Python floats --------------------------------------------

from nlservo.hardware._radau import SmallRadau  # noqa: E402


@pytest.mark.parametrize("rtol", [1e-6, 1e-9])
def test_small_radau_takes_scipys_steps(rtol):
    # the same algorithm: the same number of steps, evaluations, Jacobians and LU
    # factorisations on a stiff problem, the first steps equal to rounding, and solutions
    # that agree far inside the tolerance
    kw = dict(rtol=rtol, atol=1e-9, dense_output=True)
    ref = solve_ivp(_van_der_pol, (0.0, 1500.0), [2.0, 0.0], method="Radau", **kw)
    got = solve_ivp(_van_der_pol, (0.0, 1500.0), [2.0, 0.0], method=SmallRadau, **kw)
    assert ref.success and got.success and ref.t.size > 100
    assert got.t.size == ref.t.size
    assert (got.njev, got.nlu) == (ref.njev, ref.nlu)
    assert abs(got.nfev - ref.nfev) <= 1e-3 * ref.nfev
    np.testing.assert_allclose(got.t[:15], ref.t[:15], rtol=1e-13, atol=0)
    np.testing.assert_allclose(got.y[:, -1], ref.y[:, -1], rtol=0, atol=1e-10)
    tt = np.linspace(0.0, 1500.0, 777)
    np.testing.assert_allclose(got.sol(tt), ref.sol(tt), rtol=0, atol=1e3 * rtol)


def test_small_radau_list_fun_gives_the_array_route():
    # list_fun only saves the array conversions: the same solution bit for bit
    def f_list(t, y):
        return _van_der_pol(t, y, mu=50.0)

    kw = dict(rtol=1e-8, atol=1e-10)
    a = solve_ivp(f_list, (0.0, 100.0), [2.0, 0.0], method=SmallRadau, **kw)
    b = solve_ivp(f_list, (0.0, 100.0), [2.0, 0.0], method=SmallRadau, list_fun=f_list, **kw)
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.y, b.y)


class _ListRadau(SmallRadau):
    _scalar_path = False  # one state through the general (list) code


def _comparator_problem():
    """The stiff regenerative comparator (K2-W, positive feedback 10/5) driven by a 200 Hz
    sinusoid: its right-hand side (as a list) and the zero-crossing event of its output."""
    from nlservo.hardware import OpAmp, RegenerativeComparator

    comp = RegenerativeComparator.positive_feedback(10.0, 5.0, OpAmp.from_table1("K2-W"))
    w = 2 * math.pi * 200.0

    def f(t, z):
        return [comp.rhs(z[0], 20.0 * math.sin(w * t))]

    def cross(t, z):
        return z[0]

    return f, cross


def test_small_radau_scalar_path_equals_the_general_code():
    f, cross = _comparator_problem()
    kw = dict(rtol=1e-9, atol=1e-8, events=cross, max_step=1e-4, list_fun=f)
    with np.errstate(divide="ignore"):
        a = solve_ivp(f, (0.0, 0.01), [-10.0], method=SmallRadau, **kw)
        b = solve_ivp(f, (0.0, 0.01), [-10.0], method=_ListRadau, **kw)
    assert a.t_events[0].size >= 3
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.y, b.y)
    np.testing.assert_array_equal(a.t_events[0], b.t_events[0])
    # the scalar step (SmallRadau._step_impl1) takes the list code's steps, rejections,
    # Jacobians and factorisations
    assert (a.nfev, a.njev, a.nlu) == (b.nfev, b.njev, b.nlu)


def test_small_radau_comparator_events_agree_with_scipy():
    f, cross = _comparator_problem()
    kw = dict(rtol=1e-9, atol=1e-8, events=cross, max_step=1e-4)
    with np.errstate(divide="ignore"):
        ref = solve_ivp(f, (0.0, 0.01), [-10.0], method="Radau", **kw)
        got = solve_ivp(f, (0.0, 0.01), [-10.0], method=SmallRadau, **kw)
    assert ref.t_events[0].size >= 3 and got.t_events[0].size == ref.t_events[0].size
    # switching instants to 1e-12 s (the switching takes ~1e-5 s)
    np.testing.assert_allclose(got.t_events[0], ref.t_events[0], rtol=0, atol=1e-12)
    # the flat clamp makes the step control sensitive to rounding: the counts agree to 5 %
    assert abs(got.t.size - ref.t.size) <= 0.05 * ref.t.size


def test_small_radau_three_states_agree_with_scipy():
    # a stiff 3-state linear system with a known solution, through the list code
    lam = np.array([-1.0, -30.0, -1e3])
    Q = np.array([[1.0, 2.0, 0.5], [0.0, 1.0, -1.0], [1.0, 0.0, 1.0]])
    A = Q @ np.diag(lam) @ np.linalg.inv(Q)

    def f(t, y):
        return A @ y

    y0 = np.array([1.0, -2.0, 3.0])
    kw = dict(rtol=1e-9, atol=1e-12)
    ref = solve_ivp(f, (0.0, 5.0), y0, method="Radau", **kw)
    assert 20 < ref.t.size < 2000
    got = solve_ivp(f, (0.0, 5.0), y0, method=SmallRadau, **kw)
    exact = Q @ (np.exp(lam * 5.0) * np.linalg.solve(Q, y0))
    assert got.t.size == ref.t.size and (got.njev, got.nlu) == (ref.njev, ref.nlu)
    np.testing.assert_allclose(got.y[:, -1], ref.y[:, -1], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(got.y[:, -1], exact, rtol=1e-7, atol=1e-11)


def test_small_radau_refuses_non_finite_values_and_sparse_jacobians():
    def bad(t, y):
        return [np.nan * y[0]]

    with pytest.raises(ValueError, match="infs or NaNs"):
        solve_ivp(bad, (0.0, 1.0), [1.0], method=SmallRadau)
    from scipy.sparse import csc_matrix

    with pytest.raises(ValueError, match="dense Jacobian"):
        solve_ivp(
            lambda t, y: -y,
            (0.0, 1.0),
            [1.0, 2.0],
            method=SmallRadau,
            jac_sparsity=csc_matrix(np.eye(2)),
        )


class _NoGeneratedRadau(SmallRadau):
    _generated_path = False  # 2+ states through the list code


@pytest.mark.parametrize("plant_den", [[1.0, 1.0], [1.0, 2.0, 1.0]])
def test_small_radau_generated_code_equals_the_list_code(plant_den):
    # the collocation system written out for the size: the list code's operations exactly
    import control

    from nlservo.hardware import ComparatorElement, RegenerativeComparator, _loop, simulate_circuit

    comp = RegenerativeComparator.schmitt(10.0, 1.0)
    plant = control.tf([1.0], plant_den)
    out = []
    for cls in (SmallRadau, _NoGeneratedRadau):
        saved = _loop._SMALL["Radau"]
        _loop._SMALL["Radau"] = cls
        try:
            resp = simulate_circuit(
                plant, ComparatorElement(comp, 10.0, 1e-3), r=0.0, t_end=4.0, method="Radau",
                rtol=1e-7, atol=1e-9, x0=[0.5] + [0.0] * (len(plant_den) - 2),
            )  # fmt: skip
        finally:
            _loop._SMALL["Radau"] = saved
        out.append(resp)
    a, b = out
    assert sum(p[4].size for p in a.pieces) > 100
    for pa, pb in zip(a.pieces, b.pieces, strict=True):
        np.testing.assert_array_equal(pa[4], pb[4])
    t = np.linspace(0.0, 4.0, 801)
    np.testing.assert_array_equal(a.states_at(t), b.states_at(t))


def test_small_radau_generated_source_is_the_size_asked():
    from nlservo.hardware._radau import _collocation_function, _collocation_source

    src = _collocation_source(3)
    assert "x_2 = (x_2) / ar_2_2" in src and "x_3" not in src
    assert _collocation_function(3) is _collocation_function(3)  # compiled once


class _ScipyNumJacRadau(SmallRadau):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._float_num_jac = False  # scipy's num_jac on arrays


@pytest.mark.parametrize("y0", [[2.0, 0.0], [-1.0, 3.0]])
def test_small_radau_float_num_jac_is_scipys_num_jac(y0):
    # the finite-difference Jacobian in floats: scipy's num_jac bit for bit, hence the same
    # solution as with scipy's own num_jac
    kw = dict(rtol=1e-8, atol=1e-9)
    a = solve_ivp(_van_der_pol, (0.0, 1500.0), y0, method=SmallRadau, **kw)
    b = solve_ivp(_van_der_pol, (0.0, 1500.0), y0, method=_ScipyNumJacRadau, **kw)
    assert a.njev == b.njev > 10
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.y, b.y)


def test_small_radau_num_jac_matches_scipy_on_a_refined_column():
    # a column whose first difference is lost in rounding (f flat in y1 near y1 = 1e8) goes
    # through num_jac's refinement; J and the step factors equal scipy's
    from scipy.integrate._ivp.common import num_jac

    def f(t, y):
        return [y[0] * y[1] * 1e-30 + 1.0, 1e8 + 1e-9 * y[1] - y[0]]

    solver = SmallRadau(f, 0.0, np.array([1.0, 1e8]), 1.0, rtol=1e-6, atol=1e-9)
    y = [1.0, 1e8]
    fy = f(0.0, y)
    got = solver._num_jac(0.0, y, fy)
    ref, factor = num_jac(
        lambda t, Y: np.array([f(t, Y[:, k]) for k in range(Y.shape[1])]).T,
        0.0, np.array(y), np.array(fy), solver.atol, solver.jac_factor,
    )  # fmt: skip
    np.testing.assert_array_equal(np.array(got), ref)
    np.testing.assert_array_equal(np.array(solver._jac_factor_l), factor)


@pytest.mark.parametrize("n", [2, 3, 4, 6])
def test_small_radau_generated_factor_is_lu_factor(n):
    # MU / h - J and its LU written out for the size: _lu_factor's factors and pivots bit for
    # bit (pivoting exercised: J dominated off the diagonal), and scipy's lu_factor to rounding
    from scipy.linalg import lu_factor

    from nlservo.hardware._radau import (
        _MU_COMPLEX,
        _MU_REAL,
        _factor_function,
        _factor_source,
        _lu_factor,
    )

    assert f"J_{n - 1}_{n - 1}" in _factor_source(n) and f"J_{n}_" not in _factor_source(n)
    rng = np.random.default_rng(n)
    swaps = 0
    for h in (1e-4, 0.3, 7.0):
        J = (rng.standard_normal((n, n)) * 10.0 ** rng.uniform(-2, 4, (n, n))).tolist()
        J[0][0] = 0.0  # an exact zero in the matrix
        mr, mc = _MU_REAL / h, _MU_COMPLEX / h
        got_r, got_c = _factor_function(n)(J, mr, mc)
        ref_r = _lu_factor(
            [[(mr if i == j else 0.0) - J[i][j] for j in range(n)] for i in range(n)]
        )
        ref_c = _lu_factor([[(mc if i == j else 0j) - J[i][j] for j in range(n)] for i in range(n)])
        for got, ref, mu in ((got_r, ref_r, mr), (got_c, ref_c, mc)):
            assert got[1] == ref[1] and got[0] == ref[0]
            swaps += got[1] != list(range(n))
            lu, piv = lu_factor(mu * np.eye(n) - np.array(J))
            np.testing.assert_allclose(np.array(got[0]), lu, rtol=1e-12, atol=1e-12 * abs(lu).max())
    assert swaps > 0
    singular = [[1.0 if (i, j) == (0, 0) else 0.0 for j in range(n)] for i in range(n)]
    with pytest.warns(Warning, match="Diagonal number 1 is exactly zero"):
        got_r, _ = _factor_function(n)(singular, 1.0, 1.0 + 0j)  # first column zero
    with pytest.warns(Warning, match="Diagonal number 1 is exactly zero"):
        assert got_r == _lu_factor(
            [[float(i == j) - singular[i][j] for j in range(n)] for i in range(n)]
        )
    with pytest.raises(ValueError, match="infs or NaNs"):
        _factor_function(n)([[math.nan] * n for _ in range(n)], 1.0, 1.0 + 0j)


@pytest.mark.parametrize("n", [2, 3, 5])
def test_small_radau_generated_step_parts_are_the_list_code(n):
    # the Newton start and the error estimate written out for the size: the list code's
    # values bit for bit (the full runs are compared in the test of the generated code above)
    from nlservo.hardware._radau import _C, _E, _P, _factor_function, _lu_solve, _step_parts

    extrapolate, estimate, polynomial = _step_parts(n)
    rng = np.random.default_rng(10 + n)
    Q = rng.standard_normal((n, 3)).tolist()
    yo, y, f = (rng.standard_normal(n).tolist() for _ in range(3))
    Z = rng.standard_normal((3, n)).tolist()
    t, h, t0, h0 = 1.25, 0.01, 1.2, 0.05
    ref = []
    for c in _C:
        x = (t + h * c - t0) / h0
        x2 = x * x
        ref.append([Q[j][0] * x + Q[j][1] * x2 + Q[j][2] * (x2 * x) + yo[j] - y[j]
                    for j in range(n)])  # fmt: skip
    assert extrapolate(Q, yo, y, t, h, t0, h0) == ref
    P = _P
    assert polynomial(Z) == [
        [Z[0][j] * P[0][k] + Z[1][j] * P[1][k] + Z[2][j] * P[2][k] for k in range(3)]
        for j in range(n)
    ]
    J = (rng.standard_normal((n, n)) * 50.0).tolist()
    lu_r, _ = _factor_function(n)(J, 3.6 / h, (2.6 + 3.0j) / h)
    atol, rtol = [1e-9] * n, 1e-7
    y_new, ZE, err, scale, norm = estimate(lu_r, y, f, Z, h, atol, rtol)
    assert y_new == [y[j] + Z[2][j] for j in range(n)]
    assert ZE == [(Z[0][j] * _E[0] + Z[1][j] * _E[1] + Z[2][j] * _E[2]) / h for j in range(n)]
    assert err == _lu_solve(lu_r, [f[j] + ZE[j] for j in range(n)])
    assert scale == [atol[j] + max(abs(y[j]), abs(y_new[j])) * rtol for j in range(n)]
    ss = 0.0
    for a, s in zip(err, scale, strict=True):
        ss += (a / s) * (a / s)
    assert norm == math.sqrt(ss) / math.sqrt(n)
    # and the LU solve against numpy's
    A = np.array([[(3.6 / h if i == j else 0.0) - J[i][j] for j in range(n)] for i in range(n)])
    np.testing.assert_allclose(A @ np.array(err), np.array(f) + np.array(ZE), rtol=1e-9)
    with pytest.raises(ValueError, match="infs or NaNs"):
        estimate(lu_r, y, [math.inf] * n, Z, h, atol, rtol)
