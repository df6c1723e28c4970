"""Random inputs and the statistical describing function K_eq (Hopkins 1964, Section V).

Hopkins replaces the nonlinear element by the gain ``K_eq = sigma_z / sigma``, the ratio of the
rms output to the rms input when the input is Gaussian of rms ``sigma`` (V.B), and closes the
loop of Fig. 41 with it (V.C).

The hysteresis-compensated limiter (dropout ``S1``, saturation ``S2``, Fig. 34) is not a
function of its input: between ``S1`` and ``S2`` it is on the upper (held, ``z = S2``) or the
lower (linear, ``z = y``) branch depending on the past. Hopkins splits the input density between
the two single-valued characteristics of Figs. 35 and 36 in a fixed ratio (Eq. 12, garbled in
the OCR and reconstructed here from Table 14)

    m = P_U / P_L = P(y > S2) / P(y < S1) = Q(S2/sigma) / Phi(S1/sigma),

so that the upper characteristic carries the weight ``T = m/(1+m)`` and the lower one
``R = 1/(1+m)`` (Eqs. 13-15): ``T`` is the fraction of the time spent *outside* the band
``S1 < y < S2`` that is spent above it. With the unit normal density ``phi``, its distribution
``Phi`` and ``Q = 1 - Phi``, and ``x1 = S1/sigma``, ``x2 = S2/sigma`` (Eqs. 23-24)

    (1/2)(sigma_z/sigma)^2 = T[-x1 U + W] + R[-x2 V + Y] + T x2^2 X + R x2^2 Z,
    U = phi(x1), W = Phi(x1) - 1/2, X = Q(x1), V = phi(x2), Y = Phi(x2) - 1/2, Z = Q(x2),

and for the plain limiter (Eqs. 25-28) ``(1/2)(sigma_z/sigma)^2 = A + B + C`` with
``A = -x2 V``, ``B = Y``, ``C = x2^2 Z``.

The true split depends on the process, not only on ``sigma``. For the first-order
(Ornstein-Uhlenbeck) spectrum of Eq. 30 it is known in closed form: the process is a reversible
diffusion, so the probability that the element is held at ``y`` in the band is the probability
that the process, run backwards from ``y``, reaches ``S2`` before ``S1``, which is the scale
function ratio ``h(y) = (s(y) - s(S1)) / (s(S2) - s(S1))`` with
``s(y) = int_0^y exp(v^2 / (2 sigma^2)) dv``, for every bandwidth (the element is
rate-independent). ``split="first_order"`` uses it.

The closed loop of V.C (Eqs. 29-38) is in :mod:`nlservo.hopkins` (``rms_error``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.optimize
import scipy.special
import scipy.stats

from ._elements import Element, HysteresisLimiter, Linear, Saturation
from ._piecewise import PiecewiseLinear
from ._random_process import GaussianSpectrum
from ._validate import one_of, positive_array

__all__ = ["EQ30", "KeqTerms", "keq_terms", "keq", "branch_probability", "held_fraction"]


#: Hopkins' input spectrum, Eq. 30: ``Phi_R = 1/(1 + omega^2)``, i.e. first order with corner
#: frequency 1 and mean square ``(1/2 pi) int Phi_R = 1/2``.
EQ30 = GaussianSpectrum("first_order", bandwidth=1.0, sigma=math.sqrt(0.5))

_SPLITS = ("hopkins", "first_order")
_SQRT2 = math.sqrt(2.0)
#: Siegmund's constant of the discrete-monitoring correction, ``-zeta(1/2) / sqrt(2 pi)``.
_BGK_BETA = float(-scipy.special.zeta(0.5) / math.sqrt(2.0 * math.pi))


# ------------------------------------------------------------------------------------------
# validation helpers
# ------------------------------------------------------------------------------------------
def _check_input(spectrum: GaussianSpectrum | None) -> GaussianSpectrum:
    if spectrum is None:
        return EQ30
    if not isinstance(spectrum, GaussianSpectrum):
        raise ValueError(
            f"input must be a GaussianSpectrum (or None for Eq. 30), got {type(spectrum).__name__}"
        )
    return spectrum


def _held_barriers(
    x1: float, x2: float, split: str, sampling_step: float, func: str
) -> tuple[float, float]:
    """Normalised barriers of the held probability h, with the sampling correction.

    An element that sees the first-order process only every ``dt`` misses the crossings
    between samples. To first order in ``sqrt(dt)`` (Siegmund's corrected diffusion
    approximation, as used by Broadie, Glasserman and Kou for discretely monitored barriers) it
    behaves as the continuous-time element with both barriers moved outwards by
    ``beta * sqrt(Var(y(t + dt) - y(t)))``, ``beta = -zeta(1/2)/sqrt(2 pi) = 0.5826``; for
    the first-order process the increment's variance is ``2 sigma^2 (1 - exp(-w_c dt))``.
    """
    step = float(sampling_step)
    if not math.isfinite(step) or step < 0.0:
        raise ValueError(f"sampling_step must be a finite number >= 0, got {sampling_step!r}")
    if step == 0.0:
        return x1, x2
    if split != "first_order":
        raise ValueError(
            f"sampling_step needs split='first_order' in {func} (Hopkins' split has no "
            f"dynamics), got split={split!r}"
        )
    shift = _BGK_BETA * math.sqrt(-2.0 * math.expm1(-step))
    if shift >= x1:
        raise ValueError(
            f"sampling_step = {step!r} is too coarse for the correction in {func}: the shifted "
            f"dropout barrier {x1 - shift:.3g} sigma is not > 0 (need sampling_step well below "
            "(S1/sigma)^2)"
        )
    return x1 - shift, x2 + shift


def _phi(x: float) -> float:
    return math.exp(-0.5 * x * x) / math.sqrt(2 * math.pi)


def _Phi(x: float) -> float:
    return float(scipy.special.ndtr(x))


def _Q(x: float) -> float:
    return float(scipy.special.ndtr(-x))


def _hopkins_element(element: Element, func: str) -> HysteresisLimiter | Saturation:
    if isinstance(element, HysteresisLimiter | Saturation):
        return element
    raise ValueError(
        f"element must be a HysteresisLimiter or a Saturation for {func} (Hopkins' two "
        f"elements), got {type(element).__name__}; use keq_monte_carlo for other elements"
    )


# ------------------------------------------------------------------------------------------
# Eqs. 12-28: the terms of Tables 13-19
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class KeqTerms:
    """The quantities of Hopkins' Eqs. 12-28 (the columns of Tables 13-19) at one ``sigma``.

    The leaves are the arguments ``x1 = S1/sigma``, ``x2 = S2/sigma`` and the six normal-table
    values ``U, V, W, X, Y, Z``; every other column is a property computed from them exactly as
    the thesis does (``m`` from Eq. 12, then ``R``, ``T``, the brackets and products of Eq. 24,
    and ``A, B, C`` of Eq. 28). Build it with :meth:`exact` (or :func:`keq_terms`) for the exact
    values, or directly from printed values to redo the thesis' arithmetic; ``m`` may be given
    to override Eq. 12 (to follow a printed ``m`` through).

    Attributes
    ----------
    s1_over_sigma, s2_over_sigma : float
        ``x1 = S1/sigma`` and ``x2 = S2/sigma``.
    U, V : float
        ``phi(x1)``, ``phi(x2)``: unit normal densities.
    W, Y : float
        ``Phi(x1) - 1/2``, ``Phi(x2) - 1/2``.
    X, Z : float
        ``Q(x1) = 1 - Phi(x1)``, ``Q(x2)``.
    m_value : float, optional
        Override of the ratio ``m`` (default: Eq. 12, ``Z / (1/2 + W)``).

    References
    ----------
    Hopkins 1964, Eqs. 12-15 (the split), 20-24 (compensated), 25-28 (uncompensated),
    Tables 13-19.

    Examples
    --------
    Table 14 at ``sigma = 0.5`` (S1 = 0.12, S2 = 0.5):

    >>> t = KeqTerms.exact(0.24, 1.0)
    >>> round(t.m, 4), round(t.R, 3), round(t.T, 3)
    (0.2667, 0.789, 0.211)
    >>> round(t.keq_compensated, 4), round(t.keq_uncompensated, 4)
    (0.7608, 0.7184)
    """

    s1_over_sigma: float
    s2_over_sigma: float
    U: float
    V: float
    W: float
    X: float
    Y: float
    Z: float
    m_value: float | None = None

    @classmethod
    def exact(cls, s1_over_sigma: float, s2_over_sigma: float) -> KeqTerms:
        """The exact terms at ``x1 = S1/sigma``, ``x2 = S2/sigma`` (``0 < x1 < x2``)."""
        x1, x2 = float(s1_over_sigma), float(s2_over_sigma)
        if not (math.isfinite(x1) and math.isfinite(x2) and 0.0 < x1 < x2):
            raise ValueError(
                "s1_over_sigma and s2_over_sigma must be finite with 0 < s1_over_sigma < "
                f"s2_over_sigma, got {x1!r}, {x2!r}"
            )
        return cls(
            x1,
            x2,
            U=_phi(x1),
            V=_phi(x2),
            W=_Phi(x1) - 0.5,
            X=_Q(x1),
            Y=_Phi(x2) - 0.5,
            Z=_Q(x2),
        )

    def with_values(self, **changes: float) -> KeqTerms:
        """A copy with some leaves replaced (``m=...`` overrides Eq. 12)."""
        if "m" in changes:
            changes["m_value"] = changes.pop("m")
        return replace(self, **changes)

    # --- Eq. 12-15 ---
    @property
    def m(self) -> float:
        """Eq. 12: ``m = P(y > S2) / P(y < S1) = Z / (1/2 + W)``."""
        if self.m_value is not None:
            return self.m_value
        return self.Z / (0.5 + self.W)

    @property
    def R(self) -> float:
        """Eq. 14: weight of the lower (linear) branch, ``1/(1+m)``."""
        return 1.0 / (1.0 + self.m)

    @property
    def T(self) -> float:
        """Eq. 15: weight of the upper (held) branch, ``m/(1+m)``."""
        return self.m / (1.0 + self.m)

    # --- Eq. 24, term by term ---
    @property
    def minus_s1_over_sigma_U(self) -> float:
        return -self.s1_over_sigma * self.U

    @property
    def bracket_T(self) -> float:
        """``-x1 U + W`` (Table 14)."""
        return self.minus_s1_over_sigma_U + self.W

    @property
    def T_bracket(self) -> float:
        return self.T * self.bracket_T

    @property
    def minus_s2_over_sigma_V(self) -> float:
        return -self.s2_over_sigma * self.V

    @property
    def bracket_R(self) -> float:
        """``-x2 V + Y`` (Table 15)."""
        return self.minus_s2_over_sigma_V + self.Y

    @property
    def R_bracket(self) -> float:
        return self.R * self.bracket_R

    @property
    def T_s2_over_sigma_sq_X(self) -> float:
        return self.T * self.s2_over_sigma**2 * self.X

    @property
    def R_s2_over_sigma_sq_Z(self) -> float:
        return self.R * self.s2_over_sigma**2 * self.Z

    @property
    def half_ratio_sq_compensated(self) -> float:
        """Eq. 24: ``(1/2)(sigma_z/sigma)^2`` of the compensated element (Table 17)."""
        return (
            self.T_bracket + self.R_bracket + self.T_s2_over_sigma_sq_X + self.R_s2_over_sigma_sq_Z
        )

    @property
    def keq_compensated(self) -> float:
        """``K_eq = sigma_z/sigma`` of the hysteresis-compensated limiter (Tables 17, 20)."""
        return _sqrt_checked(2 * self.half_ratio_sq_compensated)

    # --- Eqs. 27-28, the plain limiter ---
    @property
    def A(self) -> float:
        return -self.s2_over_sigma * self.V

    @property
    def B(self) -> float:
        return self.Y

    @property
    def C(self) -> float:
        return self.s2_over_sigma**2 * self.Z

    @property
    def half_ratio_sq_uncompensated(self) -> float:
        """Eq. 28: ``A + B + C`` (Table 19)."""
        return self.A + self.B + self.C

    @property
    def keq_uncompensated(self) -> float:
        """``K_eq`` of the plain limiter (Tables 19, 20)."""
        return _sqrt_checked(2 * self.half_ratio_sq_uncompensated)


def _sqrt_checked(v: float) -> float:
    if v < 0:
        raise ValueError(f"(sigma_z/sigma)^2 = {v!r} < 0: the terms are inconsistent")
    return math.sqrt(v)


def keq_terms(element: HysteresisLimiter, sigma: float) -> KeqTerms:
    """The exact terms of Hopkins' Eqs. 12-28 for ``element`` at input rms ``sigma``.

    Parameters
    ----------
    element : HysteresisLimiter
        The compensated limiter (``S1 = element.dropout``, ``S2 = element.level``). The
        uncompensated columns (``A``, ``B``, ``C``, ``keq_uncompensated``) are those of
        ``Saturation(element.level)``.
    sigma : float
        Input rms value (> 0).

    Returns
    -------
    KeqTerms

    References
    ----------
    Hopkins 1964, Eqs. 12-28, Tables 13-19.

    Examples
    --------
    >>> t = keq_terms(HysteresisLimiter(0.5, 0.12), 1.0)
    >>> round(t.W, 4), round(t.X, 4), round(t.Y, 4), round(t.Z, 4)   # Table 13, sigma = 1
    (0.0478, 0.4522, 0.1915, 0.3085)
    """
    if not isinstance(element, HysteresisLimiter):
        raise ValueError(
            f"element must be a HysteresisLimiter for keq_terms, got {type(element).__name__}"
        )
    s = float(positive_array("sigma", sigma))
    return KeqTerms.exact(element.dropout / s, element.level / s)


# ------------------------------------------------------------------------------------------
# the split of the band between the two branches
# ------------------------------------------------------------------------------------------
def _log_scale(u: np.ndarray | float) -> np.ndarray:
    """log of s(u) = int_0^u exp(v^2/2) dv = sqrt(2) exp(u^2/2) D(u/sqrt(2)), u > 0."""
    u = np.asarray(u, dtype=float)
    return 0.5 * u * u + np.log(_SQRT2 * scipy.special.dawsn(u / _SQRT2))


def _held_probability_ou(u: np.ndarray | float, x1: float, x2: float) -> np.ndarray:
    """h(u): probability of the held branch at normalised input u in (x1, x2), OU process."""
    u = np.clip(np.asarray(u, dtype=float), x1, x2)
    l1, l2 = _log_scale(x1), _log_scale(x2)
    num = np.exp(_log_scale(u) - l2) - np.exp(l1 - l2)
    return num / -np.expm1(l1 - l2)


def _held_probability_scalar(x1: float, x2: float) -> Callable[[float], float]:
    """``u -> float(_held_probability_ou(u, x1, x2))`` for one float ``u`` at a time.

    The quadratures over the band evaluate ``h`` at hundreds of points with the same barriers:
    the barriers' log-scales are computed once here instead of at every point. The arithmetic
    is the same sequence of the same numpy operations (each on one float), so the values are
    those of :func:`_held_probability_ou`.
    """
    l1, l2 = _log_scale(x1), _log_scale(x2)
    off = np.exp(l1 - l2)
    den = -np.expm1(l1 - l2)

    def h(u: float) -> float:
        u = x1 if u < x1 else x2 if u > x2 else u
        return float((np.exp(_log_scale(u) - l2) - off) / den)

    return h


def branch_probability(
    element: HysteresisLimiter,
    sigma: float,
    y: float | np.ndarray,
    *,
    split: str = "hopkins",
    sampling_step: float = 0.0,
) -> np.ndarray | float:
    """Probability that the limiter is on its held (saturated) branch when the input is ``y``.

    Zero for ``|y| <= S1`` (the element has dropped out), one for ``|y| >= S2``; in the band
    ``S1 < |y| < S2`` it is Hopkins' constant ``T = m/(1+m)`` (``split="hopkins"``, Eqs. 12-15)
    or, for a Gaussian process with the first-order spectrum of Eq. 30 in continuous time, the
    exact ``h(|y|) = (s(|y|) - s(S1)) / (s(S2) - s(S1))`` with
    ``s(y) = int_0^y exp(v^2/(2 sigma^2)) dv`` (``split="first_order"``).

    Parameters
    ----------
    element : HysteresisLimiter
    sigma : float
        Input rms value (> 0).
    y : float or array_like
        Input values.
    split : {"hopkins", "first_order"}
    sampling_step : float
        ``w_c dt`` (>= 0) of an element that sees the first-order process only every ``dt``
        (``split="first_order"`` only): the barriers of ``h`` are moved outwards by
        ``0.5826 sigma sqrt(2 (1 - exp(-w_c dt)))``, Siegmund's discrete-monitoring
        correction, accurate to first order in ``sqrt(w_c dt)``. 0 is continuous time.

    Returns
    -------
    float or ndarray

    References
    ----------
    Hopkins 1964, Eqs. 12-15 (the ratio m), Figs. 34-36.

    Examples
    --------
    >>> hl = HysteresisLimiter(0.5, 0.12)
    >>> round(branch_probability(hl, 0.5, 0.3), 4)        # Hopkins: T, the same for all y
    0.2106
    >>> round(branch_probability(hl, 0.5, 0.3, split="first_order"), 4)
    0.4154
    >>> round(branch_probability(hl, 0.5, 0.3, split="first_order", sampling_step=0.002), 4)
    0.4119
    """
    if not isinstance(element, HysteresisLimiter):
        raise ValueError(
            "element must be a HysteresisLimiter for branch_probability, "
            f"got {type(element).__name__}"
        )
    split = one_of("split", split, _SPLITS)
    s = float(positive_array("sigma", sigma))
    a = np.abs(np.asarray(y, dtype=float))
    x1, x2 = element.dropout / s, element.level / s
    b1, b2 = _held_barriers(x1, x2, split, sampling_step, "branch_probability")
    if split == "hopkins":
        inner = np.full(a.shape, KeqTerms.exact(x1, x2).T)
    else:
        inner = _held_probability_ou(a / s, b1, b2)
    p = np.where(a <= element.dropout, 0.0, np.where(a >= element.level, 1.0, inner))
    return float(p) if np.ndim(y) == 0 else p


def held_fraction(
    element: HysteresisLimiter, sigma: float, *, split: str = "hopkins", sampling_step: float = 0.0
) -> float:
    """Fraction of the time in the band ``S1 < |y| < S2`` that the limiter spends held.

    Hopkins' model gives ``T = m/(1+m)`` (Eqs. 12-15); the first-order split gives
    ``int h(y) P(y) dy / int P(y) dy`` over the band. :func:`keq_monte_carlo` measures it
    (``band_fraction``).

    Parameters
    ----------
    element : HysteresisLimiter
    sigma : float
        Input rms value (> 0).
    split : {"hopkins", "first_order"}
    sampling_step : float
        ``w_c dt`` of a sampled element (see :func:`branch_probability`); 0 is continuous time.

    Returns
    -------
    float

    References
    ----------
    Hopkins 1964, Eqs. 12-15.

    Examples
    --------
    >>> hl = HysteresisLimiter(0.5, 0.12)
    >>> round(held_fraction(hl, 0.5), 4), round(held_fraction(hl, 0.5, split="first_order"), 4)
    (0.2106, 0.422)
    >>> round(held_fraction(hl, 0.5, split="first_order", sampling_step=0.002), 4)
    0.418
    """
    if not isinstance(element, HysteresisLimiter):
        raise ValueError(
            f"element must be a HysteresisLimiter for held_fraction, got {type(element).__name__}"
        )
    split = one_of("split", split, _SPLITS)
    s = float(positive_array("sigma", sigma))
    x1, x2 = element.dropout / s, element.level / s
    b1, b2 = _held_barriers(x1, x2, split, sampling_step, "held_fraction")
    if split == "hopkins":
        return KeqTerms.exact(x1, x2).T
    h = _held_probability_scalar(b1, b2)
    held, _ = scipy.integrate.quad(lambda u: h(u) * _phi(u), x1, x2, epsabs=1e-14)
    return held / (_Phi(x2) - _Phi(x1))


# ------------------------------------------------------------------------------------------
# K_eq
# ------------------------------------------------------------------------------------------
def _truncated_second_moment(x: float) -> float:
    """``Phi(x) - 1/2 - x phi(x) = int_0^x u^2 phi(u) du`` without cancellation.

    The thesis' form (Eq. 28's ``Y - x V``) subtracts two terms that agree to ``O(x^3)`` for a
    small ``x``: at ``x = 1e-6`` it has no correct digit. The integral is
    ``P(3/2, x^2/2) / 2`` (``P`` the regularised lower incomplete gamma function), which
    ``scipy.special.gammainc`` evaluates to full relative precision for every ``x >= 0``.
    """
    return 0.5 * float(scipy.special.gammainc(1.5, 0.5 * x * x))


def _saturation_ratio_sq(x2: float) -> float:
    """(sigma_z/sigma)^2 of a unit-slope limiter at x2 = level/sigma (Eqs. 27-28).

    ``2 (-x2 V + Y + x2^2 Z)`` evaluated as the sum of two positive terms (see
    :func:`_truncated_second_moment`): relative error at rounding level for every ``x2 > 0``.
    """
    return 2.0 * _truncated_second_moment(x2) + 2.0 * x2 * x2 * _Q(x2)


def _compensated_ratio_sq(x1: float, x2: float) -> float:
    """(sigma_z/sigma)^2 of Hopkins' compensated limiter (Eq. 24) without cancellation.

    ``2 [T (W - x1 U) + R (Y - x2 V) + T x2^2 X + R x2^2 Z]`` with the brackets of Eq. 24
    evaluated by :func:`_truncated_second_moment` and ``m = Z / (1/2 + W)`` (Eq. 12).
    """
    Z = _Q(x2)
    m = Z / (1.0 - _Q(x1))
    R, T = 1.0 / (1.0 + m), m / (1.0 + m)
    return 2.0 * (
        T * _truncated_second_moment(x1)
        + R * _truncated_second_moment(x2)
        + x2 * x2 * (T * _Q(x1) + R * Z)
    )


def _band_held_excess(x1: float, x2: float, b1: float, b2: float) -> float:
    """2 int_x1^x2 h(u) (x2^2 - u^2) phi(u) du for the first-order split (h's barriers b1, b2)."""
    h = _held_probability_scalar(b1, b2)
    val, _ = scipy.integrate.quad(
        lambda u: h(u) * (x2 * x2 - u * u) * _phi(u),
        x1,
        x2,
        epsabs=1e-13,
        epsrel=1e-11,
        limit=200,
    )
    return 2.0 * val


def _keq_scalar(element: Element, s: float, split: str, sampling_step: float = 0.0) -> float:
    if isinstance(element, Linear):
        return abs(element.gain)
    if isinstance(element, PiecewiseLinear):  # any drawn characteristic: closed form
        return element.keq(s)
    el = _hopkins_element(element, "keq")
    if isinstance(el, Saturation):
        return el.slope * math.sqrt(_saturation_ratio_sq(el.corner / s))
    x1, x2 = el.dropout / s, el.level / s
    b1, b2 = _held_barriers(x1, x2, split, sampling_step, "keq")
    if split == "hopkins":
        return math.sqrt(_compensated_ratio_sq(x1, x2))
    return math.sqrt(_saturation_ratio_sq(x2) + _band_held_excess(x1, x2, b1, b2))


def _keq_grid(element: Element, s: np.ndarray, split: str) -> np.ndarray:
    """``[_keq_scalar(element, v, split) for v in s]`` for a 1-D array ``s`` of sigma values.

    The closed forms (a linear gain, a saturation, the compensated limiter with Hopkins'
    split) are evaluated in one pass of array operations: the same operations in the same
    order as the scalar functions, element by element (the special functions are the same
    ufuncs; ``math.sqrt`` and ``np.sqrt`` are both correctly rounded), so the values are the
    same. Other elements and the first-order split (a quadrature per value) use the scalar
    function.
    """
    s = np.asarray(s, dtype=float)
    if isinstance(element, Linear):
        return np.full(s.shape, abs(element.gain))
    if isinstance(element, PiecewiseLinear):
        return np.array([_keq_scalar(element, float(v), split) for v in s])
    if isinstance(element, Saturation):
        return element.slope * np.sqrt(_saturation_ratio_sq_array(element.corner / s))
    if isinstance(element, HysteresisLimiter) and split == "hopkins":
        x1, x2 = element.dropout / s, element.level / s
        Z, Q1 = scipy.special.ndtr(-x2), scipy.special.ndtr(-x1)
        m = Z / (1.0 - Q1)
        R, T = 1.0 / (1.0 + m), m / (1.0 + m)
        sq = 2.0 * (
            T * _truncated_second_moment_array(x1)
            + R * _truncated_second_moment_array(x2)
            + x2 * x2 * (T * Q1 + R * Z)
        )
        return np.sqrt(sq)
    return np.array([_keq_scalar(element, float(v), split) for v in s])


def _truncated_second_moment_array(x: np.ndarray) -> np.ndarray:
    """:func:`_truncated_second_moment` of each entry of ``x``."""
    return 0.5 * scipy.special.gammainc(1.5, 0.5 * x * x)


def _saturation_ratio_sq_array(x2: np.ndarray) -> np.ndarray:
    """:func:`_saturation_ratio_sq` of each entry of ``x2``."""
    return 2.0 * _truncated_second_moment_array(x2) + 2.0 * x2 * x2 * scipy.special.ndtr(-x2)


def keq(
    element: Element,
    sigma: float | np.ndarray,
    *,
    split: str = "hopkins",
    sampling_step: float = 0.0,
) -> float | np.ndarray:
    """Equivalent gain ``K_eq = sigma_z / sigma`` for a zero-mean Gaussian input of rms ``sigma``.

    Parameters
    ----------
    element : HysteresisLimiter, Saturation, PiecewiseLinear or Linear
        ``HysteresisLimiter(S2, S1)`` is Hopkins' compensated element (Eqs. 12-24),
        ``Saturation(S2)`` the uncompensated one (Eqs. 25-28; any slope); a
        :class:`~nlservo.PiecewiseLinear` characteristic has the closed form of
        :meth:`nlservo.PiecewiseLinear.keq`.
    sigma : float or array_like
        Input rms value(s), > 0 (the limit ``sigma -> 0`` is the slope of the linear part).
    split : {"hopkins", "first_order"}
        How the hysteresis band is shared between the two branches: Hopkins' constant ratio m
        (Eq. 12), or the exact split for the first-order (Ornstein-Uhlenbeck) spectrum of
        Eq. 30 in continuous time, any bandwidth (see :func:`branch_probability`). Single-valued
        elements ignore it.
    sampling_step : float
        ``w_c dt`` of a sampled element, first-order split only (see
        :func:`branch_probability`); 0 is continuous time.

    Returns
    -------
    float or ndarray
        Same shape as ``sigma``.

    Raises
    ------
    ValueError
        If ``sigma`` is not finite and > 0, ``split`` is unknown, or the element has no closed
        form (use :func:`keq_monte_carlo`).

    Notes
    -----
    Hopkins' closed form, with ``x1 = S1/sigma``, ``x2 = S2/sigma`` (Eqs. 23-24, re-derived;
    the OCR of Eqs. 20-23 is garbled):
    ``K_eq^2 / 2 = T[-x1 phi(x1) + Phi(x1) - 1/2] + R[-x2 phi(x2) + Phi(x2) - 1/2]
    + T x2^2 Q(x1) + R x2^2 Q(x2)``. The first-order split replaces the constant ``T`` in the
    band by ``h(y)`` and needs one quadrature.

    References
    ----------
    Hopkins 1964, Eqs. 12-28, Tables 13-20, Fig. 40a.

    Examples
    --------
    >>> hl, sat = HysteresisLimiter(0.5, 0.12), Saturation(0.5)
    >>> round(keq(hl, 1.0), 4), round(keq(sat, 1.0), 4)        # Table 20: 0.450, 0.430
    (0.4473, 0.4303)
    >>> round(keq(hl, 1.0, split="first_order"), 4)
    0.4466
    >>> keq(sat, [0.25, 0.5]).round(4)
    array([0.9594, 0.7184])
    """
    split = one_of("split", split, _SPLITS)
    s = positive_array("sigma", sigma)
    out = np.array(
        [_keq_scalar(element, float(v), split, sampling_step) for v in s.ravel()]
    ).reshape(s.shape)
    return float(out) if np.ndim(sigma) == 0 else out
