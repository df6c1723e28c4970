"""Tests of the quasi-optimisation tools (Hopkins III and IV) against hand derivations and
independent integrations."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.optimize
from hypothesis import given, settings
from hypothesis import strategies as st
from plants import hopkins

from nlservo import (
    ChainedResponse,
    Saturation,
    approximate_deceleration,
    best_dropout,
    curve_distance,
    dropout_for_overshoot,
    dropout_scan,
    equivalent_damping,
    one_reversal,
    phase_curve,
    simulate,
    step_metrics,
    switching_curve,
    time_optimal,
    velocity_limit,
)
from nlservo._lti import as_state_space

G3 = control.tf([0.56], np.polymul([1, 0], np.polymul([1, 1.2], [1, 2.1])))


# --------------------------------------------------------------------------------------------
# velocity limit and the approximate deceleration trajectory
# --------------------------------------------------------------------------------------------
@settings(max_examples=25, deadline=None)
@given(k=st.floats(0.1, 5), a=st.floats(0.2, 4), b=st.floats(0.2, 4), u=st.floats(0.1, 2))
def test_velocity_limit_closed_form(k, a, b, u):
    """k / (s (s + a)(s + b)) under u: c' -> k u / (a b)."""
    plant = control.tf([k], np.polymul([1, 0], np.polymul([1, a], [1, b])))
    assert velocity_limit(plant, u) == pytest.approx(k * u / (a * b), rel=1e-10)


def test_velocity_limit_rejects_other_types():
    with pytest.raises(ValueError, match="exactly one pole at s = 0"):
        velocity_limit(control.tf([1], [1, 3, 2]), 0.5)
    with pytest.raises(ValueError, match="exactly one pole at s = 0"):
        velocity_limit(control.tf([1], [1, 0, 0]), 0.5)
    with pytest.raises(ValueError, match="level must be"):
        velocity_limit(G3, -1.0)


@pytest.mark.parametrize("zeta", [0.5, 1.0, 2.0])
def test_deceleration_is_the_switching_curve_in_second_order(zeta):
    dec = approximate_deceleration(hopkins(zeta), 0.5)
    sc = switching_curve(hopkins(zeta), 0.5, (0, 1))
    np.testing.assert_allclose(sc.edot_at(dec.e), dec.edot, atol=1e-12)
    assert dec.residual_acceleration == pytest.approx(0.0, abs=1e-12)
    # reversal at the velocity limit: e = U (1 - ln 2) / (4 zeta^2), time ln 2 / (2 zeta)
    assert dec.reversal_error == pytest.approx(0.5 * (1 - math.log(2)) / (4 * zeta**2), rel=1e-11)
    assert dec.duration == pytest.approx(math.log(2) / (2 * zeta), rel=1e-11)


def test_deceleration_third_order_against_solve_ivp():
    """From c' = 0.56 * 0.5 / 2.52, c'' = 0 with u = -0.5: the event c' = 0 and the distance
    travelled by solve_ivp in the phase variables of c''' + 3.3 c'' + 2.52 c' = 0.56 u."""
    dec = approximate_deceleration(G3, 0.5)
    v = 0.56 * 0.5 / 2.52

    def f(t, y):
        c, cd, cdd = y
        return [cd, cdd, 0.56 * (-0.5) - 3.3 * cdd - 2.52 * cd]

    def stop(t, y):
        return y[1]

    stop.terminal = True
    stop.direction = -1
    sol = scipy.integrate.solve_ivp(
        f, (0, 20), [0.0, v, 0.0], events=stop, rtol=1e-12, atol=1e-14, method="DOP853"
    )
    assert dec.duration == pytest.approx(sol.t_events[0][0], rel=1e-9)
    assert dec.reversal_error == pytest.approx(sol.y_events[0][0][0], rel=1e-9)
    assert dec.residual_acceleration == pytest.approx(-sol.y_events[0][0][2], rel=1e-8)
    assert dec.v_limit == pytest.approx(v, rel=1e-12)
    # the trajectory ends at the origin of (e, e')
    assert dec.e[-1] == pytest.approx(0.0, abs=1e-15)
    assert dec.edot[-1] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(dec.edot_at(dec.e[::40]), dec.edot[::40], atol=1e-12)
    with pytest.raises(ValueError, match="reversal_error"):
        dec.edot_at([1.0])


# --------------------------------------------------------------------------------------------
# one reversal
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("zeta", "e0"), [(1.0, 1.0), (0.5, 0.8), (2.0, 3.0)])
def test_one_reversal_is_exact_in_second_order(zeta, e0):
    one = one_reversal(hopkins(zeta), 0.5, e0)
    opt = time_optimal(hopkins(zeta), 0.5, e0)
    assert one.reversal_time == pytest.approx(opt.switch_times[0], rel=1e-9)
    assert one.arrival_time == pytest.approx(opt.final_time, rel=1e-9)
    m1, m2 = one.response.metrics(0.05), step_metrics(opt, 0.05)
    assert m1.first_entry_time == pytest.approx(m2.first_entry_time, rel=1e-9)


def test_one_reversal_third_order():
    one = one_reversal(G3, 0.5, 1.0)
    ss = as_state_space(G3)
    x2 = one.arrival_state
    assert 1.0 - ss.C @ x2 == pytest.approx(0.0, abs=1e-12)  # e = 0
    assert ss.C @ ss.A @ x2 == pytest.approx(0.0, abs=1e-12)  # e' = 0
    assert abs(ss.C @ ss.A @ ss.A @ x2) > 0.05  # but not at rest
    assert one.arrival_acceleration == pytest.approx(-float(ss.C @ ss.A @ ss.A @ x2))
    # from velocity-limited conditions it is close to the approximate trajectory's
    dec = approximate_deceleration(G3, 0.5)
    assert one.arrival_acceleration == pytest.approx(dec.residual_acceleration, rel=1e-3)
    # the same bang-bang sequence integrated by solve_ivp
    x = np.zeros(3)
    for (a, b), u in zip(
        [(0, one.reversal_time), (one.reversal_time, one.arrival_time)], [0.5, -0.5], strict=True
    ):
        sol = scipy.integrate.solve_ivp(
            lambda t, x, u=u: ss.A @ x + ss.B * u, (a, b), x, rtol=1e-12, atol=1e-14
        )
        x = sol.y[:, -1]
    np.testing.assert_allclose(x, x2, atol=1e-8)
    # the chained response is continuous at the junction
    t = one.arrival_time
    assert one.response.e_at(t - 1e-9) == pytest.approx(one.response.e_at(t + 1e-9), abs=1e-8)


def test_chained_response_single_part_matches_the_part():
    resp = simulate(hopkins(0.8), Saturation(0.5), r=1.0)
    chain = ChainedResponse([resp], [0.0], 1.0)
    assert chain.metrics(0.05) == resp.metrics(0.05)
    with pytest.raises(ValueError, match="non-empty"):
        ChainedResponse([], [], 1.0)
    with pytest.raises(ValueError, match="begin at 0"):
        ChainedResponse([resp], [1.0], 1.0)


# --------------------------------------------------------------------------------------------
# phase curves and distances
# --------------------------------------------------------------------------------------------
def test_phase_curve_saturated_closed_form():
    """Trajectory 1 (saturated, from rest at e0; e'' + 2 zeta e' = -U) as a graph:
    e(v) = e0 - v / (2 zeta) + (U / 4 zeta^2) ln(1 + 2 zeta v / U) with v = e' < 0."""
    zeta, U, e0 = 1.0, 0.5, 1.0
    resp = simulate(hopkins(zeta), Saturation(U), r=e0)
    v = -np.linspace(0.01, 0.2, 12)
    e = e0 - v / (2 * zeta) + U / (4 * zeta**2) * np.log(1 + 2 * zeta * v / U)
    np.testing.assert_allclose(phase_curve(resp, e), v, rtol=1e-10)
    with pytest.raises(ValueError, match="first monotone run"):
        phase_curve(resp, [1.5])


def test_curve_distance():
    e = np.linspace(0, 1, 11)
    d = curve_distance(e, e**2, np.zeros_like(e))
    assert d["max"] == 1.0 and d["at"] == 1.0
    assert d["rms"] == pytest.approx(math.sqrt(np.mean(e**4)))
    with pytest.raises(ValueError, match="same length"):
        curve_distance(e, e[:3], e)


# --------------------------------------------------------------------------------------------
# the dropout by optimisation
# --------------------------------------------------------------------------------------------
def test_dropout_scan_monotone_and_best_dropout():
    plant = hopkins(1.0)
    sc = dropout_scan(plant, 0.5, 1.0, np.linspace(0.07, 0.45, 8))
    assert np.all(np.diff(sc.overshoot) <= 0) and sc.overshoot[0] > sc.overshoot[2] > 0
    assert np.all(np.diff(sc.first_entry_time) > 0)
    d, ts = best_dropout(plant, 0.5, 1.0, 0.05, num=9)
    assert d == pytest.approx(dropout_for_overshoot(plant, 0.5, 1.0, 0.05), rel=1e-9)
    assert ts <= sc.first_entry_time.min()
    with pytest.raises(ValueError, match="dropouts must be"):
        dropout_scan(plant, 0.5, 1.0, [0.6])
    with pytest.raises(ValueError, match="settling must be"):
        best_dropout(plant, 0.5, 1.0, 0.05, settling="x")
    with pytest.raises(ValueError, match="overshoot must lie between"):
        best_dropout(hopkins(0.3), 0.5, 1.0, 0.05)


# --------------------------------------------------------------------------------------------
# the equivalent damping ratio of a linear loop
# --------------------------------------------------------------------------------------------
@settings(max_examples=30, deadline=None)
@given(zeta=st.floats(0.05, 3.0), wn=st.floats(0.1, 5.0), fast=st.floats(5.0, 50.0))
def test_equivalent_damping_recovers_the_pair(zeta, wn, fast):
    """(s^2 + 2 zeta wn s + wn^2)(s + p3) with p3 far away gives back zeta and wn."""
    p3 = fast * wn * max(zeta, 1.0) * 2
    den = np.polymul([1, 2 * zeta * wn, wn * wn], [1, p3])
    eq = equivalent_damping(control.tf([1], den))
    assert eq.zeta == pytest.approx(zeta, rel=1e-6, abs=1e-6)
    assert eq.wn == pytest.approx(wn, rel=1e-6)
    assert eq.poles[-1].real == pytest.approx(-p3, rel=1e-8)
    assert eq.separation > fast


def test_equivalent_damping_hopkins_eq11():
    """s^3 + 3.3 s^2 + 2.52 s + 0.56 = (s + 0.5)(s^2 + 2.8 s + 1.12)."""
    eq = equivalent_damping(control.feedback(G3, 1))
    q = np.sqrt(2.8**2 - 4 * 1.12)
    a, b = (2.8 - q) / 2, (2.8 + q) / 2
    np.testing.assert_allclose(eq.poles, [-a, -0.5, -b], rtol=1e-12)
    assert eq.wn == pytest.approx(math.sqrt(0.5 * a), rel=1e-12)
    assert eq.zeta == pytest.approx((0.5 + a) / (2 * math.sqrt(0.5 * a)), rel=1e-12)
    assert eq.zeta > 1  # a real pair: zeta >= 1 (AM-GM)
    assert eq.separation == pytest.approx(b / ((0.5 + a) / 2), rel=1e-12)
    # a double pole is critical damping exactly; second order has no third pole
    crit = equivalent_damping(control.tf([1], [1, 2.0, 1.0]))
    assert crit.zeta == pytest.approx(1.0, abs=1e-7) and crit.separation == math.inf


def test_equivalent_damping_bad_input():
    with pytest.raises(ValueError, match="stable"):
        equivalent_damping(control.tf([1], [1, 1, 0]))
    with pytest.raises(ValueError, match="at least two poles"):
        equivalent_damping(control.tf([1], [1, 1]))
    with pytest.raises(ValueError, match="no dominant pair"):
        equivalent_damping(control.tf([1], np.polymul([1, 0.2, 1], [1, 0.05])))
    with pytest.raises(ValueError, match="TransferFunction or StateSpace"):
        equivalent_damping([1, 2, 3])
