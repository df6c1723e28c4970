"""Ito's modified frequency response locus: Appendix II sums, A(j lambda)_beta, critical functions.

Independent references: the direct series (with its truncation bound and a rounding
allowance), closed forms derived by hand, numerical quadrature of the waveforms, and the
elementary first-order relay loop solved segment by segment.
"""

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from nlservo import (
    COSINE_SUMS,
    SINE_SUMS,
    Relay,
    Saturation,
    critical_function,
    dead_zone_relations,
    ito_cosine_sum,
    ito_plant,
    ito_series_sum,
    ito_sine_sum,
    modified_frequency_response,
    output_fourier_coefficients,
    relay_first_order,
    relay_first_order_frequency,
    saturation_relations,
    two_switching_relations,
)

G_FIRST = control.tf([1.0], [1.0, 1.0])
G_NMP = control.tf([-1.0, 1.0], [1.0, 2.0, 1.0])
PI = math.pi

log_lam = st.floats(min_value=-3.0, max_value=3.0)
angle = st.floats(min_value=0.0, max_value=2 * PI)


# --------------------------------------------------------------------------------- Appendix II
def _int_power(x, p):
    """``x**p`` for a small integer ``p`` by multiplications (numpy's float power is slow)."""
    if p < 0:
        return 1.0 / _int_power(x, -p)
    out = np.ones_like(x) if p == 0 else x
    for _ in range(p - 1):
        out = out * x
    return out


def _series_reference(kind, j, k, lam, alpha):
    """Direct sum with enough terms for its bound to matter, plus a rounding allowance."""
    N = int(min(2_000_000, max(20_000, 3000 / lam)))
    v, b = ito_series_sum(kind, j, k, lam, alpha, nterms=N)
    n = np.arange(1, N + 1, dtype=float)
    trig = np.cos if kind == "cos" else np.sin
    nlam = n * lam
    mag = _int_power(n, j) / _int_power(1.0 + nlam * nlam, k)  # n^j / (1 + n^2 lam^2)^k
    absum = float(np.sum(np.abs(mag * trig(n * alpha))))
    # the angle itself is rounded (e.g. float(2 pi) is read as 2 pi by the closed form):
    # allow |dS/dalpha| times the rounding of alpha
    dsum = float(np.sum(mag * n))
    # pairwise summation of N terms: rounding below ~ 1e-14 of the sum of magnitudes
    return float(v), float(b) + 1e-14 * absum + 4.5e-16 * abs(alpha) * dsum + 1e-15


@pytest.mark.parametrize("jk", COSINE_SUMS)
@settings(max_examples=25, deadline=None)
@given(x=log_lam, alpha=angle)
def test_cosine_sums_closed_form_equals_series(jk, x, alpha):
    lam = 10.0**x
    closed = float(ito_cosine_sum(*jk, lam, alpha))
    ref, tol = _series_reference("cos", *jk, lam, alpha)
    assert abs(closed - ref) <= tol + 1e-12 * abs(ref), (jk, lam, alpha, closed, ref, tol)


@pytest.mark.parametrize("jk", SINE_SUMS)
@settings(max_examples=25, deadline=None)
@given(x=log_lam, alpha=angle)
def test_sine_sums_closed_form_equals_series(jk, x, alpha):
    lam = 10.0**x
    closed = float(ito_sine_sum(*jk, lam, alpha))
    ref, tol = _series_reference("sin", *jk, lam, alpha)
    if not (0 < alpha % (2 * PI)) and jk == (1, 1):
        assert closed == 0.0
        return
    assert abs(closed - ref) <= tol + 1e-12 * abs(ref), (jk, lam, alpha, closed, ref, tol)


@pytest.mark.parametrize("lam", [1e-3, 0.004, 0.3, 1.0, 2.0, 2.0000001, 7.0, 1e3])
def test_sums_match_the_hyperbolic_forms_printed_by_ito(lam):
    # Appendix II as printed (with the OCR's "sinh pi lambda" read as sinh(pi/lambda)),
    # evaluated where it does not overflow; alpha in (0, 2 pi).
    a = np.linspace(0.05, 2 * PI - 0.05, 9)
    if lam < 0.01:
        # the printed forms overflow; compare with their exponential asymptotics instead
        c01 = ito_cosine_sum(0, 1, lam, a)
        expected = PI / (2 * lam) * (np.exp(-a / lam) + np.exp(-(2 * PI - a) / lam)) - 0.5
        np.testing.assert_allclose(c01, expected, rtol=0, atol=1e-15)
        return
    u = PI / lam
    sh = math.sinh(u)
    c01 = PI / (2 * lam * sh) * np.cosh((PI - a) / lam) - 0.5
    c02 = (
        PI / (4 * lam * sh) * (np.cosh((PI - a) / lam) + a / lam * np.sinh((PI - a) / lam)
                               + PI * np.cosh(a / lam) / (lam * sh))
        - 0.5
    )  # fmt: skip
    c22 = (
        PI
        / (4 * lam**3 * sh)
        * (
            np.cosh((PI - a) / lam)
            - a / lam * np.sinh((PI - a) / lam)
            - PI * np.cosh(a / lam) / (lam * sh)
        )
    )
    s11 = PI / (2 * lam**2) * np.sinh((PI - a) / lam) / sh
    sm11 = PI / 2 * (1 - np.sinh((PI - a) / lam) / sh) - a / 2
    # S_{1,2}: re-derived (the OCR is unreadable): pi/(4 lam^3 sinh u) [pi coth(u) sinh(v) - eps cosh(v)]
    eps = PI - a
    s12 = (
        PI / (4 * lam**3 * sh) * (PI / math.tanh(u) * np.sinh(eps / lam) - eps * np.cosh(eps / lam))
    )
    scale = lam**-2 if lam > 1 else 1.0
    tol = 1e-14 * max(1.0, lam**2) * scale + 1e-15
    for got, want in [
        (ito_cosine_sum(0, 1, lam, a), c01),
        (ito_cosine_sum(0, 2, lam, a), c02),
        (ito_cosine_sum(2, 2, lam, a), c22),
        (ito_sine_sum(1, 1, lam, a), s11),
        (ito_sine_sum(-1, 1, lam, a), sm11),
        (ito_sine_sum(1, 2, lam, a), s12),
    ]:
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=tol)


@pytest.mark.parametrize("lam", [0.3, 1.7, 5.0])
def test_appendix_ii_identities(lam):
    a = np.linspace(0.1, 6.1, 13)
    C = lambda j, k: ito_cosine_sum(j, k, lam, a)  # noqa: E731
    S = lambda j, k: ito_sine_sum(j, k, lam, a)  # noqa: E731
    l2 = lam**2
    np.testing.assert_allclose(C(0, 3), C(0, 1) - 2 * l2 * C(2, 2) + l2**2 * C(4, 3), atol=1e-13)
    np.testing.assert_allclose(C(2, 3), C(2, 2) - l2 * C(4, 3), atol=1e-13)
    np.testing.assert_allclose(S(-1, 2), S(-1, 1) - l2 * S(1, 2), atol=1e-13)
    np.testing.assert_allclose(S(1, 3), S(1, 2) - l2 * S(3, 3), atol=1e-13)
    np.testing.assert_allclose(S(-1, 3), S(-1, 1) - 2 * l2 * S(1, 2) + l2**2 * S(3, 3), atol=1e-13)


def test_small_and_large_lambda_asymptotics():
    a = np.array([0.5, 1.0, 3.0, 5.0])
    # lam -> 0: C01 -> -1/2, S-11 -> (pi - alpha)/2 (sawtooth) with no overflow
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        np.testing.assert_allclose(ito_cosine_sum(0, 1, 1e-3, a), -0.5, atol=1e-6)
        np.testing.assert_allclose(ito_sine_sum(-1, 1, 1e-3, a), (PI - a) / 2, atol=1e-12)
    # lam -> inf: C01 ~ (1/lam^2) sum cos(n a)/n^2 = (1/lam^2)(a^2/4 - pi a/2 + pi^2/6)
    lam = 1e3
    lead = (a**2 / 4 - PI * a / 2 + PI**2 / 6) / lam**2
    np.testing.assert_allclose(ito_cosine_sum(0, 1, lam, a), lead, rtol=1e-5)


def test_relative_accuracy_near_alpha_pi():
    # Re A of two switchings divides Sigma_R(2 beta) by sin(2 beta): the sums must keep
    # relative accuracy near alpha = pi. Compare the quotient with the limit.
    for lam in (0.05, 0.8, 3.0):
        eps = np.array([1e-4, 1e-7])
        x = PI - eps
        eps_true = PI - x  # the angle actually represented
        q = ito_sine_sum(-1, 1, lam, x) / np.sin(eps_true)
        lim = -float(ito_cosine_sum(0, 1, lam, PI))
        np.testing.assert_allclose(q, lim, rtol=1e-6)


@pytest.mark.parametrize(
    "kind,jk", [("cos", jk) for jk in COSINE_SUMS] + [("sin", jk) for jk in SINE_SUMS]
)
@settings(max_examples=15, deadline=None)
@given(x=log_lam, alpha=st.floats(0.01, 2 * PI - 0.01), m=st.integers(-3, 3))
def test_sums_accept_any_finite_angle_periodic_and_even_or_odd(kind, jk, x, alpha, m):
    # the series is defined for every real alpha: 2 pi-periodic, C even and S odd in alpha
    lam = 10.0**x
    fn = ito_cosine_sum if kind == "cos" else ito_sine_sum
    sign = 1.0 if kind == "cos" else -1.0
    base = float(fn(*jk, lam, alpha))
    shifted = alpha + 2 * PI * m
    # allowance: the rounding of the reduced angle (mod 2 pi) times |d sum / d alpha|
    n = np.arange(1, 200_001, dtype=float)
    nlam = n * lam
    slope = float(np.sum(_int_power(n, jk[0] + 1) / _int_power(1.0 + nlam * nlam, jk[1])))
    tol = 1e-13 * (1 + abs(base)) + 4 * np.spacing(abs(shifted) + 2 * PI) * slope
    assert float(fn(*jk, lam, shifted)) == pytest.approx(base, abs=tol)
    assert float(fn(*jk, lam, -alpha)) == pytest.approx(sign * base, abs=tol)


def test_series_sum_bound_holds_and_rejects_bad_input():
    v, b = ito_series_sum("sin", 1, 2, 0.2, 2.0, nterms=50)
    assert abs(v - ito_sine_sum(1, 2, 0.2, 2.0)) <= b
    with pytest.raises(ValueError, match="kind"):
        ito_series_sum("tan", 0, 1, 1.0, 1.0)
    with pytest.raises(ValueError, match="nterms"):
        ito_series_sum("cos", 0, 1, 1.0, 1.0, nterms=0)
    with pytest.raises(ValueError, match=r"\(j, k\)"):
        ito_cosine_sum(1, 1, 1.0, 1.0)
    with pytest.raises(ValueError, match="lam"):
        ito_sine_sum(-1, 1, -1.0, 1.0)
    with pytest.raises(ValueError, match="alpha"):
        ito_sine_sum(-1, 1, 1.0, math.inf)
    with pytest.raises(ValueError, match="alpha"):
        ito_cosine_sum(0, 1, 1.0, math.nan)
    # an angle outside [0, 2 pi] is a valid angle, not an error: the sums are 2 pi-periodic
    assert float(ito_cosine_sum(0, 1, 1.0, 7.0)) == pytest.approx(
        float(ito_cosine_sum(0, 1, 1.0, 7.0 - 2 * PI)), abs=1e-15
    )


# --------------------------------------------------------------------------------- case 1
def _first_order_loop(d, rho):
    """Relay with hysteresis around 1/(1+s), hK = 1: c rises from rho-d to rho+d toward 1,
    falls back toward -1. Returns (lambda, beta)."""
    t_up = math.log((1 - rho + d) / (1 - rho - d))
    t_dn = math.log((1 + rho + d) / (1 + rho - d))
    P = t_up + t_dn
    return 2 * PI / P, PI * t_up / P


@settings(max_examples=60, deadline=None)
@given(d=st.floats(0.01, 0.95), f=st.floats(-0.95, 0.95))
def test_case1_closed_forms_against_the_segment_solution(d, f):
    rho = f * (1 - d)
    lam, beta = _first_order_loop(d, rho)
    lam2, beta2 = relay_first_order_frequency(d, rho)
    assert float(lam2) == pytest.approx(lam, rel=1e-10)
    assert float(beta2) == pytest.approx(beta, abs=1e-10)
    dd, rr, ri = relay_first_order(lam, beta)
    assert float(dd) == pytest.approx(d, rel=1e-10, abs=1e-13)
    assert float(rr) == pytest.approx(rho, abs=1e-10)
    # r = r_i + hK (2 beta/pi - 1): the output d.c. (Eq. 161, re-derived)
    assert float(ri) == pytest.approx(rho - (2 * beta / PI - 1), abs=1e-10)


@pytest.mark.parametrize("lam", [1e-3, 0.2, 1.0, 8.0])
def test_case1_symmetric_is_tanh(lam):
    d, r, ri = relay_first_order(lam, PI / 2)
    assert float(d) == pytest.approx(math.tanh(PI / (2 * lam)), rel=1e-14)
    assert float(r) == 0.0 and float(ri) == pytest.approx(0.0, abs=1e-15)


def test_case1_no_oscillation_is_an_error():
    with pytest.raises(ValueError, match="no oscillation"):
        relay_first_order_frequency(0.5, 0.6)
    with pytest.raises(ValueError, match="delta_hk"):
        relay_first_order_frequency(0.0, 0.1)


# --------------------------------------------------------------------------------- A(j lambda)
@pytest.mark.parametrize("plant", [G_FIRST, G_NMP], ids=["first", "nmp"])
@settings(max_examples=20, deadline=None)
@given(x=st.floats(-1.3, 1.3), beta=st.floats(0.02, PI - 0.02))
def test_two_switching_three_methods_agree(plant, x, beta):
    lam = 10.0**x
    closed = complex(modified_frequency_response(plant, lam, beta, method="closed"))
    expm = complex(modified_frequency_response(plant, lam, beta, method="expm"))
    ser, bound = modified_frequency_response(
        plant, lam, beta, method="series", nterms=4000, return_bound=True
    )
    assert abs(closed - expm) < 1e-9 * (1 + abs(closed))
    assert abs(closed.real - ser.real) <= float(bound) + 1e-12
    assert abs(closed.imag - ser.imag) <= float(bound) + 1e-12


@pytest.mark.parametrize("plant", [G_FIRST, G_NMP], ids=["first", "nmp"])
@settings(max_examples=20, deadline=None)
@given(x=st.floats(-1.3, 1.3), b1=st.floats(0.02, 2.5), frac=st.floats(0.02, 1.0))
def test_four_switching_three_methods_agree(plant, x, b1, frac):
    lam = 10.0**x
    b2 = frac * (PI - b1)
    closed = complex(modified_frequency_response(plant, lam, b1, b2, method="closed"))
    expm = complex(modified_frequency_response(plant, lam, b1, b2, method="expm"))
    ser, bound = modified_frequency_response(
        plant, lam, b1, b2, method="series", nterms=4000, return_bound=True
    )
    assert abs(closed - expm) < 1e-8 * (1 + abs(closed))
    assert abs(closed.real - ser.real) <= float(bound) + 1e-10
    assert abs(closed.imag - ser.imag) <= float(bound) + 1e-10


def _direct(plant, lam, weights_re, weights_im, N=400_000):
    n = np.arange(1, N + 1, dtype=float)
    G = control.tf(plant)(1j * n * lam)
    return float(np.sum(G.real * weights_re(n))), float(np.sum(G.imag * weights_im(n)))


@pytest.mark.parametrize("lam", [0.4, 1.3])
def test_singular_angle_limits_are_the_thesis_limits(lam):
    # two switchings, beta = pi/2: Re A = sum (-1)^(n+1) Re G_n
    for plant in (G_FIRST, G_NMP):
        A = complex(modified_frequency_response(plant, lam, PI / 2))
        re, _ = _direct(plant, lam, lambda n: (-1.0) ** (n + 1), lambda n: 0 * n)
        assert A.real == pytest.approx(re, abs=2e-5)
        A_near = complex(modified_frequency_response(plant, lam, PI / 2 + 1e-7))
        assert A_near.real == pytest.approx(A.real, abs=1e-6)
    # four switchings on beta1 + beta2 = pi: Eq. 144, Re A = sum (sin n b / sin b)^2 Re G_n
    b = 1.1
    for plant in (G_FIRST, G_NMP):
        A = complex(modified_frequency_response(plant, lam, b, PI - b))
        re, im = _direct(
            plant,
            lam,
            lambda n: (np.sin(n * b) / math.sin(b)) ** 2,
            lambda n: (np.sin(n * b) / math.sin(b)) ** 2 / n,  # Eq. 145
        )
        # the direct reference is truncated at N = 4e5: tails ~ 1/(lam N) ~ 1e-5
        assert A.real == pytest.approx(re, abs=1e-4)
        assert A.imag == pytest.approx(im, abs=3e-5)
        B = complex(modified_frequency_response(plant, lam, b, PI - b, method="expm"))
        assert B.real == pytest.approx(A.real, abs=1e-9)
        S, bound = modified_frequency_response(
            plant, lam, b, PI - b, method="series", return_bound=True
        )
        assert abs(complex(S).real - A.real) <= float(bound)
        # continuity across the singular band
        # continuity across the edge of the band (5e-6) where the limit takes over; the slope
        # of Re A in beta2 there is O(10) (Sigma_R(x) ~ x log x near x = 0)
        inside = complex(modified_frequency_response(plant, lam, b, PI - b - 4.99e-6))
        outside = complex(modified_frequency_response(plant, lam, b, PI - b - 5.01e-6))
        assert outside.real == pytest.approx(inside.real, abs=2e-8 * 15 + 1e-10)  # slope x step
        C = complex(modified_frequency_response(plant, lam, b, PI - b - 1e-5))
        assert C.real == pytest.approx(A.real, abs=1e-3)
    # beta1 = beta2 = pi/2: Eq. 150, Re A = sum over odd n of Re G_n
    A = complex(modified_frequency_response(G_NMP, lam, PI / 2, PI / 2))
    re, _ = _direct(G_NMP, lam, lambda n: (n % 2 == 1).astype(float), lambda n: 0 * n)
    assert A.real == pytest.approx(re, abs=1e-4)  # reference tail ~ 3/(2 lam^2 N) ~ 2e-5


@pytest.mark.parametrize(
    "plant",
    [
        control.tf([2.0], [1.0, 3.0, 3.0, 1.0]),
        control.tf([1.0], [1.0, 1.0, 0.0]),
        control.tf([1.0, 2.0], [1.0, 0.5, 4.0]),
    ],
    ids=["third-order", "integrator", "resonant"],
)
def test_expm_for_any_plant_against_the_series(plant):
    lam = np.array([0.3, 1.0, 2.5])[:, None]
    beta = np.array([0.4, PI / 2, 2.2])[None, :]
    A = modified_frequency_response(plant, lam, beta, method="expm")
    S, bound = modified_frequency_response(
        plant, lam, beta, method="series", nterms=40_000, return_bound=True
    )
    assert np.all(np.abs(A.real - S.real) <= bound + 1e-10)
    assert np.all(np.abs(A.imag - S.imag) <= bound + 1e-10)
    A4 = modified_frequency_response(plant, lam, beta * 0.5, beta * 0.4, method="expm")
    S4, b4 = modified_frequency_response(
        plant, lam, beta * 0.5, beta * 0.4, method="series", nterms=40_000, return_bound=True
    )
    assert np.all(np.abs(A4 - S4) <= 2 * b4 + 1e-10)
    with pytest.raises(ValueError, match="closed"):
        modified_frequency_response(plant, 1.0, 1.0, method="closed")


@pytest.mark.parametrize("beta", [0.2, 0.7, 1.2, 1.5])
def test_saturation_locus_expm_against_series_and_its_limits(beta):
    lam = np.array([0.5, 1.7, 4.0])
    A = modified_frequency_response(G_NMP, lam, beta, waveform="saturation")
    S, bound = modified_frequency_response(
        G_NMP, lam, beta, waveform="saturation", method="series", nterms=20_000, return_bound=True
    )
    assert np.all(np.abs(A - S) <= bound + 1e-12)
    # no clipping: the locus is the frequency response itself
    A0 = modified_frequency_response(G_NMP, lam, 1e-6, waveform="saturation")
    np.testing.assert_allclose(A0, control.tf(G_NMP)(1j * lam), atol=1e-6)


# --------------------------------------------------------------------------------- Appendix I, III
def test_critical_functions_appendix_i():
    h, d, D = 1.3, 0.4, 0.15
    b = 1.1
    C = complex(critical_function(Relay(h, hysteresis=D), b, r_i=0.2))
    assert C == pytest.approx(
        PI * 0.2 / (2 * h * math.sin(2 * b)) - 1j * PI * D / (4 * h * math.sin(b) ** 2)
    )
    b1, b2 = 1.0, 0.7
    C = complex(critical_function(Relay(h, hysteresis=D, deadzone=d), b1, b2))
    ss_, cs_ = math.sin(b1) + math.sin(b2), math.cos(b1) + math.cos(b2)
    assert C == pytest.approx(-PI * d / (h * cs_ * ss_) - 1j * PI * D / (h * ss_**2))
    # saturation: the critical function equals -1/N(A) of the describing function
    sat = Saturation(0.5, slope=2.0)
    for beta in (0.3, 1.0, 1.4):
        A_in = sat.corner / math.cos(beta)
        assert complex(critical_function(sat, beta)) == pytest.approx(sat.critical_locus(A_in))
    # and the symmetric dead-zone relay: -1/N at the amplitude with switching angle beta
    rel = Relay(1.0, deadzone=0.3)
    A_in = 0.3 / math.cos(1.2)
    assert complex(critical_function(rel, 1.2, 1.2)) == pytest.approx(rel.critical_locus(A_in))
    with pytest.raises(ValueError, match="beta"):
        critical_function(rel, 2.0, 1.5)
    with pytest.raises(ValueError, match="limping"):
        critical_function(Relay(1.0), 1.0, mode="limping")


@pytest.mark.parametrize(
    "waveform,args",
    [("relay", (1.1, None)), ("relay", (0.9, 0.6)), ("saturation", (0.8, None))],
)
def test_fourier_coefficients_appendix_iii_against_quadrature(waveform, args):
    b, b2 = args
    if waveform == "saturation":

        def f(t):
            return max(-1.0, min(1.0, math.cos(t) / math.cos(b)))

    elif b2 is None:

        def f(t):
            t = (t + PI) % (2 * PI) - PI
            return 1.0 if abs(t) < b else -1.0

    else:

        def f(t):
            t = (t + PI) % (2 * PI) - PI
            if abs(t) < b:
                return 1.0
            return -1.0 if abs(abs(t) - PI) < b2 else 0.0

    n = np.arange(1, 8)
    an = output_fourier_coefficients(waveform, n, b, b2)
    for k, a_k in zip(n, an, strict=True):
        pts = [s * p for p in (b, PI - b) + ((PI - b2,) if b2 else ()) for s in (-1, 1)]
        q = (
            quad(
                lambda t, k=k: f(t) * math.cos(k * t),
                -PI,
                PI,
                points=[p for p in pts if -PI < p < PI],
                limit=200,
            )[0]
            / PI
        )
        assert a_k == pytest.approx(q, abs=1e-9)


# --------------------------------------------------------------------------------- relations
def test_two_switching_relations_reduce_to_case1():
    lam = np.array([0.3, 1.0, 3.0])[:, None]
    beta = np.array([0.5, PI / 2, 2.4])[None, :]
    D, r = two_switching_relations(G_FIRST, lam, beta)
    d1, r1, _ = relay_first_order(lam, beta)
    np.testing.assert_allclose(D, d1, atol=1e-12)
    np.testing.assert_allclose(r, r1, atol=1e-12)
    with pytest.raises(ValueError, match="integrator"):
        two_switching_relations(control.tf([1.0], [1.0, 1.0, 0.0]), 1.0, 1.0)


def test_dead_zone_relations_symmetric_and_errors():
    lam, d, r = dead_zone_relations(G_NMP, 1.2, 1.2)
    A = complex(modified_frequency_response(G_NMP, float(lam), 1.2, 1.2))
    assert abs(A.imag) < 1e-12
    assert float(d) == pytest.approx(-(1 / PI) * 2 * math.cos(1.2) * 2 * math.sin(1.2) * A.real)
    assert abs(float(r)) < 1e-12
    with pytest.raises(ValueError, match="beta1 \\+ beta2"):
        dead_zone_relations(G_NMP, 2.0, 1.2)


def test_saturation_relations_light_clipping_is_the_describing_function():
    lam, K = saturation_relations(G_NMP, np.array([1e-3, 0.5]))
    assert lam[0] == pytest.approx(math.sqrt(3), rel=1e-5)
    assert K[0] == pytest.approx(2.0, rel=1e-5)
    assert K[1] > K[0]


def test_ito_plant_recognition_and_input_errors():
    assert ito_plant(control.tf([3.0], [2.0, 1.0])) == ("first", 3.0, 2.0)
    assert ito_plant(control.tf([-6.0, 3.0], [4.0, 4.0, 1.0])) == ("nmp", 3.0, 2.0)
    assert ito_plant(control.tf([1.0], [1.0, 3.0, 1.0])) is None
    with pytest.raises(ValueError, match="lam"):
        modified_frequency_response(G_NMP, 0.0, 1.0)
    with pytest.raises(ValueError, match="beta"):
        modified_frequency_response(G_NMP, 1.0, PI)
    with pytest.raises(ValueError, match="overlap"):
        modified_frequency_response(G_NMP, 1.0, 2.0, 1.5)
    with pytest.raises(ValueError, match="waveform"):
        modified_frequency_response(G_NMP, 1.0, 1.0, waveform="square")
    with pytest.raises(ValueError, match="beta"):
        modified_frequency_response(G_NMP, 1.0, 1.6, waveform="saturation")
    with pytest.raises(ValueError, match="method"):
        modified_frequency_response(G_NMP, 1.0, 1.0, method="magic")
    with pytest.raises(ValueError, match="return_bound"):
        modified_frequency_response(G_NMP, 1.0, 1.0, return_bound=True)
    with pytest.raises(ValueError, match="T"):
        modified_frequency_response(G_NMP, 1.0, 1.0, T=0.0)


@pytest.mark.parametrize(
    "waveform, two", [("relay", False), ("relay", True), ("saturation", False)]
)
def test_series_on_a_grid_equals_point_by_point(waveform, two):
    """The series evaluates G(j n w) once per distinct w and the weights once per distinct
    angle pair: on a lambda x beta grid the result is, bit for bit, that of each point alone."""
    G = control.tf([-1.0, 1.0], [1.0, 2.0, 1.0])
    lam = np.geomspace(0.4, 4.0, 4)[:, None]
    beta = np.linspace(0.2, 1.4, 3)[None, :]
    args = (beta, 0.6 * beta) if two else (beta,)
    kw = dict(method="series", nterms=3000, return_bound=True, waveform=waveform)
    A, bound = modified_frequency_response(G, lam, *args, **kw)
    for i in range(lam.shape[0]):
        for j in range(beta.shape[1]):
            point = [float(lam[i, 0]), float(beta[0, j])] + (
                [0.6 * float(beta[0, j])] if two else []
            )
            a, b = modified_frequency_response(G, *point, **kw)
            assert a == A[i, j] and b == bound[i, j]


def test_periodic_response_stacked_solve_equals_the_row_by_row_solve(monkeypatch):
    """The periodic states of all frequencies are solved in one stacked LAPACK call: the same
    numbers, bit for bit, as the row-by-row solve (forced here by failing the stacked
    condition number), and one frequency alone agrees to rounding."""
    from nlservo import _periodic
    from nlservo._locus import saturation_segments
    from nlservo._lti import as_state_space

    ss = as_state_space(control.tf([-1.0, 1.0], [1.0, 2.0, 1.0]))
    segs = saturation_segments(0.6)
    omega = np.geomspace(0.3, 5.0, 9)
    th = np.linspace(-0.6, 2 * math.pi - 0.7, 5)
    fast = _periodic.periodic_ac_response(ss, omega, segs, th)
    cond = np.linalg.cond

    def row_by_row(a, *args):
        if np.ndim(a) > 2:
            raise np.linalg.LinAlgError("force the row-by-row path")
        return cond(a, *args)

    monkeypatch.setattr(_periodic.np.linalg, "cond", row_by_row)
    slow = _periodic.periodic_ac_response(ss, omega, segs, th)
    monkeypatch.undo()
    for a, b in zip(fast, slow, strict=True):
        assert np.array_equal(a, b)
    for i, w in enumerate(omega):
        y1, _, _ = _periodic.periodic_ac_response(ss, np.array([w]), segs, th)
        assert np.allclose(y1[0], fast[0][i], rtol=0, atol=1e-13)
