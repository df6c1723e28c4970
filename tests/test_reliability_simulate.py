"""Issue 14, items 2 and 6: a start on a switching surface, and a diverging loop."""

import warnings

import control
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nlservo import (
    ChatteringError,
    DivergenceError,
    HysteresisLimiter,
    Relay,
    Saturation,
    SwitchLimitError,
    simulate,
)
from nlservo._lti import as_state_space


@pytest.mark.parametrize("plant", [control.tf([1], [1, 3, 3, 1]), control.tf([1], [1, 1, 0])])
def test_relay_from_rest_on_its_threshold_is_a_filippov_equilibrium(plant):
    # Old main kept u = +h while e ran away (e(20) = -1, e(200) = -199).
    with pytest.raises(ChatteringError, match="Filippov"):
        simulate(plant, Relay(1.0), r=0.0, t_end=20)


def test_relay_a_hair_off_its_threshold_switches():
    # r = 1e-12 is not r = 0: e crosses zero at t ~ (6e-12)^(1/3) and the relay switches.
    resp = simulate(control.tf([1], [1, 3, 3, 1]), Relay(1.0), r=1e-12, t_end=20)
    assert resp.events and resp.events[0].time < 1e-3
    _assert_u_is_element_output(resp)
    with pytest.raises(ChatteringError, match="chattering"):
        simulate(control.tf([1], [1, 1, 0]), Relay(1.0), r=1e-12, t_end=20)


def test_saturation_starting_on_its_corner_with_zero_rate():
    # e(0) = corner, e'(0) = 0, e''(0) > 0 on the linear branch: it saturates at once.
    plant = control.tf([1], [1, 1, 0])
    resp = simulate(plant, Saturation(0.5), r=-0.5, t_end=5, x0=[0.0, 1.0 / -1.0])
    _assert_u_is_element_output(resp)


def _assert_u_is_element_output(resp, tol=1e-9):
    el = resp.element
    for seg in resp.segments:
        if seg.t1 <= seg.t0:
            continue
        ts = np.linspace(seg.t0, seg.t1, 41)[1:-1]
        e = resp._loop.e(seg.states(ts), seg.branch)
        scale = tol * max(1.0, float(np.max(np.abs(e))))
        for ek in e:
            el.check_branch(seg.branch, float(ek), tol=scale)


_ELEMENTS = [
    Relay(1.0),
    Relay(1.0, hysteresis=0.1),
    Relay(1.0, deadzone=0.2),
    Relay(1.0, hysteresis=0.05, deadzone=0.2),
    Saturation(0.5),
    Saturation(1.0, slope=3.0),
    HysteresisLimiter(0.5, 0.15),
]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    poles=st.lists(st.floats(0.2, 4.0), min_size=1, max_size=4),
    integrator=st.booleans(),
    zero=st.one_of(st.none(), st.floats(0.3, 5.0)),
    gain=st.floats(0.3, 5.0),
    el=st.sampled_from(range(len(_ELEMENTS))),
    level=st.integers(0, 3),
    offset=st.sampled_from([0.0, 1e-13, -1e-13, 1e-9, -1e-6]),
    x0=st.lists(st.floats(-1.0, 1.0), min_size=5, max_size=5),
)
def test_u_is_always_the_element_output_for_e(poles, integrator, zero, gain, el, level, offset, x0):
    element = _ELEMENTS[el]
    den = np.poly([-p for p in poles] + ([0.0] if integrator else []))
    num = gain * (np.array([1.0 / zero, 1.0]) if zero is not None and len(den) > 2 else np.ones(1))
    plant = control.tf(num, den)
    ss = as_state_space(plant)
    x = np.array(x0[: ss.order])
    # Put e(0) on (or a hair off) one of the element's switching levels.
    levels = sorted({abs(tr.threshold) for b in element.branches for tr in element.transitions(b)})
    thr = [0.0, *levels, *[-v for v in levels]][level % (1 + 2 * len(levels))]
    r = thr + float(ss.C @ x) + offset
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            resp = simulate(plant, element, r=r, x0=x, t_end=15.0, max_switches=3000)
        except (ChatteringError, SwitchLimitError):
            return  # a sliding mode / chattering, said so
    _assert_u_is_element_output(resp)


def test_diverging_loop_names_the_unstable_mode():
    # Old main returned e = -inf in 645 of 1002 samples with only numpy's overflow warning.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(DivergenceError, match=r"unstable mode s = 2\+0j") as info:
            simulate(control.tf([1], [1, -2]), Saturation(1.0), r=1.0, t_end=1000)
    assert info.value.branch in ("upper", "lower")
    assert info.value.eigenvalue == pytest.approx(2.0)


@pytest.mark.parametrize(
    ("plant", "element"),
    [
        (control.tf([1], [1, 0, -1]), Relay(1.0, hysteresis=0.1)),  # unstable on every branch
        (control.tf([1], [1, -1, 0]), HysteresisLimiter(0.5, 0.1)),
        (control.tf([1, 1], [1, 0, 0, -1]), Saturation(0.2)),
    ],
)
def test_diverging_loops_of_other_elements_raise(plant, element):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(DivergenceError, match="grows without bound"):
            simulate(plant, element, r=1.0, t_end=5000)


def test_a_growing_but_finite_response_is_returned():
    resp = simulate(control.tf([1], [1, -2]), Saturation(1.0), r=1.0, t_end=20)
    assert np.all(np.isfinite(resp.e)) and abs(resp.e[-1]) > 1e10
