"""Hopkins' quasi-linear loop with a random input (V.C, Eqs. 29-38): Eq. 35 against the H2 norm,
quadrature and Brown-Nilsson; the damping of least error (Eqs. 36-38); the operating point."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.optimize
import scipy.stats
from hypothesis import given, settings
from hypothesis import strategies as st

import nlservo
from nlservo import (
    GaussianSpectrum,
    HysteresisLimiter,
    Saturation,
    brown_nilsson_i3,
    keq,
)
from nlservo.hopkins import (
    error_spectrum,
    least_error_operating_point,
    operating_point,
    rms_error,
    zeta_least_error,
)

S1, S2 = 0.12, 0.5
HL = HysteresisLimiter(S2, S1)
SAT = Saturation(S2)


def test_rms_error_eq35_against_h2_norm_and_quadrature():
    for z in (0.1, 0.5, 1.0, 1.3, 4.0):
        for k in (0.0, 0.2, 0.6, 1.0, 3.0):
            closed = rms_error(k, z)
            bn = rms_error(k, z, method="brown_nilsson")
            quad = rms_error(k, z, method="quadrature")
            assert bn == pytest.approx(closed, rel=1e-12)
            assert quad == pytest.approx(closed, rel=1e-8)
            if k > 0:  # Eq. 30 is |1/(1 + j w)|^2: sigma_E is the H2 norm of (E/R)/(s + 1)
                h = control.tf([1, 2 * z, 0], [1, 2 * z, k]) * control.tf([1], [1, 1])
                assert control.norm(h, 2) == pytest.approx(closed, rel=1e-9)
            # Eq. 35 as printed
            printed = (k + 2 * z * (1 + 2 * z)) / (4 * z * (1 + 2 * z + k))
            assert closed**2 == pytest.approx(printed, rel=1e-14)


@settings(max_examples=60, deadline=None)
@given(
    k=st.floats(0.0, 5.0),
    z=st.floats(0.05, 10.0),
    w=st.floats(0.2, 5.0),
    s=st.floats(0.1, 3.0),
)
def test_rms_error_general_first_order_input(k, z, w, s):
    sp = GaussianSpectrum("first_order", w, s)
    closed = rms_error(k, z, input=sp)
    assert rms_error(k, z, input=sp, method="brown_nilsson") == pytest.approx(closed, rel=1e-10)
    if k > 1e-3:  # (python-control's norm is unreliable for a nearly marginal loop)
        g = math.sqrt(2 * s * s * w)
        h = control.tf([1, 2 * z, 0], [1, 2 * z, k]) * control.tf([g], [1, w])
        assert control.norm(h, 2) == pytest.approx(closed, rel=1e-7)
    # sigma_E^2 ~ (K + 2 zeta w + 4 zeta^2) / (K + w^2 + 2 zeta w): it falls with K exactly when
    # 2 zeta > w (Hopkins' zeta > 0.5 at w = 1), and does not depend on K at 2 zeta = w
    d = rms_error(k + 0.1, z, input=sp) - rms_error(k, z, input=sp)
    if abs(w * w - 4 * z * z) > 1e-6:
        assert np.sign(d) == np.sign(w * w - 4 * z * z)
    assert rms_error(k, w / 2, input=sp) == pytest.approx(s, rel=1e-12)


def test_rms_error_special_values():
    assert rms_error(0.0, 0.9) == pytest.approx(math.sqrt(0.5), rel=1e-14)
    assert rms_error(0.7, math.inf) == pytest.approx(math.sqrt(0.5), rel=1e-14)
    for k in (0.1, 1.0, 5.0):  # zeta = 0.5: sigma_E does not depend on K (vertical line)
        assert rms_error(k, 0.5) == pytest.approx(math.sqrt(0.5), rel=1e-14)
    with pytest.raises(ValueError, match="zeta"):
        rms_error(1.0, 0.0)
    with pytest.raises(ValueError, match="keq"):
        rms_error(-0.1, 1.0)
    with pytest.raises(ValueError, match="method"):
        rms_error(1.0, 1.0, method="table")
    with pytest.raises(ValueError, match="first_order"):
        rms_error(1.0, 1.0, input=GaussianSpectrum("gaussian"))
    # a second-order input by quadrature against the H2 norm
    sp = GaussianSpectrum("second_order", 1.0, 1.0)
    h = control.tf([1, 2.0, 0], [1, 2.0, 0.6]) * control.tf([2.0], [1, 2, 1])
    assert rms_error(0.6, 1.0, input=sp, method="quadrature") == pytest.approx(
        control.norm(h, 2), rel=1e-7
    )


def test_error_spectrum_integrates_to_eq35():
    val, _ = scipy.integrate.quad(lambda w: float(error_spectrum(w, 0.6, 1.3)), -np.inf, np.inf)
    assert math.sqrt(val / (2 * math.pi)) == pytest.approx(rms_error(0.6, 1.3), rel=1e-9)


def test_brown_nilsson_validation():
    with pytest.raises(ValueError, match="coefficients"):
        brown_nilsson_i3((1, 2, 3), (1, 2, 3))
    with pytest.raises(ValueError, match="diverges"):
        brown_nilsson_i3((-1j, -2, 1j, 0), (1j, 1j, 1))


@settings(max_examples=40, deadline=None)
@given(k=st.floats(0.01, 5.0), w=st.floats(0.2, 5.0))
def test_zeta_least_error_closed_form_against_minimisation(k, w):
    sp = GaussianSpectrum("first_order", w, 1.0)
    res = scipy.optimize.minimize_scalar(
        lambda z: rms_error(k, z, input=sp),
        bounds=(0.01, 50.0),
        method="bounded",
        options={"xatol": 1e-10},
    )
    assert zeta_least_error(k, input=sp) == pytest.approx(res.x, rel=1e-5)


def test_zeta_least_error_eq38():
    assert zeta_least_error(0.6) == pytest.approx(0.5 + 0.5 * math.sqrt(2.6), rel=1e-15)
    assert round(zeta_least_error(nlservo.data.quoted("h64.keq_operating")), 1) == (
        nlservo.data.quoted("h64.zeta_least_error")
    )
    with pytest.raises(ValueError, match="keq"):
        zeta_least_error(0.0)


def test_operating_point():
    for el in (HL, SAT):
        for z in (0.1, 0.3, 0.8, 1.3, 3.0, math.inf):
            op = operating_point(el, z)
            assert op.sigma_e == pytest.approx(rms_error(keq(el, op.sigma_e), z), rel=1e-11)
            assert op.keq == pytest.approx(keq(el, op.sigma_e), rel=1e-13)
        assert operating_point(el, 0.5).sigma_e == pytest.approx(math.sqrt(0.5), rel=1e-10)
    # the compensator (larger K_eq) lowers the error for zeta > 0.5 and raises it below
    for z in (0.7, 1.3, 3.0):
        assert operating_point(HL, z).sigma_e < operating_point(SAT, z).sigma_e
    for z in (0.1, 0.3):
        assert operating_point(HL, z).sigma_e > operating_point(SAT, z).sigma_e
    best = least_error_operating_point(HL)
    assert 1.0 < best.zeta < 1.6
    assert zeta_least_error(best.keq) == pytest.approx(best.zeta, rel=0.02)
    with pytest.raises(ValueError, match="zeta"):
        operating_point(HL, -1.0)


def test_operating_point_grid_residuals_equal_the_scalar_residual():
    # the bracketing grid of operating_point in one pass of array operations: the values of
    # the scalar residual sigma - rms_error(keq(sigma), zeta), point by point, bit for bit
    from nlservo._keq import _keq_grid, _keq_scalar
    from nlservo.hopkins._eq35 import _residuals

    for sp in (nlservo.EQ30, GaussianSpectrum("first_order", 2.0, 0.8)):
        grid = sp.sigma * np.geomspace(1e-3, 1e2, 61)
        for el in (HL, SAT, Saturation(0.3, slope=2.0), nlservo.Linear(0.7)):
            ks = _keq_grid(el, grid, "hopkins")
            assert ks.tolist() == [_keq_scalar(el, float(s), "hopkins") for s in grid]
            for z in (0.1, 1.3, math.inf):
                got = _residuals(el, grid, z, sp, "hopkins", "closed_form")
                ref = [
                    float(s) - rms_error(_keq_scalar(el, float(s), "hopkins"), z, input=sp)
                    for s in grid
                ]
                assert got.tolist() == ref
                assert np.any(got < 0) and np.any(got > 0)  # the grid brackets a root
    # the first-order split (a quadrature per value) goes through the scalar function
    few = np.array([0.3, 0.7, 1.2])
    assert _keq_grid(HL, few, "first_order").tolist() == [
        _keq_scalar(HL, float(s), "first_order") for s in few
    ]
