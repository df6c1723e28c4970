"""Issue 14, item 4: K_eq of steep elements without cancellation, against mpmath quadrature."""

import functools
import math

import mpmath as mp
import numpy as np
import pytest

from nlservo import HysteresisLimiter, Saturation, keq


def _phi(u):
    return mp.exp(-u * u / 2) / mp.sqrt(2 * mp.pi)


def _sat_ref(x):
    """sigma_z / sigma of a unit-slope limiter at x = corner / sigma, by quadrature."""
    x = mp.mpf(x)
    inner = 2 * mp.quad(lambda u: u * u * _phi(u), [0, x])
    return mp.sqrt(inner + 2 * x * x * mp.ncdf(-x))


def _compensated_ref(x1, x2):
    """Hopkins' Eq. 24 with m of Eq. 12, every integral by quadrature."""
    x1, x2 = mp.mpf(x1), mp.mpf(x2)

    def F(x):
        return mp.quad(lambda u: u * u * _phi(u), [0, x])

    m = mp.ncdf(-x2) / mp.ncdf(x1)
    R, T = 1 / (1 + m), m / (1 + m)
    return mp.sqrt(2 * (T * F(x1) + R * F(x2) + x2 * x2 * (T * mp.ncdf(-x1) + R * mp.ncdf(-x2))))


@functools.cache
def _sat_ref_cached(x: float, dps: int) -> float:
    """:func:`_sat_ref` as a float, computed once per ``(x, working precision)``: both slopes
    of the test below use the same grid of ``x`` (the slope only scales the reference)."""
    return float(_sat_ref(x))


@pytest.mark.parametrize("slope", [1.0, 1e6])
def test_steep_saturation_keq_relative_error_below_1e12(slope):
    mp.mp.dps = 40
    sat = Saturation(1.0, slope)
    worst = 0.0
    for x in np.logspace(-8, 3, 34):  # corner / sigma
        ref = slope * _sat_ref_cached(float(x), mp.mp.dps)
        worst = max(worst, abs(keq(sat, sat.corner / x) - ref) / ref)
    assert worst <= 1e-12


def test_issue_case_slope_1e6():
    # The old closed form gave 0.0018 at sigma = 93.5 and a math domain error above ~96.
    sat = Saturation(1.0, 1e6)
    mp.mp.dps = 40
    for sigma in (93.5, 96.0, 200.0, 1e5):
        ref = 1e6 * float(_sat_ref(1e-6 / sigma))
        assert math.isclose(keq(sat, sigma), ref, rel_tol=1e-12)
    assert math.isclose(keq(sat, 93.5), 0.0107, rel_tol=5e-3)


def test_compensated_keq_at_large_sigma_against_quadrature():
    # The hysteresis limiter has the same cancellation for sigma >> level (x1, x2 -> 0).
    mp.mp.dps = 40
    hl = HysteresisLimiter(0.5, 0.12)
    worst = 0.0
    for sigma in np.logspace(-2, 9, 23):
        ref = float(_compensated_ref(0.12 / sigma, 0.5 / sigma))
        worst = max(worst, abs(keq(hl, sigma) - ref) / ref)
    assert worst <= 1e-12
