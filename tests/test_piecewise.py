"""PiecewiseLinear and Hysteresis: characteristics drawn with straight lines, exact."""

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from nlservo import (
    Hysteresis,
    HysteresisLimiter,
    PiecewiseLinear,
    Relay,
    Saturation,
    simulate,
    traced_describing_function,
)


def fourier_df(el, A):
    """Independent check: the first harmonic of a static characteristic by quadrature,
    split at the angles where the input crosses a breakpoint."""
    f = lambda x: float(el.static_output(x))  # noqa: E731
    cuts = [0.0, 2 * np.pi]
    for b in el.breakpoints:
        if abs(b) < A:
            t = math.asin(b / A)
            cuts += [t % (2 * np.pi), (np.pi - t) % (2 * np.pi)]
    cuts = sorted(set(cuts))
    re = im = 0.0
    for a, b in zip(cuts, cuts[1:], strict=False):
        m = 0.5 * (a + b)
        g = el.branches[el.initial_branch(A * math.sin(m))]  # the segment on this arc
        re += quad(
            lambda t, g=g: (g.gain * A * math.sin(t) + g.offset) * math.sin(t),
            a,
            b,
            epsabs=1e-12,
            epsrel=1e-13,
        )[0]
        im += quad(
            lambda t, g=g: (g.gain * A * math.sin(t) + g.offset) * math.cos(t),
            a,
            b,
            epsabs=1e-12,
            epsrel=1e-13,
        )[0]
    del f
    return complex(re, im) / (np.pi * A)


SAT_DZ = PiecewiseLinear([-1.0, -0.2, 0.2, 1.0], [-0.8, 0.0, 0.0, 0.8])
SPRING = PiecewiseLinear([0.0, 0.0], [-0.5, 0.5], outer_slopes=(1.0, 1.0))
GAIN_CHANGE = PiecewiseLinear([-0.3, 0.3], [-0.3, 0.3], outer_slopes=(2.5, 2.5))
DZ_SLOPE = PiecewiseLinear([-0.25, 0.25], [0.0, 0.0], outer_slopes=(1.5, 1.5))
ASYM = PiecewiseLinear([-0.4, 0.1, 0.7], [-0.1, 0.2, 1.1], outer_slopes=(0.0, 0.3))


@pytest.mark.parametrize("el", [SAT_DZ, SPRING, GAIN_CHANGE, DZ_SLOPE, ASYM])
@pytest.mark.parametrize("A", [0.05, 0.25, 0.5, 1.3, 4.0])
def test_describing_function_against_fourier_integral(el, A):
    ref = fourier_df(el, A)
    assert el.describing_function(A) == pytest.approx(ref, abs=5e-12)
    assert traced_describing_function(el, A) == pytest.approx(ref, abs=5e-12)


@pytest.mark.parametrize(
    "el",
    [
        Saturation(0.5),
        Saturation(0.4, slope=2.0),
        Relay(1.0),
        Relay(1.0, hysteresis=0.3),
        Relay(0.7, deadzone=0.4),
        Relay(1.0, hysteresis=0.1, deadzone=0.4),
        HysteresisLimiter(0.5, 0.14),
    ],
)
@pytest.mark.parametrize("A", [0.2, 0.45, 0.6, 1.0, 3.0])
def test_traced_df_equals_each_elements_closed_form(el, A):
    assert traced_describing_function(el, A) == pytest.approx(el.describing_function(A), abs=1e-13)


def test_reproduces_saturation_and_dead_zone_relay():
    sat = PiecewiseLinear([-0.5, 0.5], [-0.5, 0.5])
    dz = PiecewiseLinear([-0.4, -0.4, 0.4, 0.4], [-0.7, 0.0, 0.0, 0.7])
    for A in (0.3, 0.5, 0.9, 2.0):
        assert sat.describing_function(A) == pytest.approx(
            Saturation(0.5).describing_function(A), abs=1e-15
        )
        assert dz.describing_function(A) == pytest.approx(
            Relay(0.7, deadzone=0.4).describing_function(A), abs=1e-15
        )
    for s in (0.1, 0.5, 1.0, 3.0):
        from nlservo import keq

        assert sat.keq(s) == pytest.approx(keq(Saturation(0.5), s), rel=1e-13)
    plant = control.tf([1], [1, 1.6, 0])
    a = simulate(plant, sat, r=1.0, t_end=15)
    b = simulate(plant, Saturation(0.5), r=1.0, t_end=15)
    np.testing.assert_allclose(a.e, b.e, atol=1e-12)
    np.testing.assert_allclose(a.u, b.u, atol=1e-12)
    plant2 = control.tf([-1, 1], [1, 2, 1])
    a = simulate(plant2, dz, r=0.9, t_end=30)
    b = simulate(plant2, Relay(0.7, deadzone=0.4), r=0.9, t_end=30)
    np.testing.assert_allclose(a.e, b.e, atol=1e-10)
    np.testing.assert_allclose(a.u, b.u, atol=1e-12)


def test_hysteresis_reproduces_relay_with_hysteresis():
    h, d = 1.0, 0.2
    el = Hysteresis(PiecewiseLinear([0], [-h]), PiecewiseLinear([0], [h]), rise=d, fall=-d)
    ref = Relay(h, hysteresis=d)
    for A in (0.1, 0.25, 0.5, 2.0):
        assert el.describing_function(A) == pytest.approx(ref.describing_function(A), abs=1e-15)
    plant = control.tf([1], [1, 1])
    grid = np.linspace(0, 10, 501)
    assert sorted(el.branches) == ["lower:s0", "upper:s0"]  # the no-op breakpoint merged
    a = simulate(plant, el, r=0.0, x0=[0.05], t=grid, branch0="upper:s0")
    b = simulate(plant, ref, r=0.0, x0=[0.05], t=grid, branch0="plus")
    np.testing.assert_allclose(a.e, b.e, atol=1e-12)


def test_hysteresis_df_against_a_sampled_loop_of_the_element():
    # Sloped Schmitt trigger: the traced closed form against the element's own stateful
    # output on a finely sampled sinusoid (an independent, slower path).
    el = Hysteresis(
        PiecewiseLinear([0.0], [-1.0], outer_slopes=(0.2, 0.2)),
        PiecewiseLinear([0.0], [1.0], outer_slopes=(0.2, 0.2)),
        rise=0.3,
        fall=-0.1,
    )
    A, n = 0.8, 400_000
    t = np.linspace(-np.pi / 2, 3.5 * np.pi, 2 * n + 1)
    u, _ = el.output(A * np.sin(t))
    last = t >= 1.5 * np.pi
    w = np.exp(1j * t[last])
    N = np.trapezoid(u[last] * (np.sin(t[last]) + 1j * np.cos(t[last])), t[last]) / (np.pi * A)
    assert el.describing_function(A) == pytest.approx(N, abs=2e-5)
    assert el.describing_function(A).imag < 0  # positive hysteresis lags
    del w


@st.composite
def _hysteresis_and_inputs(draw):
    """A hysteresis of two drawn characteristics (jumps, kinks), with inputs that land on its
    edges and switching levels exactly as often as between them."""
    grid = st.sampled_from([-1.0, -0.6, -0.3, -0.1, 0.0, 0.2, 0.3, 0.5, 0.8])

    def drawn():
        bps = sorted(draw(st.lists(grid, min_size=1, max_size=5)))
        bps = [b for i, b in enumerate(bps) if i < 2 or b != bps[i - 2]]  # at most twice
        vals = draw(st.lists(st.floats(-2, 2), min_size=len(bps), max_size=len(bps)))
        slopes = draw(st.tuples(st.sampled_from([0.0, 0.5]), st.sampled_from([0.0, 1.5])))
        return PiecewiseLinear(bps, vals, outer_slopes=slopes)

    lower, upper = drawn(), drawn()
    fall, rise = sorted(draw(st.lists(grid, min_size=2, max_size=2, unique=True)))
    el = Hysteresis(
        lower, upper, rise=rise, fall=fall, initial=draw(st.sampled_from(["lower", "upper"]))
    )
    levels = [*lower.breakpoints, *upper.breakpoints, rise, fall]
    sample = st.one_of(st.sampled_from(levels), st.floats(-1.5, 1.5))
    e = np.array(draw(st.lists(sample, min_size=1, max_size=60)))
    code0 = draw(st.integers(0, len(el.branches) - 1))
    return el, e, code0


@settings(max_examples=150, deadline=None)
@given(case=_hysteresis_and_inputs())
def test_hysteresis_vectorised_states_equal_the_loop(case):
    el, e, code0 = case
    np.testing.assert_array_equal(el._state_sequence(e, code0), el._state_sequence_loop(e, code0))
    names = list(el.branches)
    start = names.index(el.initial_branch(float(e[0])))  # from rest, as output() starts
    np.testing.assert_array_equal(el._state_sequence(e, start), el._state_sequence_loop(e, start))


def test_keq_against_quadrature():
    for el in (SAT_DZ, SPRING, GAIN_CHANGE, ASYM):
        for s in (0.05, 0.5, 2.0):
            cuts = [-np.inf, *sorted(set(el.breakpoints)), np.inf]
            ref = 0.0
            for a, b in zip(cuts, cuts[1:], strict=False):
                mid = a + 1 if math.isinf(b) else b - 1 if math.isinf(a) else 0.5 * (a + b)
                g = el.branches[el.initial_branch(mid)]
                ref += quad(
                    lambda x, g=g, s=s: (
                        (g.gain * x + g.offset) ** 2 * math.exp(-0.5 * (x / s) ** 2)
                    ),
                    a,
                    b,
                    epsabs=1e-15,
                    epsrel=1e-13,
                )[0]
            ref /= s * math.sqrt(2 * math.pi)
            assert el.keq(s) == pytest.approx(math.sqrt(ref) / s, rel=1e-10)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-2, 2), min_size=1, max_size=5),
    st.lists(st.floats(-2, 2), min_size=5, max_size=5),
    st.floats(-2, 2),
    st.floats(-2, 2),
    st.lists(st.floats(-4, 4), min_size=1, max_size=40),
)
def test_output_lies_on_the_characteristic(bps, vals, sl, sr, e):
    bps = sorted(set(round(b, 3) for b in bps))
    el = PiecewiseLinear(bps, vals[: len(bps)], outer_slopes=(sl, sr))
    u, branch = el.output(np.array(e))
    np.testing.assert_allclose(u, el.static_output(np.array(e)), atol=1e-12)
    for k, x in enumerate(e):  # the branch is the segment that holds the sample
        el.check_branch(branch[k], x, tol=1e-12)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"breakpoints": [0, 1], "values": [0]}, "one entry per breakpoint"),
        ({"breakpoints": [1, 0], "values": [0, 1]}, "non-decreasing"),
        ({"breakpoints": [0, 0, 0], "values": [0, 1, 2]}, "at most twice"),
        ({"breakpoints": [], "values": []}, "at least one"),
        ({"breakpoints": [True], "values": [1.0]}, "boolean"),
        ({"breakpoints": [0.0], "values": [np.nan]}, "finite"),
        ({"breakpoints": [0.0], "values": [1.0], "outer_slopes": (1.0,)}, "pair"),
        ({"breakpoints": "ab", "values": [1.0]}, "sequence"),
    ],
)
def test_rejects(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PiecewiseLinear(**kwargs)
    with pytest.raises(ValueError, match="fall must be < rise"):
        Hysteresis(SAT_DZ, SAT_DZ, rise=0.0, fall=0.0)
    with pytest.raises(ValueError, match="lower must be a PiecewiseLinear"):
        Hysteresis(Saturation(1.0), SAT_DZ, rise=1.0, fall=0.0)
    with pytest.raises(ValueError, match="sigma"):
        SAT_DZ.keq(0.0)


def test_oscillation_accepts_piecewise_elements():
    from nlservo import Relay, oscillation

    plant = control.tf([-1, 1], [1, 2, 1])  # Ito's K(1 - sT)/(1 + sT)^2, K = T = 1
    drawn = Hysteresis(
        PiecewiseLinear([0], [-1.0]), PiecewiseLinear([0], [1.0]), rise=0.1, fall=-0.1
    )
    ours = oscillation(plant, drawn, method="describing_function")
    ref = oscillation(plant, Relay(1.0, hysteresis=0.1), method="describing_function")
    assert ours.frequency == pytest.approx(ref.frequency, rel=1e-9)
    assert ours.amplitude == pytest.approx(ref.amplitude, rel=1e-9)
    ex = oscillation(plant, drawn, r=0.0, x0=[0.05, 0.0], method="simulation")
    ex_ref = oscillation(
        plant, Relay(1.0, hysteresis=0.1), r=0.0, x0=[0.05, 0.0], method="simulation"
    )
    assert ex.frequency == pytest.approx(ex_ref.frequency, rel=1e-9)
    with pytest.raises(ValueError, match="applies to relays"):
        oscillation(plant, drawn, method="locus")


def test_keq_function_dispatches_to_the_closed_form():
    from nlservo import keq

    assert keq(SAT_DZ, 0.7) == SAT_DZ.keq(0.7)
    np.testing.assert_array_equal(keq(SAT_DZ, [0.2, 1.0]), [SAT_DZ.keq(0.2), SAT_DZ.keq(1.0)])
