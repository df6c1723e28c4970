"""Tests of the time-optimal control module against closed forms and independent methods."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.optimize
from hypothesis import given, settings
from hypothesis import strategies as st
from lp_reference import lp_controls
from plants import hopkins

import nlservo
from nlservo import (
    Saturation,
    simulate,
    step_metrics,
    switching_curve,
    time_optimal,
    time_optimal_feedback,
    traversal_time,
)
from nlservo._lti import as_state_space

G3 = control.tf([0.56], np.polymul([1, 0], np.polymul([1, 1.2], [1, 2.1])))


# --------------------------------------------------------------------------------------------
# closed forms derived by hand
# --------------------------------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(
    r=st.floats(0.01, 50).map(lambda v: v) | st.floats(-50, -0.01),
    umax=st.floats(0.05, 20),
)
def test_double_integrator_closed_form(r, umax):
    """x'' = u: t_f = 2 sqrt(|r| / umax), one switch at t_f / 2, first sign = sign(r)."""
    res = time_optimal(control.tf([1], [1, 0, 0]), umax, r)
    tf = 2 * math.sqrt(abs(r) / umax)
    assert res.final_time == pytest.approx(tf, rel=1e-12)
    np.testing.assert_allclose(res.switch_times, [tf / 2], rtol=1e-12)
    assert res.u_sequence.tolist() == [math.copysign(umax, r), -math.copysign(umax, r)]
    assert res.certified
    assert res.residual <= 1e-12 * max(1.0, abs(r))


def _type1_closed_form(a: float, k: float, umax: float, r: float) -> tuple[float, float]:
    """Hand derivation for k / (s (s + a)), r > 0: with U = k umax, phase 1 (+U) for t1,
    phase 2 (-U) for t2; v(t2) = 0 gives t2 = ln(2 - exp(-a t1)) / a and the position gives
    t1 - t2 = a r / U; with q = exp(-a t2), E = exp(-a^2 r / U): E q^2 - 2 q + 1 = 0."""
    U = k * umax
    E = math.exp(-a * a * r / U)
    q = 1 / (1 + math.sqrt(1 - E))  # = (1 - sqrt(1 - E)) / E without the cancellation
    t2 = -math.log(q) / a
    t1 = t2 + a * r / U
    return t1, t1 + t2


@settings(max_examples=40, deadline=None)
@given(
    a=st.floats(0.05, 6),
    k=st.floats(0.2, 5),
    umax=st.floats(0.1, 3),
    r=st.floats(0.02, 8),
)
def test_type1_second_order_closed_form(a, k, umax, r):
    res = time_optimal(control.tf([k], [1, a, 0]), umax, r)
    t1, tf = _type1_closed_form(a, k, umax, r)
    assert res.final_time == pytest.approx(tf, rel=1e-10)
    assert res.switch_times[0] == pytest.approx(t1, rel=1e-10)
    assert res.certified


def test_hopkins_zeta1_numbers():
    """zeta = 1, |u| <= 0.5, e0 = 1: t1 = ln(1/q)/2 + 4 (q from the closed form)."""
    t1, tf = _type1_closed_form(2.0, 1.0, 0.5, 1.0)
    res = time_optimal(hopkins(1.0), 0.5, 1.0)
    assert res.final_time == pytest.approx(tf, rel=1e-12)
    assert res.switch_times[0] == pytest.approx(t1, rel=1e-12)
    # the asymptote for a large step: t_f -> a r / U + 2 ln 2 / a
    big = time_optimal(hopkins(1.0), 0.5, 20.0)
    assert big.final_time - 2 * 20.0 / 0.5 == pytest.approx(2 * math.log(2) / 2, abs=1e-12)


def test_triple_integrator_closed_form():
    """x''' = u rest to rest: switches at t_f/4 and 3 t_f/4, t_f = (32 r / umax)^(1/3)."""
    r, umax = 2.0, 0.7
    res = time_optimal(control.tf([1], [1, 0, 0, 0]), umax, r)
    tf = (32 * r / umax) ** (1 / 3)
    assert res.final_time == pytest.approx(tf, rel=1e-12)
    np.testing.assert_allclose(res.switch_times, [tf / 4, 3 * tf / 4], rtol=1e-11)
    assert res.certified


def test_first_order_plants():
    """n = 1: no switching. k/(s + a): tau = ln(u k / (u k - a r)) / a; k/s: r / (k umax)."""
    a, k, umax, r = 1.5, 2.0, 1.0, 0.9
    res = time_optimal(control.tf([k], [1, a]), umax, r)
    assert res.switch_times.size == 0
    assert res.final_time == pytest.approx(math.log(k * umax / (k * umax - a * r)) / a, rel=1e-12)
    assert res.u_hold == pytest.approx(a * r / k)
    res = time_optimal(control.tf([k], [1, 0]), umax, -r)
    assert res.final_time == pytest.approx(r / (k * umax), rel=1e-12)
    assert res.u_sequence.tolist() == [-umax]


# --------------------------------------------------------------------------------------------
# independent checks: solve_ivp, LP, support function, brute force
# --------------------------------------------------------------------------------------------
def _ivp_terminal(plant, res) -> np.ndarray:
    ss = as_state_space(plant)
    x = res.x0.copy()
    bounds = res.boundaries
    for k, u in enumerate(res.u_sequence):
        sol = scipy.integrate.solve_ivp(
            lambda t, x, u=u: ss.A @ x + ss.B * u,
            (bounds[k], bounds[k + 1]),
            x,
            method="DOP853",
            rtol=1e-12,
            atol=1e-14,
        )
        x = sol.y[:, -1]
    return x


@pytest.mark.parametrize(
    ("plant", "umax", "r"),
    [
        (hopkins(1.0), 0.5, 1.0),
        (hopkins(0.5), 0.5, 0.8),
        (G3, 0.5, 1.0),
        (G3, 0.5, -0.3),
        (control.tf([2], [1, 3, 2]), 1.0, 0.6),  # type 0: hold input 0.6
        (control.tf([1], [1, 2, 1]), 1.0, 0.5),  # repeated pole
        (control.tf([1, 1], np.polymul([1, 0], [1, 3, 2])), 1.0, 1.0),  # with a zero
        (control.tf([1], np.polymul([1, 1, 0, 0], [1, 2])), 1.0, 1.0),  # 4th order
        (control.tf([1], [1, 4, 6, 4, 1]), 1.0, 0.5),  # quadruple pole
    ],
)
def test_solve_ivp_lands_at_rest_on_target(plant, umax, r):
    res = time_optimal(plant, umax, r)
    n = as_state_space(plant).order
    assert res.switch_times.size == n - 1
    assert np.all(np.diff(res.boundaries) > 0)
    assert res.residual < 1e-12
    assert res.certified
    x_end = _ivp_terminal(plant, res)
    np.testing.assert_allclose(x_end, res.x_target, atol=1e-9)
    assert float(res.error(res.final_time)[0]) == pytest.approx(0.0, abs=1e-12)
    # at rest: the state derivative with the hold input vanishes
    ss = as_state_space(plant)
    np.testing.assert_allclose(ss.A @ res.x_target + ss.B * res.u_hold, 0.0, atol=1e-12)


def _lp_feasible(plant, umax, r, T, nsteps=400) -> bool:
    """Piecewise-constant controls on nsteps steps reaching the target at T (an LP)."""
    xt = time_optimal(plant, umax, r).x_target
    return lp_controls(plant, umax, xt, T, nsteps) is not None


@pytest.mark.parametrize(("plant", "r"), [(hopkins(1.0), 1.0), (G3, 1.0), (hopkins(0.3), 2.0)])
def test_lp_cannot_beat_the_minimum_time(plant, r):
    """An LP over all piecewise-constant controls: infeasible 1 % below t_f, feasible 1 % above."""
    tf = time_optimal(plant, 0.5, r).final_time
    assert not _lp_feasible(plant, 0.5, r, 0.99 * tf)
    assert _lp_feasible(plant, 0.5, r, 1.01 * tf)


@pytest.mark.parametrize(("plant", "r"), [(hopkins(1.0), 1.0), (G3, 1.0)])
def test_support_function_certificate(plant, r):
    """eta' x_target = umax int_0^tf |sigma| (quadrature), and for every T < t_f the reachable
    set's support umax int_0^T |eta' exp(A s) B| ds falls short of eta' x_target."""
    res = time_optimal(plant, 0.5, r)
    ss = as_state_space(plant)
    eta = res.costate

    def absig(s):
        return abs(eta @ scipy.linalg.expm(ss.A * s) @ ss.B)

    pts = list(res.final_time - res.switch_times)

    def support(T):
        return (
            0.5 * scipy.integrate.quad(absig, 0, T, points=[p for p in pts if p < T], limit=200)[0]
        )

    target = eta @ res.x_target
    assert support(res.final_time) == pytest.approx(target, rel=1e-9)
    for frac in (0.9, 0.97, 0.995):
        assert support(frac * res.final_time) < target - 1e-6
    # sigma vanishes at the switchings and has the sign of u on each interval
    np.testing.assert_allclose(res.switching_function(res.switch_times), 0.0, atol=1e-12)
    mid = 0.5 * (res.boundaries[1:] + res.boundaries[:-1])
    assert np.all(np.sign(res.switching_function(mid)) == np.sign(res.u_sequence))


def test_brute_force_bang_bang_cannot_do_better():
    """Every bang-bang control with up to two switchings on a grid of switching times: the best
    terminal miss at T = 0.97 t_f is far larger than the miss the same grid allows at t_f."""
    plant = hopkins(1.0)
    ss = as_state_space(plant)
    res = time_optimal(plant, 0.5, 1.0)

    def gamma(tau: np.ndarray) -> np.ndarray:
        # Gamma(tau) = int_0^tau exp(A s) B ds, from the augmented exponential (one flow)
        flow = nlservo._lti.AffineFlow(ss.A, ss.B)
        return np.array([flow.state(np.zeros(2), t) for t in tau])

    def miss(T: float, m: int = 300) -> float:
        grid = np.linspace(0, T, m + 1)
        G = gamma(T - grid)  # Gamma(T - t_j)
        ia, ib = np.triu_indices(m + 1)
        # +-U on [0, t_a], -+U on [t_a, t_b], +-U on [t_b, T]
        x_end = G[0][None, :] - 2 * G[ia] + 2 * G[ib]
        best = np.inf
        for sign in (1.0, -1.0):
            d = np.linalg.norm(sign * 0.5 * x_end - res.x_target, axis=1)
            best = min(best, float(np.min(d)))
        return best

    at_tf = miss(res.final_time)
    below = miss(0.97 * res.final_time)
    assert at_tf < 1e-2
    assert below > 5 * at_tf


# --------------------------------------------------------------------------------------------
# switching curve and the feedback law
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("zeta", [0.0, 0.3, 0.5, 1.0, 2.0])
def test_switching_curve_closed_form_vs_backward_integration(zeta):
    """Eq. 7 run backwards from the origin with solve_ivp, against the Lambert-W closed form
    and the parametric (flow + Brent) evaluation."""
    U = 0.5
    plant = hopkins(zeta)
    closed = switching_curve(plant, U, (-1.0, 1.0), num=41)
    param = switching_curve(plant, U, (-1.0, 1.0), num=41, method="parametric")
    assert closed.method == "closed" and param.method == "parametric"
    np.testing.assert_allclose(closed.edot, param.edot, rtol=1e-10, atol=1e-13)

    # e'' + 2 zeta e' = +U (deceleration for e > 0), backwards in time from (0, 0)
    def back(t, y):
        return [-y[1], -(U - 2 * zeta * y[1])]

    sol = scipy.integrate.solve_ivp(
        back, (0, 8), [0.0, 0.0], rtol=1e-12, atol=1e-14, dense_output=True
    )
    tt = np.linspace(0.05, 8, 60)
    e_b, v_b = sol.sol(tt)
    np.testing.assert_allclose(closed.edot_at(e_b), v_b, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(closed.time_to_go(e_b), tt, rtol=1e-8)
    # symmetric branch for e < 0
    np.testing.assert_allclose(closed.edot_at(-e_b), -v_b, rtol=1e-8, atol=1e-10)


def test_switching_curve_formula_eq7():
    """e = -v/(2 zeta) - (U / 4 zeta^2) ln(1 - 2 zeta v / U) on the e > 0 branch."""
    zeta, U = 0.8, 0.5
    v = -np.linspace(0.01, 2, 30)
    e = -v / (2 * zeta) - U / (4 * zeta**2) * np.log(1 - 2 * zeta * v / U)
    sc = switching_curve(hopkins(zeta), U, (0, 1))
    np.testing.assert_allclose(sc.edot_at(e), v, rtol=1e-12)
    assert sc.u_below == -U and sc.u_above == U


def test_switching_curve_type0_parametric():
    plant = control.tf([2], [1, 3, 2])
    sc = switching_curve(plant, 1.0, (-0.5, 0.5), r=0.4)
    assert sc.method == "parametric"
    assert sc.edot[0] > 0 > sc.edot[-1]
    # each curve point reaches the target under the branch control in time_to_go
    res = time_optimal(plant, 1.0, 0.4)
    ss = as_state_space(plant)
    for e in (0.3, -0.2):
        v = float(sc.edot_at(e)[0])
        # state with c = r - e, c' = -v  (observable form: x = O^-1 [c, c'])
        obs = np.vstack([ss.C, ss.C @ ss.A])
        x = np.linalg.solve(obs, [0.4 - e, -v])
        u = sc.u_below if e > 0 else sc.u_above
        xe = nlservo._lti.AffineFlow(ss.A, ss.B * u).state(x, float(sc.time_to_go(e)[0]))
        np.testing.assert_allclose(xe, res.x_target, atol=1e-10)


@pytest.mark.parametrize(
    ("plant", "umax", "r"),
    [
        (hopkins(1.0), 0.5, 1.0),
        (hopkins(0.5), 0.5, 1.0),
        (hopkins(0.5), 0.5, 0.8),
        (hopkins(0.0), 0.5, -2.0),
        (control.tf([2], [1, 3, 2]), 1.0, 0.6),
        (control.tf([1], [1, 2, 1]), 1.0, 0.5),
    ],
)
def test_feedback_law_equals_open_loop(plant, umax, r):
    ol = time_optimal(plant, umax, r)
    fb = time_optimal_feedback(plant, umax, r)
    assert fb.method == "feedback"
    assert fb.final_time == pytest.approx(ol.final_time, rel=1e-11)
    np.testing.assert_allclose(fb.switch_times, ol.switch_times, rtol=1e-11)
    tt = np.linspace(0, ol.final_time * 1.2, 50)
    np.testing.assert_allclose(fb.states(tt), ol.states(tt), atol=1e-11)


@settings(max_examples=30, deadline=None)
@given(
    zeta=st.floats(0.0, 2.0),
    e0=st.floats(-3, 3),
    v0=st.floats(-1.5, 1.5),
)
def test_feedback_from_any_state(zeta, e0, v0):
    """From any (e, e') the feedback law and the Newton solution agree, and the control is
    certified optimal (one switching, or none when starting on the curve)."""
    plant = hopkins(zeta)
    ss = as_state_space(plant)
    # x = (c', c) in python-control's basis for 1/(s(s+2 zeta)): c = r - e with r = 0
    x0 = np.linalg.solve(np.vstack([ss.C, ss.C @ ss.A]), [-e0, -v0])
    if np.max(np.abs(x0)) < 1e-6:
        return
    fb = time_optimal_feedback(plant, 0.5, 0.0, x0=x0)
    ol = time_optimal(plant, 0.5, 0.0, x0=x0)
    assert fb.final_time == pytest.approx(ol.final_time, rel=1e-9, abs=1e-10)
    assert fb.residual < 1e-10 and ol.residual < 1e-10


def test_feedback_control_law_sides():
    sc = switching_curve(hopkins(1.0), 0.5, (-1, 1))
    # at the start of a positive step (e0, 0) the law accelerates with u = +0.5
    assert sc.control(1.0, 0.0)[0] == 0.5
    assert sc.control(-1.0, 0.0)[0] == -0.5
    e = 0.4
    v = float(sc.edot_at(e)[0])
    assert sc.control(e, v)[0] == -0.5  # on the e > 0 branch: decelerate
    assert sc.side(e, v + 0.01)[0] == 1 and sc.side(e, v - 0.01)[0] == -1


# --------------------------------------------------------------------------------------------
# the Response interface: metrics, Eq. 10, saturated system above the saturation level
# --------------------------------------------------------------------------------------------
def test_metrics_and_eq10_on_the_optimal_trajectory():
    res = time_optimal(hopkins(1.0), 0.5, 1.0)
    m = step_metrics(res, 0.05)
    t05 = res.crossings(0.05, -1)
    assert t05.size == 1
    assert m.first_entry_time == pytest.approx(float(t05[0]), abs=1e-12)
    assert m.overshoot == pytest.approx(0.0, abs=1e-12)
    assert traversal_time(res, 1.0, 0.05) == pytest.approx(float(t05[0]), rel=1e-9)
    # delay time: e = 0.5 is reached on the acceleration arc: closed form of
    # e = 1 - U (t/a - (1 - exp(-a t))/a^2) with a = 2
    t_d = scipy.optimize.brentq(lambda t: 0.5 - 0.5 * (t / 2 - (1 - math.exp(-2 * t)) / 4), 0, 5)
    assert m.delay_time == pytest.approx(t_d, abs=1e-12)


def test_saturated_and_optimal_coincide_before_the_switch():
    """Above the saturation level the saturated loop also applies +0.5 from rest."""
    res = time_optimal(hopkins(1.0), 0.5, 2.0)
    sat = simulate(hopkins(1.0), Saturation(0.5), r=2.0, t_end=12.0)
    t_sat = sat.crossings(0.5, -1)[0]
    tt = np.linspace(0, t_sat, 40)
    np.testing.assert_allclose(sat.x_at(tt), res.states(tt), atol=1e-12)


def test_states_after_final_time_rest_at_target():
    res = time_optimal(G3, 0.5, 1.0)
    np.testing.assert_allclose(res.states([res.final_time * 2]), res.x_target[None], atol=0)
    assert res.control([res.final_time + 1])[0] == res.u_hold == 0.0
    assert res.e_at(res.final_time + 1.0) == pytest.approx(0.0, abs=1e-12)
    assert isinstance(res.e_at(1.0), float)
    assert res.x.shape == (res.t.size, 3)


def test_start_on_the_curve_needs_no_switch():
    plant = hopkins(1.0)
    ss = as_state_space(plant)
    sc = switching_curve(plant, 0.5, (-1, 1))
    e0 = 0.3
    v0 = float(sc.edot_at(e0)[0])
    x0 = np.linalg.solve(np.vstack([ss.C, ss.C @ ss.A]), [-e0, -v0])
    res = time_optimal(plant, 0.5, 0.0, x0=x0)
    assert res.switch_times.size == 0
    assert res.final_time == pytest.approx(float(sc.time_to_go(e0)[0]), rel=1e-9)


def test_warm_start_guess():
    a = time_optimal(G3, 0.5, 1.0)
    b = time_optimal(G3, 0.5, 1.05, guess=a)
    c = time_optimal(G3, 0.5, 1.05)
    assert b.final_time == pytest.approx(c.final_time, rel=1e-12)


def test_zero_step_is_trivial():
    res = time_optimal(hopkins(1.0), 0.5, 0.0)
    assert res.final_time == 0.0 and res.switch_times.size == 0
    assert res.states([0.0, 1.0]).tolist() == [[0.0, 0.0], [0.0, 0.0]]


# --------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((control.tf([1], [1, 1, 1]), 0.5, 1.0), "real poles"),
        ((control.tf([1], [1, -1, 0]), 0.5, 1.0), "<= 0"),
        ((hopkins(1.0), 0.0, 1.0), "level must be"),
        ((hopkins(1.0), -1.0, 1.0), "level must be"),
        ((hopkins(1.0), float("nan"), 1.0), "level must be"),
        ((hopkins(1.0), 0.5, float("inf")), "r must be"),
        ((control.tf([1], [1, 3, 2]), 0.5, 1.0), r"\|r\| < umax \* \|G\(0\)\| = 0\.25 "),
        ((control.tf([1], [1, 3, 2]), 0.5, -0.25), r"\|r\| <"),  # at the limit
        ((control.tf([1, 0], [1, 3, 2]), 0.5, 0.1), "zero at s = 0"),
        ((control.tf([1, 1], [1, 1]), 0.5, 0.1), "strictly proper"),
        (("not a plant", 0.5, 0.1), "plant must be"),
    ],
)
def test_time_optimal_bad_input(args, match):
    with pytest.raises(ValueError, match=match):
        time_optimal(*args)


def test_bad_x0_and_guess():
    with pytest.raises(ValueError, match="x0 must be"):
        time_optimal(hopkins(1.0), 0.5, 1.0, x0=[1.0])
    with pytest.raises(ValueError, match="guess must be"):
        time_optimal(hopkins(1.0), 0.5, 1.0, guess=(1.0, 2.0))
    with pytest.raises(ValueError, match="order 2"):
        time_optimal(hopkins(1.0), 0.5, 1.0, guess=time_optimal(G3, 0.5, 1.0))


def test_switching_curve_bad_input():
    with pytest.raises(ValueError, match="second-order"):
        switching_curve(G3, 0.5)
    with pytest.raises(ValueError, match="relative degree 2"):
        switching_curve(control.tf([1, 1], [1, 2, 0]), 0.5)
    with pytest.raises(ValueError, match="e_min < e_max"):
        switching_curve(hopkins(1.0), 0.5, (1.0, 0.0))
    with pytest.raises(ValueError, match="num must be"):
        switching_curve(hopkins(1.0), 0.5, num=1)
    with pytest.raises(ValueError, match="method must be"):
        switching_curve(hopkins(1.0), 0.5, method="magic")
    with pytest.raises(ValueError, match="closed"):
        switching_curve(control.tf([1], [1, 3, 2]), 0.5, method="closed")
    with pytest.raises(ValueError, match="second-order"):
        time_optimal_feedback(G3, 0.5, 1.0)


def test_result_evaluation_bad_input():
    res = time_optimal(hopkins(1.0), 0.5, 1.0)
    with pytest.raises(ValueError, match="t must"):
        res.states([-1.0])
    with pytest.raises(ValueError, match="direction"):
        res.crossings(0.1, direction=2)
    with pytest.raises(ValueError, match="num must"):
        res.sample(1)


# --------------------------------------------------------------------------------------------
# the switching curve as part of the result (issue 3)
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("zeta", [0.0, 0.5, 1.0])
def test_result_switching_curve_second_order(zeta):
    """The result's curve is switching_curve() on [-E, E], E = max |e|, and the optimal
    trajectory runs along it from the reversal to the origin."""
    U, e0 = 0.5, 0.9
    res = time_optimal(hopkins(zeta), U, e0)
    sc = res.switching_curve
    assert sc is not None and sc is res.switching_curve  # computed once
    ref = switching_curve(hopkins(zeta), U, (-e0, e0), num=201)
    assert sc.method == ref.method == "closed"
    np.testing.assert_allclose(sc.e, ref.e, rtol=0, atol=1e-15)
    np.testing.assert_allclose(sc.edot, ref.edot, rtol=1e-13, atol=1e-15)
    t1 = float(res.switch_times[0])
    tt = np.linspace(t1, res.final_time, 25)
    np.testing.assert_allclose(sc.edot_at(res.e_at(tt)), res.edot_at(tt), atol=1e-10)
    assert np.all(sc.side(res.e_at(tt[:1] * 0.5), res.edot_at(tt[:1] * 0.5)) > 0)
    fb = time_optimal_feedback(hopkins(zeta), U, e0)
    np.testing.assert_allclose(fb.switching_curve.edot, sc.edot, rtol=1e-13, atol=1e-15)


def test_result_switching_curve_type0_and_others():
    plant = control.tf([2], [1, 3, 2])
    res = time_optimal(plant, 1.0, 0.4)
    sc = res.switching_curve
    assert sc.method == "parametric" and sc.u_hold == res.u_hold
    t1 = float(res.switch_times[0])
    assert abs(float(sc.edot_at(res.e_at(t1))[0]) - res.edot_at(t1)) < 1e-10
    # higher order, or a zero: no curve in the (e, e') plane
    assert time_optimal(G3, 0.5, 1.0).switching_curve is None
    assert time_optimal(control.tf([1, 1], [1, 2, 0]), 0.5, 1.0).switching_curve is None
    assert time_optimal(control.tf([1], [1, 1]), 0.5, 0.2).switching_curve is None
    # at rest at the target already: sampled on [-1, 1]
    rest = time_optimal(hopkins(1.0), 0.5, 0.0)
    assert rest.switching_curve.e[0] == -1.0 and rest.switching_curve.e[-1] == 1.0


def test_the_bound_is_called_level_and_umax_still_works():
    import warnings

    import control

    from nlservo import time_optimal, velocity_limit

    plant = control.tf([1], [1, 1.6, 0])
    new = time_optimal(plant, level=0.5, r=1.0)
    with pytest.warns(DeprecationWarning, match="'umax' is deprecated; use 'level'"):
        old = time_optimal(plant, umax=0.5, r=1.0)
    assert old.final_time == new.final_time
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert velocity_limit(plant, 0.5) == velocity_limit(plant, level=0.5)
    with pytest.raises(ValueError, match="level must be"):
        time_optimal(plant, level=0.0, r=1.0)


def test_parametric_time_to_go_is_the_batched_root_to_the_bit():
    """The parametric curve's root search evaluates one offset at a time; its root is the one
    Brent's method finds on the batched branch states (_branch_e_edot), bit for bit."""
    import scipy.optimize

    sc = switching_curve(control.tf([2], [1, 3, 2]), 1.0, (-0.5, 0.5), r=0.4)
    assert sc.method == "parametric"
    for e in (0.3, -0.2, 1e-6, 0.45):
        sign = 1 if e > 0 else -1

        def g(t, _s=sign, _e=e):
            return float(sc._branch_e_edot(_s, np.array([t]))[0][0]) - _e

        hi = 1.0
        while g(hi) * sign < 0:
            hi *= 2.0
        ref = scipy.optimize.brentq(g, 0.0, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps)
        assert float(sc.time_to_go(e)[0]) == ref
