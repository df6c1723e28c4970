"""Magnitude and time scaling of a patch."""

from __future__ import annotations

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nlservo import HysteresisLimiter, Relay, Saturation
from nlservo.hardware import (
    DiodeLimiter,
    RegenerativeComparator,
    scale_patch,
)


@settings(max_examples=25, deadline=None)
@given(
    zeta=st.floats(0.1, 2.0),
    beta=st.floats(1.0, 100.0),
    xm=st.tuples(st.floats(0.2, 5.0), st.floats(0.2, 5.0)),
)
def test_scale_patch_round_trip(zeta, beta, xm):
    G = control.ss([[0.0, 1.0], [0.0, -2 * zeta]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    patch = scale_patch(G, x_max=list(xm), u_max=0.5, time_scale=beta)
    assert np.all(patch.potentiometers <= 1.0 + 1e-12)
    back = patch.to_problem()
    np.testing.assert_allclose(np.asarray(back.A), np.asarray(G.A), atol=1e-12)
    np.testing.assert_allclose(np.asarray(back.B), np.asarray(G.B), atol=1e-12)
    np.testing.assert_allclose(np.asarray(back.C), np.asarray(G.C), atol=1e-12)


def test_scale_patch_rejects():
    G = control.ss([[0.0, 1.0], [0.0, -1.6]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    with pytest.raises(ValueError, match="largest gain"):
        scale_patch(G, x_max=[1.0, 0.01], u_max=0.5, time_scale=0.01)
    with pytest.raises(ValueError, match="x_max"):
        scale_patch(G, x_max=[1.0], u_max=0.5)
    with pytest.raises(ValueError, match="u_max"):
        scale_patch(G, x_max=[1.0, 1.0], u_max=0.0)


def test_ideal_elements_available():
    # the hardware models name the engine's ideal elements as their limits
    assert isinstance(DiodeLimiter(10.0).ideal(), Saturation)
    assert isinstance(RegenerativeComparator(1.0, 0.5, 1.0, 1e4).ideal(), Relay)
    assert HysteresisLimiter(0.5, 0.14).dropout == 0.14
