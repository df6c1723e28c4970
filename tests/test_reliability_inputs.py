"""Issue 14, item 8: booleans refused, the switch limit has its own error, nlservo elements
inside python-control's describing_function_response over grids that reach below the first
switching level."""

import warnings

import control
import numpy as np
import pytest

from nlservo import (
    ChatteringError,
    HysteresisLimiter,
    Linear,
    Relay,
    Saturation,
    SwitchLimitError,
    oscillation,
    simulate,
)


@pytest.mark.parametrize(
    "make",
    [
        lambda: Saturation(True),
        lambda: Saturation(1.0, slope=np.True_),
        lambda: Relay(True),
        lambda: Relay(1.0, hysteresis=False),
        lambda: Relay(1.0, deadzone=True),
        lambda: HysteresisLimiter(True, 0.5),
        lambda: Linear(True),
    ],
)
def test_elements_refuse_booleans(make):
    with pytest.raises(ValueError, match="boolean"):
        make()


def test_entry_points_refuse_booleans():
    plant = control.tf([1], [1, 1, 0])
    with pytest.raises(ValueError, match="r must be .*boolean"):
        simulate(plant, Saturation(0.5), r=True, t_end=1.0)
    with pytest.raises(ValueError, match="t_end must be .*boolean"):
        simulate(plant, Saturation(0.5), r=1.0, t_end=True)
    with pytest.raises(ValueError, match="max_switches"):
        simulate(plant, Saturation(0.5), r=1.0, t_end=1.0, max_switches=True)
    with pytest.raises(ValueError, match="r must be .*boolean"):
        oscillation(plant, Relay(1.0, 0.1), r=True)
    with pytest.raises(ValueError, match="boolean"):
        Saturation(1.0).describing_function(True)


def test_switch_limit_is_not_chattering():
    # A steady relay limit cycle, run long: a legitimate run, not a sliding mode.
    with pytest.raises(SwitchLimitError, match="max_switches = 5") as info:
        simulate(control.tf([-2, 2], [1, 2, 1]), Relay(1.0, 0.2), r=0.0, t_end=100,
                 x0=[0.0, 0.1], max_switches=5)  # fmt: skip
    assert not isinstance(info.value, ChatteringError)


_S = control.tf("s")
_H_MULTIPLE = 4 * control.tf(*control.pade(5, 4)) / (_S**3 + 2 * _S**2 + 2 * _S + 1)


@pytest.mark.parametrize(
    ("ours", "theirs"),
    [
        (Relay(1.0, 0.5), control.relay_hysteresis_nonlinearity(1.0, 0.5)),
        (Relay(1.0), control.relay_hysteresis_nonlinearity(1.0, 0.0)),
        (Saturation(1.0), control.saturation_nonlinearity(1.0)),
    ],
)
def test_describing_function_response_grid_below_hysteresis(ours, theirs):
    amp = np.linspace(0.1, 10, 50)  # starts below the hysteresis (0.5)
    # The reference needs only its finite intersections: control's own element has N = NaN
    # below its switching level, so every segment of the grid with such an end gives NaN
    # candidates only (a NaN guess, which the optimiser cannot move), discarded by finite()
    # below. Its grid starts at the first amplitude with a finite N: the same finite
    # intersections, bit for bit, without refining those NaN candidates (seconds of CPU).
    # Our element gets the whole grid: it is the one under test below the hysteresis.
    first = int(np.argmax(np.isfinite(control.describing_function(theirs, amp))))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        got = control.describing_function_response(_H_MULTIPLE, ours, amp, refine=True)
        ref = control.describing_function_response(_H_MULTIPLE, theirs, amp[first:], refine=True)

    def finite(resp):
        return np.array([p for p in resp.intersections if np.all(np.isfinite(p))])

    np.testing.assert_allclose(finite(got), finite(ref), rtol=1e-6)
    assert len(finite(got)) == 2


def test_nan_amplitude_is_nan_but_critical_locus_refuses_it():
    assert np.isnan(Relay(1.0, 0.5).describing_function(float("nan")))
    with pytest.raises(ValueError, match="nan"):
        Relay(1.0, 0.5).critical_locus(float("nan"))
    with pytest.raises(ValueError, match=">= 0"):
        Relay(1.0, 0.5).describing_function(-1.0)
