"""Property: along any exact response, the output lies on the element's characteristic, for the
elements a user brings (drawn characteristics, a hysteresis of two, backlash), from starts on and
near their switching levels."""

import warnings

import control
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nlservo import (
    Backlash,
    ChatteringError,
    Hysteresis,
    PiecewiseLinear,
    SwitchLimitError,
    simulate,
)

_ELEMENTS = [
    PiecewiseLinear([-1.0, -0.2, 0.2, 1.0], [-0.8, 0.0, 0.0, 0.8]),  # saturation + dead zone
    PiecewiseLinear([0.0, 0.0], [-0.5, 0.5], outer_slopes=(1.0, 1.0)),  # preloaded spring
    PiecewiseLinear([-0.3, 0.3], [-0.3, 0.3], outer_slopes=(2.5, 2.5)),  # gain change
    Hysteresis(
        PiecewiseLinear([0.0], [-1.0], outer_slopes=(0.2, 0.2)),
        PiecewiseLinear([0.0], [1.0], outer_slopes=(0.2, 0.2)),
        rise=0.3,
        fall=-0.1,
    ),
    Backlash(0.2),
    Backlash(0.5, slope=2.0),
]


def _levels(element):
    if isinstance(element, Backlash):
        return [element.half]
    return list(element.switching_levels())


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    poles=st.lists(st.floats(0.2, 4.0), min_size=1, max_size=3),
    integrator=st.booleans(),
    gain=st.floats(0.3, 4.0),
    el=st.sampled_from(range(len(_ELEMENTS))),
    level=st.integers(0, 5),
    offset=st.sampled_from([0.0, 1e-13, -1e-13, 1e-9, -1e-6]),
)
def test_output_on_the_characteristic(poles, integrator, gain, el, level, offset):
    element = _ELEMENTS[el]
    den = np.poly([-p for p in poles] + ([0.0] if integrator else []))
    plant = control.tf([gain], den)
    lv = _levels(element)
    thr = [0.0, *lv, *[-v for v in lv]][level % (1 + 2 * len(lv))]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            resp = simulate(plant, element, r=thr + offset, t_end=12.0, max_switches=3000)
        except (ChatteringError, SwitchLimitError):
            return  # said so, not silently wrong
    for seg in resp.segments:
        if seg.t1 <= seg.t0:
            continue
        ts = np.linspace(seg.t0, seg.t1, 25)[1:-1]
        e = resp._loop.e(seg.states(ts), seg.branch)
        tol = 1e-9 * max(1.0, float(np.max(np.abs(e))))
        for ek in e:
            element.check_branch(seg.branch, float(ek), tol=tol)
        if seg.branch in ("up", "down"):  # engaged only while pushing that way
            ed = resp._loop.edot(seg.flow, seg.states(ts), seg.branch)
            sign = 1.0 if seg.branch == "up" else -1.0
            assert np.all(sign * ed >= -1e-9 * max(1.0, float(np.max(np.abs(ed))))), seg.branch
    if isinstance(element, Backlash):  # never outside the play
        assert np.all(np.abs(resp.e - resp.u / element.slope) <= element.half + 1e-9)
