"""Step metrics, oscillation detection, dropout design and phase-plane helpers."""

import math

import control
import numpy as np
import pytest
from plants import hopkins
from scipy.optimize import brentq, fsolve

import nlservo._simulate as simulate_module
from nlservo import (
    ChainedResponse,
    HysteresisLimiter,
    Linear,
    Relay,
    ResponseBase,
    ResponseLike,
    Saturation,
    dropout_for_overshoot,
    phase_plane,
    reciprocal_velocity,
    simulate,
    time_optimal,
    traversal_time,
)
from nlservo._lti import AffineFlow
from nlservo._segment_form import TaylorForm, closed_form
from nlservo.hardware import CircuitResponse


def e_lin(t, zeta):
    wd = math.sqrt(1 - zeta**2)
    return math.exp(-zeta * t) * (math.cos(wd * t) + zeta / wd * math.sin(wd * t))


@pytest.mark.parametrize("zeta", [0.3, 0.5, 0.8])
def test_linear_metrics_closed_form(zeta):
    wd = math.sqrt(1 - zeta**2)
    m = simulate(hopkins(zeta), Linear(), r=1.0, t_end=40).metrics(band=0.05)
    assert m.overshoot == pytest.approx(math.exp(-math.pi * zeta / wd), rel=1e-12)
    assert m.peak_time == pytest.approx(math.pi / wd, rel=1e-12)
    t50 = brentq(lambda t: e_lin(t, zeta) - 0.5, 0, math.pi / wd, xtol=1e-15)
    t10 = brentq(lambda t: e_lin(t, zeta) - 0.9, 0, t50, xtol=1e-15)
    t90 = brentq(lambda t: e_lin(t, zeta) - 0.1, t50, math.pi / wd, xtol=1e-15)
    assert m.delay_time == pytest.approx(t50, rel=1e-12)
    assert m.rise_time == pytest.approx(t90 - t10, rel=1e-11)
    assert m.overshoot_percent == pytest.approx(100 * m.overshoot)
    # Settling: the last time |e| = 0.05; first entry: the first time.
    assert abs(e_lin(m.settling_time, zeta)) == pytest.approx(0.05, abs=1e-12)
    assert abs(e_lin(m.first_entry_time, zeta)) == pytest.approx(0.05, abs=1e-12)
    assert m.first_entry_time <= m.settling_time


def test_overdamped_has_no_overshoot_and_step_sign_symmetry():
    a = simulate(hopkins(1.0), Saturation(0.5), r=1.0, t_end=20).metrics()
    b = simulate(hopkins(1.0), Saturation(0.5), r=-1.0, t_end=20).metrics()
    assert a.overshoot == 0.0 and a.peak_time is None
    assert a == b


def test_metrics_errors():
    with pytest.raises(ValueError, match="does not reach"):
        simulate(hopkins(0.8), Linear(), r=1.0, t_end=2.0).metrics()
    with pytest.raises(ValueError, match="not settled"):
        simulate(hopkins(0.3), Linear(), r=1.0, t_end=6.0).metrics()
    with pytest.raises(ValueError, match="step is zero"):
        simulate(hopkins(0.8), Linear(), r=0.0, t_end=2.0).metrics()
    with pytest.raises(ValueError, match="band"):
        simulate(hopkins(0.8), Linear(), r=1.0, t_end=20).metrics(band=0)
    with pytest.raises(ValueError, match="no stable equilibrium"):
        simulate(control.tf([1], [1, 1]), Relay(1, 0.5), r=0.0, t_end=5).metrics()


def test_dropout_for_overshoot_hits_the_target_exactly():
    plant = hopkins(0.8)
    d = dropout_for_overshoot(plant, 0.5, 1.0, 0.05)
    assert 0 < d < 0.5
    m = simulate(plant, HysteresisLimiter(0.5, d), r=1.0, t_end=20).metrics()
    assert m.overshoot == pytest.approx(0.05, abs=1e-10)
    # Hand-derived, without the engine: the saturated motion from rest (e'' + 1.6 e' = -0.5)
    # meets, in the phase plane, the linear motion (e'' + 1.6 e' + e = 0) that ends at rest at
    # the overshoot -0.05, run backwards by s. (Hopkins' graphical value is 0.14; the chapter
    # states the difference, and the test does not assert it.)
    z, wd = 0.8, math.sqrt(1 - 0.8**2)

    def sat(t):
        q = 1 - math.exp(-2 * z * t)
        return 1 - 0.5 / (2 * z) * (t - q / (2 * z)), -0.5 / (2 * z) * q

    def lin(t):  # e(0) = -0.05, e'(0) = 0; t < 0 runs backwards
        ex = math.exp(-z * t)
        e = -0.05 * ex * (math.cos(wd * t) + z / wd * math.sin(wd * t))
        return e, 0.05 * ex * (1 / wd) * math.sin(wd * t)

    tau, s_back = fsolve(lambda v: np.subtract(sat(v[0]), lin(-v[1])), [2.3, 2.0], xtol=1e-14)
    assert 0 < s_back < math.pi / wd  # the overshoot is the first extremum after the dropout
    assert d == pytest.approx(sat(tau)[0], abs=1e-9)


def test_dropout_for_overshoot_rejects_unreachable_targets():
    with pytest.raises(ValueError, match="overshoot must lie between"):
        dropout_for_overshoot(hopkins(0.8), 0.5, 1.0, 0.9)
    with pytest.raises(ValueError, match="overshoot must lie between"):
        dropout_for_overshoot(hopkins(0.5), 0.5, 1.0, 0.05)  # already 0.13 uncompensated
    with pytest.raises(ValueError, match="r must"):
        dropout_for_overshoot(hopkins(0.8), 0.5, 0.0, 0.05)
    with pytest.raises(ValueError, match="level"):
        dropout_for_overshoot(hopkins(0.8), -0.5, 1.0, 0.05)


def test_oscillation_detection_reports_none_for_a_settling_loop():
    resp = simulate(hopkins(0.8), Saturation(0.5), r=1.0, t_end=20)
    with pytest.raises(ValueError, match="no steady oscillation"):
        resp.oscillation()


def test_normal_mode_of_dead_zone_relay():
    plant = control.tf([-1, 1], [1, 2, 1]) * 2.0
    osc = simulate(plant, Relay(1.0, deadzone=0.1), r=0.5, t_end=200).oscillation()
    assert osc.mode == "normal"
    assert sorted(osc.kinds) == ["minus->off", "off->minus", "off->plus", "plus->off"]
    assert osc.switching_times.size == 4
    np.testing.assert_allclose(osc.angles, osc.frequency * osc.switching_times)


def test_phase_plane_marks_and_eq10():
    resp = simulate(hopkins(1.0), HysteresisLimiter(0.5, 0.055), r=1.0, t_end=15)
    pp = phase_plane(resp, 0.5)
    np.testing.assert_allclose(pp.mark_times, 0.5 * np.arange(pp.mark_times.size))
    np.testing.assert_allclose(pp.mark_e, resp.e_at(pp.mark_times))
    e, inv = reciprocal_velocity(resp, 0.99, 0.05, num=50)
    t = np.array([resp.crossings(v, -1)[0] for v in e])
    np.testing.assert_allclose(inv, 1 / np.asarray(resp.edot_at(t)), rtol=1e-12)
    # Eq. 10: the time from e0 to the band is the area under 1/e' (here from rest).
    T = traversal_time(resp, 1.0, 0.05)
    assert T == pytest.approx(resp.crossings(0.05, -1)[0], abs=1e-9)
    with pytest.raises(ValueError, match="mark_interval"):
        phase_plane(resp, 0.0)
    with pytest.raises(ValueError, match="monotone run"):
        traversal_time(resp, 1.5, 0.05)


# ------------------------------------------------ closed-form segments and the response protocol
def _taylor_only(monkeypatch):
    """Force the generic path: Taylor flow and grid search on every segment."""
    monkeypatch.setattr(simulate_module, "closed_form", lambda *args: None)


@pytest.mark.parametrize(
    "M, b",
    [
        ([[0.0, 1.0], [-1.0, -1.0]], [0.0, 1.0]),  # complex poles, zeta 0.5
        ([[0.0, 1.0], [-1.0, -2.0]], [0.0, 1.0]),  # double pole (critical damping)
        ([[0.0, 1.0], [-1.0, -2.0000001]], [0.0, 1.0]),  # nearly double, real
        ([[0.0, 1.0], [-1.0, -1.9999999]], [0.0, 1.0]),  # nearly double, complex
        ([[0.0, 1.0], [0.0, -1.6]], [0.0, -0.5]),  # an integrator (the saturated servo)
        ([[0.0, 1.0], [-1e-9, -1.6]], [0.0, -0.5]),  # a pole next to zero
        ([[0.0, 1.0], [-0.75, -4.0]], [0.3, 1.0]),  # well separated real poles
        ([[0.2, 1.0], [-1.0, 0.1]], [0.0, 1.0]),  # unstable complex pair
    ],
)
def test_closed_form_reproduces_the_taylor_flow(M, b):
    flow = AffineFlow(M, b)
    c, x0, span = np.array([1.0, 0.0]), np.array([0.3, -0.2]), 12.0
    form = closed_form(flow, 1.0, c, x0, span)
    assert form is not None and not isinstance(form, TaylorForm)
    for tau in np.linspace(0.0, span, 37):
        y, yd = flow.output_at(x0, c, tau)
        e, ed = form.e_rate(tau)
        scale = max(1.0, abs(y))
        assert e == pytest.approx(1.0 - y, abs=1e-13 * scale)
        assert ed == pytest.approx(-yd, abs=1e-13 * max(1.0, abs(yd)))
    # the state and its rate in closed form (the response's grid) against the Taylor flow
    taus = np.linspace(0.0, span, 37)
    xs, xds = form.states(taus)
    want = flow.states(x0, taus)
    xscale = max(1.0, float(np.max(np.abs(want))))
    np.testing.assert_allclose(xs, want, rtol=0, atol=1e-13 * xscale)
    np.testing.assert_allclose(xds, flow.derivative(want), rtol=0, atol=1e-13 * xscale)
    # (e, e', e'') for Halley's method: e'' against the flow's M x' (a difference of rates)
    for tau in taus[::6]:
        e, ed, edd = form.e_derivs(tau)
        assert (e, ed) == pytest.approx(form.e_rate(tau), abs=1e-15)
        x = flow.states(x0, [tau])[0]
        assert edd == pytest.approx(-(c @ flow.M @ flow.derivative(x)), abs=1e-12)
    # turning points: e' vanishes there and changes sign on either side
    for t in form.turning_points():
        ed, edd = form.rate_accel(t)
        assert abs(ed) <= 1e-13 * max(1.0, abs(edd))
        assert form.rate_accel(t - 1e-6)[0] * form.rate_accel(t + 1e-6)[0] < 0


def test_closed_form_turning_points_are_the_damped_half_periods():
    # Linear servo zeta = 0.5 from a unit step: e' = -(1/wd) exp(-zeta t) sin(wd t).
    zeta = 0.5
    wd = math.sqrt(1 - zeta**2)
    resp = simulate(hopkins(zeta), Linear(), r=1.0, t_end=20.0)
    turns = resp.extrema()
    k = np.arange(1, turns.size + 1)
    np.testing.assert_allclose(turns, k * math.pi / wd, rtol=1e-14)
    assert turns.size == int(20.0 / (math.pi / wd))


def test_late_turning_points_keep_their_digits():
    # A well damped loop: by t = 13 the rate has decayed to ~1e-8 of its start, where the
    # Taylor flow's absolute rounding would move its zeros by ~1e-8 (the former grid search
    # did); the closed form's stay at k pi / omega.
    a1, a0, k, r = 2.87047, 2.64192, 1.38107, -1.12324
    plant = control.tf([k], [1, a1, a0])
    w = math.sqrt(a0 + k - a1 * a1 / 4)
    turns = simulate(plant, Linear(), r=r, t_end=15).extrema()
    assert turns.size == 6
    np.testing.assert_allclose(turns, np.arange(1, 7) * math.pi / w, rtol=1e-14)


def test_critically_damped_metrics_match_the_closed_form():
    # zeta = 1: e(t) = (1 + t) exp(-t) (a double pole): delay and rise from it by brentq.
    m = simulate(hopkins(1.0), Linear(), r=1.0, t_end=30.0).metrics(band=0.05)

    def e(t):
        return (1 + t) * math.exp(-t)

    t50 = brentq(lambda t: e(t) - 0.5, 0, 10, xtol=1e-15)
    t90 = brentq(lambda t: e(t) - 0.9, 0, 10, xtol=1e-15)
    t10 = brentq(lambda t: e(t) - 0.1, 0, 10, xtol=1e-15)
    t05 = brentq(lambda t: e(t) - 0.05, 0, 20, xtol=1e-15)
    assert m.delay_time == pytest.approx(t50, rel=1e-13)
    assert m.rise_time == pytest.approx(t10 - t90, rel=1e-13)
    assert m.settling_time == pytest.approx(t05, rel=1e-13)
    assert m.first_entry_time == m.settling_time
    assert m.overshoot == 0.0 and m.peak_time is None


@pytest.mark.parametrize("zeta", [0.5, 0.8, 1.0])
@pytest.mark.parametrize("e0", [1.0, 0.6, -0.8])
def test_closed_form_metrics_agree_with_the_generic_search(zeta, e0, monkeypatch):
    """The closed-form pieces against the Taylor flow with a grid search (the former method)."""
    d = {0.8: 0.14, 1.0: 0.055, 0.5: 0.215}[zeta]
    for el in (Saturation(0.5), HysteresisLimiter(0.5, d), Linear()):
        fast = simulate(hopkins(zeta), el, r=e0, t_end=20.0)
        got = fast.metrics(0.05)
        cross = fast.crossings(0.3 * e0)
        with monkeypatch.context() as mp:
            _taylor_only(mp)
            slow = simulate(hopkins(zeta), el, r=e0, t_end=20.0)
            ref = slow.metrics(0.05)
            ref_cross = slow.crossings(0.3 * e0)
        for name in ("delay_time", "rise_time", "settling_time", "first_entry_time"):
            assert getattr(got, name) == pytest.approx(getattr(ref, name), abs=1e-12), name
        assert got.overshoot == pytest.approx(ref.overshoot, abs=1e-14)
        assert (got.peak_time is None) == (ref.peak_time is None)
        np.testing.assert_allclose(cross, ref_cross, atol=1e-12)


def test_third_order_loops_use_the_generic_search():
    plant = control.tf([0.56], [1, 3.3, 2.52, 0])
    resp = simulate(plant, Saturation(0.5), r=1.0, t_end=30.0)
    m = resp.metrics(0.05)
    for t, level in ((m.delay_time, 0.5), (m.settling_time, None)):
        e = resp.e_at(np.array([t]))[0]  # the grid's Taylor evaluation
        target = 0.5 if level else math.copysign(0.05, e)
        assert e == pytest.approx(target, abs=1e-12)
    turns = resp.extrema()
    assert np.all(np.abs(resp.edot_at(turns)) < 1e-12)


def test_scalar_and_grid_evaluation_agree():
    resp = simulate(hopkins(0.5), HysteresisLimiter(0.5, 0.215), r=1.0, t_end=20.0)
    t = np.linspace(0, 20, 57)
    np.testing.assert_allclose([resp.e_at(float(s)) for s in t], resp.e_at(t), atol=1e-14)
    np.testing.assert_allclose([resp.edot_at(float(s)) for s in t], resp.edot_at(t), atol=1e-14)
    with pytest.raises(ValueError, match="t must lie"):
        resp.e_at(21.0)


def test_no_overshoot_has_no_peak_time():
    # A first-order loop approaches its final value monotonically: a crossing of e_final at
    # rounding level must not report a peak.
    m = simulate(control.tf([1.5], [1, 0.7]), Saturation(0.4), r=1.3, t_end=40).metrics()
    assert m.overshoot == 0.0 and m.peak_time is None


def test_every_response_class_has_the_protocol():
    resp = simulate(hopkins(0.8), Saturation(0.5), r=1.0, t_end=20.0)
    chain = ChainedResponse([resp], [0.0], 1.0)
    opt = time_optimal(hopkins(1.0), 0.5, 1.0)
    for obj in (resp, chain, opt):
        assert isinstance(obj, ResponseLike) and isinstance(obj, ResponseBase)
        np.testing.assert_array_equal(obj.extrema(), obj.crossings_of_rate(0.0))
    assert chain.metrics() == resp.metrics()
    assert issubclass(CircuitResponse, ResponseBase)


@pytest.mark.parametrize("e0", [1.0, 0.8])
def test_a_peak_on_the_band_edge_stays_within(e0):
    # The exact dropout for an overshoot equal to the band puts the peak on the band edge;
    # computed, it lies a rounding error to either side: the servo has settled before it.
    plant = hopkins(1.0)
    d = dropout_for_overshoot(plant, 0.5, e0, 0.05)
    resp = simulate(plant, HysteresisLimiter(0.5, d), r=e0, t_end=25.0)
    m = resp.metrics(0.05)
    assert m.overshoot == pytest.approx(0.05, abs=1e-12)
    assert m.settling_time == m.first_entry_time < m.peak_time
    # a real excursion past the band still counts: a band just below the peak
    m2 = resp.metrics(0.05 - 1e-9)
    assert m2.settling_time > m2.peak_time


def test_windowed_extrema_read_only_their_segments_and_match_the_full_build():
    """Turning points in a window (what detect_oscillation asks for) build only the segments
    that can hold them, and are those of the whole response filtered to the window, to the
    bit; an independent check: e' vanishes there (third order: the Taylor flow's search)."""
    plant = control.tf([1], [1, 3, 3, 1])
    resp = simulate(plant, Relay(1.0, hysteresis=0.2), r=0.0, t_end=60.0, x0=[0.0, 0.0, 0.5])
    assert len(resp.segments) > 20
    t0, t1 = resp.events[-5].time, resp.events[-2].time
    got = resp.extrema(after=t0, before=t1)
    built = [k for k, rows in enumerate(resp._pieces()._rows) if rows is not None]
    assert len(built) <= 6, built  # the window's segments and a neighbour on each side
    full = simulate(plant, Relay(1.0, hysteresis=0.2), r=0.0, t_end=60.0, x0=[0.0, 0.0, 0.5])
    every = full.extrema(after=0.0)
    np.testing.assert_array_equal(got, every[(every > t0) & (every <= t1)])
    assert got.size >= 3
    assert np.all(np.abs(resp.edot_at(got)) < 1e-12)
    osc_lazy = resp.oscillation()
    osc_full = full.oscillation()
    assert osc_lazy.amplitude == osc_full.amplitude and osc_lazy.period == osc_full.period


def test_output_fn_and_state_are_output_at_and_states_to_the_bit():
    """The per-segment fast paths (a closure over x0 and c; a one-offset state) against the
    general ones, on a balanced stiff flow and a plain one, near and far anchors."""
    rng = np.random.default_rng(7)
    stiff = np.diag(-np.logspace(0, 4, 4)) + np.diag(np.ones(3), 1)
    plain = np.array([[0.0, 1.0], [-1.0, -0.4]])
    for M in (stiff, plain):
        n = M.shape[0]
        flow = AffineFlow(M, np.ones(n))
        x0, c = rng.standard_normal(n), rng.standard_normal(n)
        at = flow.output_fn(x0, c)
        for tau in (0.0, 0.3 * flow.H, 5.5 * flow.H, 63.9 * flow.H, 200.0 * flow.H, 3.7):
            assert at(tau) == flow.output_at(x0, c, tau)
            np.testing.assert_array_equal(flow.state(x0, tau), flow.states(x0, [tau])[0])
    with pytest.raises(ValueError, match="tau must be >= 0"):
        flow.state(x0, -1.0)


@pytest.mark.parametrize("ulps", [-3, -1, 0, 1, 3])
def test_overshoot_on_the_band_edge_to_the_last_digit_is_within_the_band(ulps):
    # The band equal to the first overshoot (to a few ulps): the peak touches the edge, which
    # is within the band; the settling time is the first entry, however the touch's crossings
    # fall (one crossing at the turning point itself, or two an ulp apart on one side of it).
    resp = simulate(hopkins(0.5), Linear(), r=1.0, t_end=20.0)
    tp = float(resp.extrema()[0])
    band = abs(float(resp.e_at(tp)) - resp.final_error())
    for _ in range(abs(ulps)):
        band = math.nextafter(band, math.inf if ulps > 0 else -math.inf)
    m = resp.metrics(band)
    t_in = brentq(lambda t: e_lin(t, 0.5) - band, 0.5, tp, xtol=1e-15)
    assert m.first_entry_time == pytest.approx(t_in, abs=1e-12)
    assert m.settling_time == m.first_entry_time
    assert m.overshoot == pytest.approx(band, abs=1e-15)


def test_first_nonnegative_with_second_derivative_matches_newton():
    from nlservo._segment_form import first_nonnegative

    # s = exp(-t) (cos 2t + sin 2t / 2) - 0.3 on its first falling stretch, negated
    def s3(t):
        ex, c, si = math.exp(-t), math.cos(2 * t), math.sin(2 * t)
        e = ex * (c + 0.5 * si)
        ed = ex * (-2.5 * si)
        edd = ex * (2.5 * si - 5.0 * c)
        return 0.3 - e, -ed, -edd

    newton = first_nonnegative(lambda t: s3(t)[:2], 0.0, 1.5, 1.2)
    halley = first_nonnegative(s3, 0.0, 1.5, 1.2)
    ref = brentq(lambda t: s3(t)[0], 0.0, 1.5, xtol=1e-16)
    assert halley == pytest.approx(ref, abs=4e-16)
    assert halley == pytest.approx(newton, abs=4e-16)
    assert s3(halley)[0] >= 0.0 or s3(math.nextafter(halley, 2.0))[0] >= 0.0


@pytest.mark.parametrize("zeta", [0.5, 1.0])
def test_first_crossing_is_the_first_of_the_crossings(zeta):
    d = {1.0: 0.055, 0.5: 0.215}[zeta]
    for el in (Saturation(0.5), HysteresisLimiter(0.5, d), Linear()):
        resp = simulate(hopkins(zeta), el, r=1.0, t_end=20.0)
        for level in (0.9, 0.5, 0.1, 0.0, -0.05, 0.05, -2.0):
            for direction in (-1, 1):
                every = resp.crossings(level, direction)
                first = resp.first_crossing(level, direction)
                assert (first is None) == (every.size == 0)
                if first is not None:
                    assert first == every[0]
    with pytest.raises(ValueError, match="direction"):
        resp.first_crossing(0.5, 0)


def test_turning_points_with_known_bracket_signs_are_those_of_the_sign_check():
    # Complex poles: a turning point's full bracket t_k -+ pi/(2 w) has e' = -+(-1)^k R E at
    # its ends, so the sign evaluation there is skipped; the roots must be those found with it.
    from nlservo._segment_form import sign_change_root

    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(300):
        zeta, wn = rng.uniform(0.01, 0.99), rng.uniform(0.1, 5.0)
        flow = AffineFlow([[0.0, 1.0], [-wn * wn, -2 * zeta * wn]], rng.normal(size=2))
        form = closed_form(flow, 1.0, rng.normal(size=2), rng.normal(size=2), rng.uniform(1, 60))
        if form is None or form.k2 >= 0:
            continue
        want = []
        for guess, lo, hi in form._candidates():
            t = sign_change_root(form.rate_accel, lo, hi, guess) if hi > lo else None
            if t is not None and 0.0 < t < form.span and (not want or t > want[-1]):
                want.append(t)
        assert form.turning_points() == want
        checked += len(want)
    assert checked > 1000
