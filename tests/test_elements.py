"""Elements: describing functions against closed forms and python-control, state machines."""

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nlservo import HysteresisLimiter, Linear, Relay, Saturation

ELEMENTS = [
    Saturation(0.5),
    Saturation(0.5, slope=2.0),
    HysteresisLimiter(0.5, 0.14),
    HysteresisLimiter(0.5, 0.055),
    Relay(1.0),
    Relay(1.0, hysteresis=0.3),
    Relay(1.0, deadzone=0.4),
    Relay(2.0, hysteresis=0.2, deadzone=0.5),
    Linear(1.5),
]


@pytest.mark.parametrize("element", ELEMENTS, ids=repr)
@pytest.mark.parametrize("A", [0.32, 0.75, 1.5, 4.0])
def test_describing_function_matches_numerical_fallback(element, A):
    # python-control's numerical describing function calls the stateful __call__ along a
    # sinusoid; with many points it converges to the closed form like 1/num_points.
    element.reset()
    numerical = control.describing_function(element, A, num_points=20000, try_method=False)
    analytic = element.describing_function(A)
    scale = max(1.0, abs(analytic))
    assert abs(numerical - analytic) < 2e-3 * scale


@pytest.mark.parametrize("A", [0.2, 0.5, 0.9, 2.0, 10.0])
def test_saturation_matches_python_control_closed_form(A):
    ours = Saturation(0.5).describing_function(A)
    theirs = control.saturation_nonlinearity(0.5).describing_function(A)
    assert ours == pytest.approx(theirs, abs=1e-14)


@pytest.mark.parametrize("A", [0.5, 1.0, 3.0])
def test_relay_hysteresis_matches_python_control(A):
    ours = Relay(1.5, hysteresis=0.4).describing_function(A)
    theirs = control.relay_hysteresis_nonlinearity(1.5, 0.4).describing_function(A)
    assert ours == pytest.approx(theirs, abs=1e-14)


def test_relay_critical_locus_is_ito_appendix_I():
    # Ito App. I(1a): C = -(pi/4h) (sqrt(A^2 - delta^2) + j delta) for the symmetric case.
    h, d, A = 1.3, 0.4, 1.7
    C = Relay(h, hysteresis=d).critical_locus(A)
    assert C == pytest.approx(-(math.pi / (4 * h)) * complex(math.sqrt(A * A - d * d), d))
    # Dead zone: N = 4h sqrt(1 - d^2/A^2) / (pi A), real.
    C = Relay(h, deadzone=d).critical_locus(A)
    assert C == pytest.approx(-math.pi * A / (4 * h * math.sqrt(1 - (d / A) ** 2)))


def test_hysteresis_limiter_df_hand_derived_limits():
    hl = HysteresisLimiter(0.5, 0.14)
    assert hl.describing_function(0.4) == 1.0  # never saturates
    # Large amplitude: approaches the relay 4 S2/(pi A); the lag -(S2 - S1)^2/(pi A^2).
    A = 1e4
    N = hl.describing_function(A)
    assert N.real == pytest.approx(4 * 0.5 / (math.pi * A), rel=1e-4)
    assert N.imag == pytest.approx(-((0.5 - 0.14) ** 2) / (math.pi * A * A), rel=1e-12)
    # Dropout -> level: the limiter becomes the plain saturation.
    near = HysteresisLimiter(0.5, 0.5 - 1e-10).describing_function(1.3)
    assert near == pytest.approx(Saturation(0.5).describing_function(1.3), abs=1e-8)


def test_critical_locus_undefined_below_switching_level():
    with pytest.raises(ValueError, match="critical locus undefined"):
        Relay(1.0, deadzone=0.5).critical_locus(0.3)


def test_python_control_describing_function_response_finds_relay_limit_cycle():
    # Relay with hysteresis around K(1 - s)/(1 + s)^2: the DF predicts an intersection.
    plant = control.tf([-1, 1], [1, 2, 1]) * 2.0
    relay = Relay(1.0, hysteresis=0.1)
    resp = control.describing_function_response(
        plant, relay, np.linspace(0.11, 5, 200), omega=np.logspace(-2, 2, 2000)
    )
    assert len(resp.intersections) >= 1
    A, w = resp.intersections[0]
    N = relay.describing_function(A)
    G = complex(plant(1j * w))
    assert abs(1 + G * N) < 1e-4


@st.composite
def sequences(draw):
    n = draw(st.integers(1, 200))
    return np.array(draw(st.lists(st.floats(-3, 3), min_size=n, max_size=n)))


@pytest.mark.parametrize("element", ELEMENTS, ids=repr)
@given(e=sequences())
@settings(max_examples=40, deadline=None)
def test_vectorised_output_equals_loop(element, e):
    names = list(element.branches)
    code0 = names.index(element.initial_branch(float(e[0])))
    fast = element._state_sequence(e, code0)
    slow = element._state_sequence_loop(e, code0)
    if element._isstatic():  # a memoryless map: only the output is defined on a corner
        gains = np.array([element.branches[n].gain for n in names])
        offsets = np.array([element.branches[n].offset for n in names])
        assert np.allclose(gains[fast] * e + offsets[fast], gains[slow] * e + offsets[slow])
    else:
        assert np.array_equal(fast, slow)
    element.reset()
    scalar = [element(x) for x in e]
    u, _ = element.output(e)
    assert np.array_equal(u, np.array(scalar))


@pytest.mark.parametrize("element", ELEMENTS, ids=repr)
def test_scalar_call_takes_the_reference_steps_on_and_across_thresholds(element):
    # __call__ reads a table of the branches built on first use; the reference is _advance
    # on the element's own transitions. Inputs on every threshold exactly, just off it, and
    # jumps across several thresholds at once (a dead-zone relay from -h to +h).
    levels = sorted({tr.threshold for b in element.branches for tr in element.transitions(b)})
    e = [0.0]
    for v in [*levels, 0.0, *levels[::-1]]:
        e += [v, np.nextafter(v, 10.0), np.nextafter(v, -10.0), 3.0, v, -3.0, v]
    for start in (0.0, 3.0, -3.0):
        element.reset()
        state = element.initial_branch(start)
        for x in [start, *e]:
            state = element._advance(state, float(x))
            b = element.branches[state]
            assert element(x) == b.gain * x + b.offset
            assert element._state == state


def test_hysteresis_limiter_sequence_holds_until_dropout():
    u, br = HysteresisLimiter(0.5, 0.12).output([0.2, 0.55, 0.3, 0.13, 0.11, 0.3, -0.6, -0.2])
    assert u.tolist() == [0.2, 0.5, 0.5, 0.5, 0.11, 0.3, -0.5, -0.5]
    assert br.tolist()[-1] == "lower"


def test_relay_with_deadzone_and_hysteresis_sequence():
    relay = Relay(1.0, hysteresis=0.1, deadzone=0.5)  # on at 0.6, off at 0.4
    u, _ = relay.output([0.0, 0.55, 0.65, 0.45, 0.35, -0.65, -0.45, -0.3])
    assert u.tolist() == [0.0, 0.0, 1.0, 1.0, 0.0, -1.0, -1.0, 0.0]


@pytest.mark.parametrize(
    "factory, match",
    [
        (lambda: Saturation(0.0), "level"),
        (lambda: Saturation(-1.0), "level"),
        (lambda: Saturation(1.0, slope=0.0), "slope"),
        (lambda: Saturation(float("nan")), "level"),
        (lambda: HysteresisLimiter(0.5, 0.5), "dropout"),
        (lambda: HysteresisLimiter(0.5, 0.0), "dropout"),
        (lambda: HysteresisLimiter(0.5, 0.7), "dropout"),
        (lambda: Relay(0.0), "h"),
        (lambda: Relay(1.0, hysteresis=-0.1), "hysteresis"),
        (lambda: Relay(1.0, deadzone=-0.1), "deadzone"),
        (lambda: Relay(1.0, hysteresis=0.6, deadzone=0.5), "hysteresis"),
        (lambda: Linear(float("inf")), "gain"),
    ],
)
def test_bad_parameters(factory, match):
    with pytest.raises(ValueError, match=match):
        factory()


def test_bad_amplitude_and_branch():
    with pytest.raises(ValueError, match="amplitude"):
        Saturation(0.5).describing_function(-1.0)
    with pytest.raises(ValueError, match="branch"):
        Saturation(0.5).transitions("nowhere")
    with pytest.raises(ValueError, match="inconsistent"):
        Saturation(0.5).check_branch("linear", 0.9)
    with pytest.raises(ValueError, match="finite"):
        Saturation(0.5).output([0.1, float("nan")])


def test_check_branch_tolerance_accepts_rounding_only():
    sat = Saturation(1.0)
    with pytest.raises(ValueError, match="inconsistent"):
        sat.check_branch("linear", 1.0 + 2e-16)
    sat.check_branch("linear", 1.0 + 2e-16, tol=1e-12)
    with pytest.raises(ValueError, match="inconsistent"):
        sat.check_branch("linear", 1.0 + 1e-9, tol=1e-12)
