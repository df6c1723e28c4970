"""The exact simulator against hand-derived closed forms, solve_ivp, and invariants."""

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from ivp_reference import simulate_ivp
from plants import hopkins
from scipy.optimize import brentq

from nlservo import (
    ChatteringError,
    HysteresisLimiter,
    Linear,
    Relay,
    Saturation,
    SwitchLimitError,
    simulate,
)


def linear_error(t, zeta, e0):
    """Hand-derived: e'' + 2 zeta e' + e = 0, e(0) = e0, e'(0) = 0."""
    t = np.asarray(t, dtype=float)
    if zeta < 1:
        wd = math.sqrt(1 - zeta**2)
        return e0 * np.exp(-zeta * t) * (np.cos(wd * t) + zeta / wd * np.sin(wd * t))
    if zeta == 1:
        return e0 * np.exp(-t) * (1 + t)
    s = math.sqrt(zeta**2 - 1)
    p1, p2 = -zeta + s, -zeta - s
    return e0 * (p2 * np.exp(p1 * t) - p1 * np.exp(p2 * t)) / (p2 - p1)


@pytest.mark.parametrize("zeta", [0.3, 0.5, 0.8, 1.0, 1.7])
def test_linear_step_response_closed_form(zeta):
    t = np.linspace(0, 12, 301)
    resp = simulate(hopkins(zeta), Linear(), r=0.8, t=t)
    np.testing.assert_allclose(resp.e, linear_error(t, zeta, 0.8), atol=2e-14)
    assert resp.events == ()


@pytest.mark.parametrize("zeta", [0.5, 0.8, 1.0])
def test_saturated_segment_closed_form(zeta):
    # e'' + 2 zeta e' = -S from rest at e0 (Hopkins Eq. 6):
    # e = e0 - (S / 2 zeta) (t - (1 - exp(-2 zeta t)) / (2 zeta)).
    S, e0 = 0.5, 1.0
    a = 2 * zeta

    def e_sat(t):
        return e0 - (S / a) * (t - (1 - np.exp(-a * t)) / a)

    t_out = brentq(lambda t: e_sat(t) - S, 0, 10, xtol=1e-15)
    resp = simulate(hopkins(zeta), Saturation(S), r=e0, t_end=15)
    ev = resp.events[0]
    assert ev.kind == "desaturate"
    assert ev.time == pytest.approx(t_out, rel=1e-13)
    t = np.linspace(0, t_out, 50)
    np.testing.assert_allclose(resp.e_at(t), e_sat(t), atol=1e-14)
    # After desaturation: the linear solution from the switching state.
    tt = t_out + np.linspace(0, 5, 20)
    edot0 = ev.edot
    if zeta < 1:
        wd = math.sqrt(1 - zeta**2)
        tau = tt - t_out
        e_lin = np.exp(-zeta * tau) * (
            S * np.cos(wd * tau) + (edot0 + zeta * S) / wd * np.sin(wd * tau)
        )
        np.testing.assert_allclose(resp.e_at(tt), e_lin, atol=1e-13)


@pytest.mark.parametrize("hyst", [0.1, 0.5, 0.9])
@pytest.mark.parametrize("K", [1.0, 2.5])
def test_relay_hysteresis_first_order_period(hyst, K):
    # Ito 3.2 at r = 0: delta / (h K) = tanh(pi / (2 lambda)), lambda = omega T.
    h, T = 1.0, 1.0
    plant = control.tf([K], [T, 1])
    resp = simulate(plant, Relay(h, hysteresis=hyst), r=0.0, t_end=60)
    osc = resp.oscillation()
    lam = math.pi / (2 * math.atanh(hyst / (h * K)))
    assert osc.frequency * T == pytest.approx(lam, rel=1e-10)
    assert osc.mode == "normal"
    assert osc.dc_input == pytest.approx(0.0, abs=1e-9)
    assert osc.amplitude == pytest.approx(hyst, rel=1e-10)  # first order: e turns at the switch


def test_double_integrator_bang_bang_closed_form():
    # A saturated double integrator from rest covers e0 in sqrt(2 e0 / S).
    resp = simulate(control.tf([1], [1, 0, 0]), Saturation(0.5), r=2.0, t_end=5)
    assert resp.events[0].time == pytest.approx(math.sqrt(2 * 1.5 / 0.5), rel=1e-13)


PLANTS = {
    "hopkins08": hopkins(0.8),
    "hopkins05": hopkins(0.5),
    "third_order": control.tf([0.56], np.polymul([1, 0], np.polymul([1, 1.2], [1, 2.1]))),
}
ELEMENTS = {
    "saturation": Saturation(0.5),
    "compensated": HysteresisLimiter(0.5, 0.14),
    "relay_hyst": Relay(0.5, hysteresis=0.05),
    "relay_dz": Relay(0.5, deadzone=0.1),
    "relay_dz_hyst": Relay(0.5, hysteresis=0.03, deadzone=0.1),  # Ito Appendix I(3)
}


@pytest.mark.parametrize("plant_name", list(PLANTS))
@pytest.mark.parametrize("element_name", list(ELEMENTS))
def test_against_solve_ivp(plant_name, element_name):
    plant, element = PLANTS[plant_name], ELEMENTS[element_name]
    t_end = 12.0
    exact = simulate(plant, element, r=1.0, t_end=t_end)
    ref = simulate_ivp(plant, element, r=1.0, t_end=t_end, rtol=1e-12, atol=1e-14)
    n = min(len(exact.events), len(ref.events), 20)
    assert n >= 1
    assert [e.kind for e in exact.events[:n]] == [e.kind for e in ref.events[:n]]
    for ev, rv in zip(exact.events[:n], ref.events[:n], strict=True):
        assert ev.time == pytest.approx(rv.time, abs=1e-8)
        np.testing.assert_allclose(ev.x, rv.x, atol=1e-8)
    t = np.linspace(0, min(t_end, exact.events[n - 1].time), 50)
    np.testing.assert_allclose(exact.e_at(t), ref.e_at(t), atol=1e-8)


def test_grazing_contact_is_not_missed():
    # Start on the linear branch with a velocity and choose the saturation corner just below
    # the first peak of the linear response: e dips past the corner for ~1e-4 time units
    # between scan points ~0.5 apart.
    zeta = 0.3
    plant = control.ss([[0, 1], [0, -2 * zeta]], [[0], [1]], [[1, 0]], [[0]])  # x = (c, c')
    x0 = [0.0, 0.4]
    lin = simulate(plant, Linear(), r=0.0, x0=x0, t_end=3)
    t_peak = lin.crossings_of_rate(0.0)[0]
    peak = abs(lin.e_at(t_peak))
    sat = simulate(plant, Saturation(peak * (1 - 1e-8)), r=0.0, x0=x0, t_end=3)
    kinds = [e.kind for e in sat.events]
    assert kinds[:2] == ["saturate", "desaturate"]
    assert 0 < sat.events[1].time - sat.events[0].time < 1e-2
    assert sat.events[0].time < t_peak < sat.events[1].time
    # Just above the peak: no switching at all, and the response is the linear one.
    sat2 = simulate(plant, Saturation(peak * (1 + 1e-8)), r=0.0, x0=x0, t_end=3)
    assert sat2.events == ()
    np.testing.assert_allclose(sat2.e, lin.e, atol=1e-14)


def test_pure_relay_on_second_order_plant_hits_the_switch_limit():
    # e'' + 1.6 e' = -0.5 sign(e): the swings decay only like 1/n, so the switching rate grows
    # without bound as t -> infinity; the safety limit stops it with a clear message.
    with pytest.raises(SwitchLimitError, match="max_switches"):
        simulate(hopkins(0.8), Relay(0.5), r=1.0, t_end=20, max_switches=200)


def test_pure_relay_on_first_order_plant_chatters():
    with pytest.raises(ChatteringError, match="sliding"):
        simulate(control.tf([1], [1, 1]), Relay(1.0), r=0.0, t_end=5)


def test_pure_relay_on_second_order_plant_collapsing_is_reported():
    # e'' + 1.6 e' = -0.5 sign(e): the amplitude decays, the half-periods shrink like 1/k, and
    # the switchings multiply without bound; the simulator says so instead of grinding on.
    with pytest.raises(ChatteringError, match="chattering") as info:
        simulate(hopkins(0.8), Relay(0.5), r=1.0, t_end=30)
    assert "relative degree two" in str(info.value)
    # A steady relay limit cycle (constant intervals) is not flagged, however long the run.
    long = simulate(control.tf([-2, 2], [1, 2, 1]), Relay(1.0, 0.2), r=0.0, t_end=400,
                    x0=[0.0, 0.1])  # fmt: skip
    assert len(long.events) > 100


def test_max_switches_message_explains():
    with pytest.raises(SwitchLimitError, match="max_switches = 5 .*raise max_switches"):
        simulate(control.tf([-2, 2], [1, 2, 1]), Relay(1.0, 0.2), r=0.0, t_end=100,
                 x0=[0.0, 0.1], max_switches=5)  # fmt: skip


def test_dead_zone_relay_at_rest_stays_off_without_kick():
    plant = control.tf([-1, 1], [1, 2, 1])
    resp = simulate(plant, Relay(1.0, deadzone=0.2), r=0.1, t_end=20)
    assert resp.events == ()
    kicked = simulate(plant, Relay(1.0, deadzone=0.2), r=0.1, t_end=20, x0=[0.0, -3.0])
    assert len(kicked.events) > 0


@given(
    zeta=st.floats(0.2, 2.0),
    r=st.floats(-0.45, 0.45).filter(lambda v: abs(v) > 1e-3),
    scale=st.floats(0.1, 1.0),
)
@settings(max_examples=30, deadline=None)
def test_scaling_while_nothing_switches(zeta, r, scale):
    # Below the saturation corner the loop is linear: responses scale with the step.
    t = np.linspace(0, 10, 41)
    a = simulate(hopkins(zeta), Saturation(0.5), r=r, t=t)
    b = simulate(hopkins(zeta), Saturation(0.5), r=r * scale, t=t)
    if a.events == () and b.events == ():
        np.testing.assert_allclose(b.e, scale * a.e, atol=1e-13)
    else:
        # Only an overshoot beyond 0.5 can switch, impossible for |r| < 0.5 in these loops.
        pytest.fail("switching below the saturation level")


@given(zeta=st.floats(0.4, 1.5), e0=st.floats(0.6, 3.0), d=st.floats(0.02, 0.45))
@settings(max_examples=25, deadline=None)
def test_compensated_equals_uncompensated_until_dropout(zeta, e0, d):
    # Both are saturated until the uncompensated amplifier desaturates at e = 0.5; the
    # compensated one then stays on trajectory 1 (the constant input 0.5, here a relay that
    # has not yet switched) until its dropout.
    unc = simulate(hopkins(zeta), Saturation(0.5), r=e0, t_end=20)
    com = simulate(hopkins(zeta), HysteresisLimiter(0.5, d), r=e0, t_end=20)
    t_drop = com.events[0].time
    traj1 = simulate(hopkins(zeta), Relay(0.5), r=e0, t_end=t_drop)
    assert com.events[0].kind == "dropout"
    assert t_drop >= unc.events[0].time
    t = np.linspace(0, unc.events[0].time, 25)
    np.testing.assert_allclose(com.e_at(t), unc.e_at(t), atol=1e-14)
    t = np.linspace(0, t_drop, 25)
    np.testing.assert_allclose(com.e_at(t), traj1.e_at(t), atol=1e-14)
    assert com.events[0].e == pytest.approx(d, abs=1e-14)


@given(n=st.integers(5, 3000))
@settings(max_examples=15, deadline=None)
def test_metrics_invariant_to_output_grid(n):
    grid = np.linspace(0, 15, n)
    a = simulate(hopkins(0.8), HysteresisLimiter(0.5, 0.14), r=1.0, t=grid).metrics()
    b = simulate(hopkins(0.8), HysteresisLimiter(0.5, 0.14), r=1.0, t_end=15).metrics()
    assert a == b


def test_grid_and_exact_evaluation_agree():
    resp = simulate(hopkins(0.5), HysteresisLimiter(0.5, 0.215), r=1.0, t_end=10)
    np.testing.assert_allclose(resp.e_at(resp.t), resp.e, atol=0)
    np.testing.assert_allclose(resp.c, 1.0 - resp.e)
    assert np.all(np.abs(resp.u) <= 0.5 + 1e-15)
    # The output after the dropout is the linear value: u = e.
    t_drop = resp.events[0].time
    tt = np.linspace(t_drop + 1e-9, t_drop + 0.5, 10)
    np.testing.assert_allclose(resp.u_at(tt), resp.e_at(tt), atol=1e-15)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"plant": "not a plant"}, "plant"),
        ({"plant": control.tf([1, 0, 0], [1, 1])}, "proper"),
        ({"plant": control.tf([-1, 0], [1, 1])}, "1 \\+ D\\*gain"),  # D = -1: singular loop
        ({"plant": control.tf([1], [1, 1], dt=0.1)}, "continuous"),
        ({"element": lambda e: e}, "element"),
        ({"t_end": 0.0}, "t_end"),
        ({"t_end": -1.0}, "t_end"),
        ({"t_end": float("inf")}, "t_end"),
        ({"r": float("nan")}, "r"),
        ({"x0": [0.0]}, "x0"),
        ({"t": [0.0, 2.0, 1.0]}, "non-decreasing"),
        ({"branch0": "nowhere"}, "branch"),
        ({"branch0": "linear", "r": 2.0}, "inconsistent"),
        ({"max_switches": 0}, "max_switches"),
    ],
)
def test_bad_input(kwargs, match):
    args = {"plant": hopkins(0.8), "element": Saturation(0.5), "r": 1.0, "t_end": 5.0}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        simulate(**args)


def test_state_space_plant_and_initial_state():
    ss = control.ss(hopkins(0.8))
    resp = simulate(ss, Linear(), r=0.0, x0=[0.0, 1.0], t_end=5)
    # x0 in python-control's basis: c(0) = C x0.
    assert resp.e_at(0.0) == pytest.approx(-float((ss.C @ np.array([0.0, 1.0]))[0]))


def test_stiff_loop_with_long_segments_matches_solve_ivp():
    # A fast parasitic pole (the scan step is ~0.003) and segments far longer than one scan
    # chunk: every switching must still be found (regression: a chunk once ended at t_end).
    plant = control.tf([-4, 4], [1, 2, 1]) * control.tf([1], [0.00636, 1])
    x0 = [0.0, 0.5, 0.0]
    exact = simulate(plant, Saturation(1.0), r=0.0, x0=x0, t_end=30)
    ref = simulate_ivp(plant, Saturation(1.0), r=0.0, x0=x0, t_end=30, rtol=1e-12, atol=1e-14)
    assert len(exact.events) == len(ref.events) > 10
    for ev, rv in zip(exact.events, ref.events, strict=True):
        assert ev.kind == rv.kind
        assert ev.time == pytest.approx(rv.time, abs=1e-7)


def test_crossing_exactly_at_a_switching_instant_is_found():
    # The 50 % level of a unit step equals the saturation corner 0.5: the delay time is the
    # desaturation instant itself (regression: it fell between two segments).
    plant = hopkins(1.0) * (15000 / 15002)
    resp = simulate(plant, Saturation(0.5), r=1.0, t_end=20)
    m = resp.metrics()
    assert m.delay_time == pytest.approx(resp.events[0].time, abs=1e-12)


# ------------------------------------------------------------------- feedthrough (D != 0)
# G = D + 1/(s (s + 1)): proper, not strictly proper. The algebraic loop e = r - C x - D u is
# solved on each branch; the references below solve it independently at every ODE step.
def proper_plant(D):
    return control.tf([D, D, 1.0], [1.0, 1.0, 0.0])


@pytest.mark.parametrize("D", [0.3, -0.4])
@pytest.mark.parametrize("k", [0.5, 2.0])
def test_feedthrough_linear_loop_is_the_closed_loop_step_response(D, k):
    G = proper_plant(D)
    t = np.linspace(0, 15, 301)
    resp = simulate(G, Linear(k), r=1.0, t=t)
    _, e_ref = control.step_response(control.feedback(1, k * G), t)  # E/R = 1/(1 + k G)
    np.testing.assert_allclose(resp.e, e_ref, atol=1e-9)
    # e(0+) jumps to 1/(1 + k D): the algebraic loop acts at once
    assert resp.e[0] == pytest.approx(1 / (1 + k * D), rel=1e-14)


def _saturation_reference(G, level, r, t):
    """solve_ivp with the algebraic loop e = r - C x - D sat(e) solved by brentq each step."""
    from scipy.integrate import solve_ivp

    ss = control.ss(G)
    A, B, C, D = ss.A, ss.B.ravel(), ss.C.ravel(), float(ss.D[0, 0])

    def err(x):
        rhs = r - C @ x
        return brentq(lambda e: e - rhs + D * np.clip(e, -level, level), -50, 50, xtol=1e-15)

    def f(_, x):
        return A @ x + B * np.clip(err(x), -level, level)

    sol = solve_ivp(f, (t[0], t[-1]), np.zeros(A.shape[0]), t_eval=t, rtol=1e-12, atol=1e-14,
                    method="DOP853")  # fmt: skip
    return np.array([err(x) for x in sol.y.T])


@pytest.mark.parametrize("D", [0.3, -0.4])
def test_feedthrough_saturation_against_solve_ivp_and_the_algebraic_loop(D):
    G, level = proper_plant(D), 0.5
    t = np.linspace(0, 12, 121)
    resp = simulate(G, Saturation(level), r=2.0, t=t)
    assert [ev.kind for ev in resp.events] == ["desaturate"]
    np.testing.assert_allclose(resp.e, _saturation_reference(G, level, 2.0, t), atol=1e-8)
    # on every grid point the loop equation holds with the element's own output
    ss = control.ss(G)
    c = resp.x @ ss.C.ravel() + D * resp.u
    np.testing.assert_allclose(resp.e, 2.0 - c, atol=1e-13)
    np.testing.assert_allclose(resp.u, np.clip(resp.e, -level, level), atol=1e-13)


def test_feedthrough_relay_jump_is_consistent_or_reported():
    # At a switch the output jumps by 2h, so e jumps by 2 h D: with a small D it stays
    # inside the hysteresis band and the cycle continues; with a large one it lands beyond
    # the other switching level, and the ideal loop has no consistent solution.
    relay = Relay(1.0, hysteresis=0.1)
    ok = simulate(proper_plant(0.02), relay, r=0.0, x0=[0.0, 0.3], t_end=20.0)
    assert len(ok.events) > 4
    for ev in ok.events:
        after, u_after = float(ok.e_at(ev.time)), float(ok.u_at(ev.time))
        u_before = float(relay.branch_output(ev.source, ev.e))
        assert after - ev.e == pytest.approx(-0.02 * (u_after - u_before), abs=1e-12)
        relay.check_branch(ev.target, after)  # the new branch accepts the jumped error
    ss = control.ss(proper_plant(0.02))
    np.testing.assert_allclose(ok.e, -(ok.x @ ss.C.ravel() + 0.02 * ok.u), atol=1e-13)
    with pytest.raises(ChatteringError, match="no consistent solution"):
        simulate(proper_plant(0.5), relay, r=2.0, t_end=20.0)  # consistent at rest (on +h)
    with pytest.raises(ValueError, match="no solution"):  # here not even at t = 0
        simulate(proper_plant(0.5), relay, r=0.0, x0=[0.0, 0.3], t_end=20.0)


def test_feedthrough_initial_branch_is_the_consistent_one():
    # D = -0.8, saturation 0.5, r = 0.45: the linear branch gives e = 0.45/0.2 = 2.25 (> 0.5,
    # inconsistent); the upper branch gives e = 0.45 + 0.8 * 0.5 = 0.85 (consistent).
    resp = simulate(proper_plant(-0.8), Saturation(0.5), r=0.45, t_end=1.0)
    assert resp.segments[0].branch == "upper"
    assert resp.e[0] == pytest.approx(0.85, rel=1e-14)


@settings(max_examples=25, deadline=None)
@given(
    D=st.one_of(
        st.just(0.0), st.floats(0.01, 0.6), st.floats(-0.6, -0.01)
    ),  # no tiny leading coefficient
    level=st.floats(0.2, 1.0),
    r=st.floats(-3.0, 3.0),
    dropout=st.floats(0.05, 0.95),
)
def test_feedthrough_loop_equation_holds_on_every_branch(D, level, r, dropout):
    G = proper_plant(D)
    ss = control.ss(G)
    for element in (Saturation(level), HysteresisLimiter(level, dropout * level)):
        resp = simulate(G, element, r=r, t_end=8.0)
        c = resp.x @ ss.C.ravel() + D * resp.u
        np.testing.assert_allclose(resp.e, r - c, atol=1e-12 * max(1.0, abs(r)))
        assert np.all(np.abs(resp.u) <= level * (1 + 1e-12))


@pytest.mark.filterwarnings("error::RuntimeWarning")
@pytest.mark.parametrize("zeta", [2.0611573708244595e-78, 0.0])
def test_nearly_undamped_saturated_servo_flow_is_finite_and_exact(zeta):
    """Hopkins' servo with zeta -> 0, saturated at 0.5: x1' = -2 zeta x1 + 0.5, x2' = x1, a
    (near-)nilpotent M whose balanced norm is tiny (zeta = 2e-78, the hypothesis case of
    test_optimal that overflowed) or zero. The flow is the double integrator's polynomial to
    rounding, at offsets up to far beyond the anchor spacing cap, with no overflow or NaN."""
    from nlservo._lti import AffineFlow

    a = 2 * zeta
    flow = AffineFlow([[-a, 0.0], [1.0, 0.0]], [0.5, 0.0])
    assert np.all(np.isfinite(flow._phi_H)) and np.all(np.isfinite(flow._g_H))
    x0 = np.array([1.0, 0.3])
    taus = np.array([0.1, 1.0, 1e3, 2.0**41, 1e15])
    got = flow.states(x0, taus)
    # a tau <= 1e15 times 4e-78: exp(-a tau) = 1 - a tau to rounding, and a tau is below 1e-60
    want = np.stack([x0[0] + 0.5 * taus, x0[1] + x0[0] * taus + 0.25 * taus**2], axis=1)
    np.testing.assert_allclose(got, want, rtol=1e-13)
    for tau, w in zip(taus, want, strict=True):
        y, yd = flow.output_at(x0, np.array([0.0, 1.0]), float(tau))
        assert y == pytest.approx(w[1], rel=1e-13) and yd == pytest.approx(w[0], rel=1e-13)


@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_zero_flow_far_out_is_finite():
    """x' = 1 (M = 0): x(tau) = tau exactly, also past 2^42.6 where tau^24 overflows."""
    from nlservo._lti import AffineFlow

    flow = AffineFlow([[0.0]], [1.0])
    taus = np.array([1.0, 1e10, 1e15, 1e20])
    np.testing.assert_allclose(flow.states(np.zeros(1), taus)[:, 0], taus, rtol=1e-15)
    assert flow.output_at(np.zeros(1), np.ones(1), 1e15) == pytest.approx((1e15, 1.0), rel=1e-15)


@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_nearly_undamped_saturated_servo_simulates_exactly():
    """simulate on 1/(s(s + 4e-78)) with a saturation: the double integrator's closed form
    (bang from rest with u = 0.5 until e = 0.5: t = sqrt(2), e = 1 - t^2 / 4)."""
    resp = simulate(hopkins(2.0611573708244595e-78), Saturation(0.5), r=1.0, t_end=1.0)
    t = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(resp.e_at(t), 1.0 - 0.25 * t**2, rtol=0, atol=1e-15)


# ------------------------------------------- the second-order closed-form switching search
def _general_only(monkeypatch):
    """Force the general search (Taylor flow, grid and modal windows) on every segment."""
    import nlservo._simulate as simulate_module

    monkeypatch.setattr(simulate_module, "_closed_form_search", lambda *args: None)


def _counting(monkeypatch):
    """Count the segments the closed-form search decides (and those it leaves)."""
    import nlservo._simulate as simulate_module

    real = simulate_module._closed_form_search
    count = {"decided": 0, "left": 0}

    def wrapped(*args):
        out = real(*args)
        count["left" if out is None else "decided"] += 1
        return out

    monkeypatch.setattr(simulate_module, "_closed_form_search", wrapped)
    return count


SECOND_ORDER_LOOPS = [
    (hopkins(0.8), Saturation(0.5), 1.0, 20.0, None),
    (hopkins(0.5), HysteresisLimiter(0.5, 0.215), 0.6, 20.0, None),
    (hopkins(1.0), HysteresisLimiter(0.5, 0.055), -0.8, 20.0, None),
    (hopkins(0.3), Saturation(0.2), 2.0, 30.0, None),  # re-saturates on the overshoot
    (control.tf([1], [1, 1, 1]), Relay(1.0, 0.2), 0.0, 30.0, [0.3, 0.0]),  # a limit cycle
    (control.tf([2], [1, 3, 2]), Relay(1.0, 0.1, deadzone=0.2), 1.0, 20.0, None),
    (control.tf([1], [1, 2, 1]), Saturation(0.5), 3.0, 25.0, None),  # a double pole
    (control.tf([1, 2], [1, 1, 0]), Saturation(0.5), 1.5, 20.0, None),  # with a zero
]


@pytest.mark.parametrize("plant, el, r, t_end, x0", SECOND_ORDER_LOOPS)
def test_closed_form_search_matches_the_general_search(plant, el, r, t_end, x0, monkeypatch):
    with monkeypatch.context() as mp:
        count = _counting(mp)
        fast = simulate(plant, el, r=r, t_end=t_end, x0=x0)
    assert count["decided"] >= 1 and count["left"] == 0  # the fast path ran on every segment
    with monkeypatch.context() as mp:
        _general_only(mp)
        slow = simulate(plant, el, r=r, t_end=t_end, x0=x0)
    assert [(ev.kind, ev.source, ev.target) for ev in fast.events] == [
        (ev.kind, ev.source, ev.target) for ev in slow.events
    ]
    for a, b in zip(fast.events, slow.events, strict=True):
        assert a.time == pytest.approx(b.time, rel=1e-14, abs=1e-14)
        np.testing.assert_allclose(a.x, b.x, rtol=1e-12, atol=1e-13)
    # the grid from the closed form of the state against the Taylor flow
    np.testing.assert_allclose(fast.t, slow.t, rtol=1e-14)
    for name in ("x", "e", "edot", "u"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), atol=1e-13)


def test_closed_form_search_against_the_hand_derived_switching():
    # Hopkins' saturated servo from rest, zeta = 0.1, a step of 3: e = 3 - (S / a)(t - (1 -
    # exp(-a t)) / a), a = 2 zeta, falls to S at the desaturation; then linear,
    # e'' + a e' + e = 0 from (S, e'(t1)): e = exp(-zeta tau)(S cos(wd tau) + (e'(t1) +
    # zeta S) / wd sin(wd tau)); it swings below -S and saturates again at e = -S.
    S, zeta, r = 0.5, 0.1, 3.0
    a = 2 * zeta

    def e_sat(t):
        return r - (S / a) * (t - (1 - math.exp(-a * t)) / a)

    t1 = brentq(lambda t: e_sat(t) - S, 0, 10, xtol=1e-15)
    rate1 = -(S / a) * (1 - math.exp(-a * t1))
    wd = math.sqrt(1 - zeta**2)

    def e_lin(t):
        tau = t - t1
        return math.exp(-zeta * tau) * (
            S * math.cos(wd * tau) + (rate1 + zeta * S) / wd * math.sin(wd * tau)
        )

    grid = t1 + np.linspace(0, math.pi / wd, 200)[1:]
    k = next(i for i, t in enumerate(grid) if e_lin(t) < -S)
    t2 = brentq(lambda t: e_lin(t) + S, grid[k - 1], grid[k], xtol=1e-15)
    with pytest.MonkeyPatch.context() as mp:
        count = _counting(mp)
        resp = simulate(hopkins(zeta), Saturation(S), r=r, t_end=20.0)
    assert count["left"] == 0
    assert [ev.kind for ev in resp.events][:2] == ["desaturate", "saturate"]
    assert resp.events[0].time == pytest.approx(t1, rel=1e-14)
    assert resp.events[1].time == pytest.approx(t2, rel=1e-13)
    assert resp.events[1].e == pytest.approx(-S, abs=1e-14)


def test_closed_form_search_keeps_the_start_on_a_threshold_rules(monkeypatch):
    # From rest with r exactly on a relay's threshold the general rules decide (strict start
    # tolerance); a kick off the threshold and the start at a switching state go the fast way.
    plant, el = control.tf([1], [1, 1, 1]), Relay(1.0, 0.2)
    with monkeypatch.context() as mp:
        count = _counting(mp)
        resp = simulate(plant, el, r=0.0, t_end=10.0, x0=[0.0, 0.1], branch0="plus")
    with monkeypatch.context() as mp:
        _general_only(mp)
        ref = simulate(plant, el, r=0.0, t_end=10.0, x0=[0.0, 0.1], branch0="plus")
    assert count["decided"] >= 1
    np.testing.assert_allclose([ev.time for ev in resp.events], [ev.time for ev in ref.events])
    # restart from a switching state, on the threshold of the way back: no immediate switch
    ev = resp.events[0]
    again = simulate(plant, el, r=0.0, t_end=5.0, x0=ev.x, branch0=ev.target)
    assert again.events[0].time > 0.1
    with monkeypatch.context() as mp:
        _general_only(mp)
        again_ref = simulate(plant, el, r=0.0, t_end=5.0, x0=ev.x, branch0=ev.target)
    assert again.events[0].time == pytest.approx(again_ref.events[0].time, rel=1e-14)


def test_default_grid_with_the_switchings_is_union1d():
    from nlservo._simulate import _grid_default, _with_times

    g = _grid_default(20.0)
    for times in ([], [0.0], [20.0], [1.0, 1.0, 0.02], [3.3, 0.5, 19.99, 7.0 / 3.0]):
        np.testing.assert_array_equal(_with_times(g.copy(), times), np.union1d(g, times))
    assert _grid_default(20.0) is not _grid_default(20.0)  # each response owns its grid


def test_error_derivatives_of_a_second_order_flow_in_floats():
    from nlservo._lti import AffineFlow
    from nlservo._simulate import _error_derivatives_2

    M, b = np.array([[-1.6, -0.5], [1.0, 0.0]]), np.array([0.7, -0.2])
    c, x = np.array([0.3, 1.0]), np.array([0.4, -2.5])
    flow = AffineFlow(M, b)
    w, v = flow.derivative(x), np.abs(M).sum(axis=1) * 2.5 + np.abs(b)
    want = []
    for _ in range(2):
        want.append((-float(c @ w), float(np.abs(c) @ v)))
        w, v = M @ w, np.abs(M) @ v
    np.testing.assert_allclose(_error_derivatives_2(c, M, b, x), want, rtol=1e-15)


def test_switchings_in_the_first_window_are_the_general_searchs_to_the_last_bit(monkeypatch):
    # Hopkins' 27 responses switch within the general search's first window, where the fast
    # path refines its closed-form root on the same grid cell: the same instants, bit for bit.
    cases = [
        (hopkins(z), el, e0)
        for z, d in ((0.8, 0.14), (1.0, 0.055), (0.5, 0.215))
        for e0 in (1.0, 0.8, 0.6)
        for el in (Saturation(0.5), HysteresisLimiter(0.5, d), Linear())
    ]
    fast = [simulate(p, el, r=e0, t_end=20.0) for p, el, e0 in cases]
    with monkeypatch.context() as mp:
        _general_only(mp)
        slow = [simulate(p, el, r=e0, t_end=20.0) for p, el, e0 in cases]
    times = [
        (a.time, b.time)
        for f, s in zip(fast, slow, strict=True)
        for a, b in zip(f.events, s.events, strict=True)
    ]
    assert len(times) == 18
    assert all(a == b for a, b in times)
