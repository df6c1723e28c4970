"""The describing-function search: every intersection python-control finds, found on arrays.

``_df_intersections`` tests every pair of segments of the Nyquist curve and the -1/N locus
with python-control's own arithmetic, in its order, and refines each crossing as it does; the
answer must be python-control's ``describing_function_response(..., refine=True)``, bit for
bit, including several intersections and an integrator plant (indented Nyquist contour).
"""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest

from nlservo import Backlash, Relay, Saturation
from nlservo._lti import as_state_space
from nlservo._oscillation import _df_amplitudes, _df_intersections, _gain_curve

_S = control.tf("s")
_H_MULTIPLE = 4 * control.tf(*control.pade(5, 4)) / (_S**3 + 2 * _S**2 + 2 * _S + 1)
_G2 = control.tf([-1.0, 1.0], [1.0, 2.0, 1.0])

CASES = [
    (control.tf([4.0], [1.0, 3.0, 3.0, 1.0]), Relay(1.0, deadzone=0.3), 2),
    (_H_MULTIPLE, Saturation(1.0), 2),
    (_G2, Relay(1.0, hysteresis=0.1), 1),
    (3 * _G2, Saturation(1.0), 1),
    (_G2, Relay(1.0, deadzone=0.325), 0),  # the dead zone too wide: no intersection
    (control.tf([2.0], [1, 1, 1, 0]), Backlash(0.2), 1),  # a pole at s = 0
]


@pytest.mark.parametrize(("plant", "element", "count"), CASES)
def test_same_intersections_as_python_control(plant, element, count):
    omega = np.geomspace(1e-3, 1e3, 800)
    G = _gain_curve(as_state_space(plant), omega)
    a_min, a_max = _df_amplitudes(element, float(np.max(np.abs(G))))
    amp = np.geomspace(a_min * (1 + 1e-9), a_max, 150)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = control.describing_function_response(
            plant, element, amp, omega=omega, refine=True, warn_nyquist=False
        ).intersections
        got = _df_intersections(plant, element, amp, omega)
    assert got == list(ref or [])
    assert len(got) == count
