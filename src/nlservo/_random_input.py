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

The closed loop (V.C, Eqs. 29-35): ``E/R = s(s + 2 zeta)/(s^2 + 2 zeta s + K_eq)`` and the input
spectrum ``Phi_R = 1/(1 + omega^2)`` of Eq. 30 give the mean-square error of Eq. 35,

    sigma_E^2 = (K_eq + 2 zeta (1 + 2 zeta)) / (4 zeta (1 + 2 zeta + K_eq)),

least in ``zeta`` at ``zeta = 1/2 + sqrt(2 + K_eq)/2`` (Eqs. 36-38).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.optimize
import scipy.special
import scipy.stats

from ._elements import Element, HysteresisLimiter, Linear, Saturation
from ._lti import as_state_space
from ._random_process import SPECTRA, GaussianSpectrum, as_generator

__all__ = [
    "EQ30",
    "KeqTerms",
    "keq_terms",
    "keq",
    "branch_probability",
    "held_fraction",
    "OutputDensity",
    "output_density",
    "KeqEstimate",
    "keq_monte_carlo",
    "error_spectrum",
    "brown_nilsson_i3",
    "rms_error",
    "zeta_least_error",
    "OperatingPoint",
    "operating_point",
    "least_error_operating_point",
    "SampledLoop",
    "simulate_sampled_loop",
    "RandomLoopResult",
    "simulate_random_loop",
    "loop_difference",
    "HistogramCheck",
]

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
def _sigma_values(sigma: float | np.ndarray, name: str = "sigma") -> np.ndarray:
    s = np.asarray(sigma, dtype=float)
    if s.size == 0:
        raise ValueError(f"{name} must not be empty")
    if not np.all(np.isfinite(s)) or np.any(s <= 0.0):
        bad = s[~(np.isfinite(s) & (s > 0))].ravel()[0]
        raise ValueError(f"{name} must be finite and > 0, got {bad!r}")
    return s


def _check_split(split: str) -> str:
    if split not in _SPLITS:
        raise ValueError(f"split must be one of {_SPLITS}, got {split!r}")
    return split


def _check_keq(k: float, name: str = "keq") -> float:
    k = float(k)
    if not math.isfinite(k) or k < 0.0:
        raise ValueError(f"{name} must be a finite number >= 0, got {k!r}")
    return k


def _check_zeta(z: float) -> float:
    z = float(z)
    if math.isnan(z) or z <= 0.0:
        raise ValueError(f"zeta must be > 0 (np.inf allowed for the limit), got {z!r}")
    return z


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
    s = float(_sigma_values(sigma))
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
    split = _check_split(split)
    s = float(_sigma_values(sigma))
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
    split = _check_split(split)
    s = float(_sigma_values(sigma))
    x1, x2 = element.dropout / s, element.level / s
    b1, b2 = _held_barriers(x1, x2, split, sampling_step, "held_fraction")
    if split == "hopkins":
        return KeqTerms.exact(x1, x2).T
    held, _ = scipy.integrate.quad(
        lambda u: float(_held_probability_ou(u, b1, b2)) * _phi(u), x1, x2, epsabs=1e-14
    )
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
    val, _ = scipy.integrate.quad(
        lambda u: float(_held_probability_ou(u, b1, b2)) * (x2 * x2 - u * u) * _phi(u),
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
    el = _hopkins_element(element, "keq")
    if isinstance(el, Saturation):
        return el.slope * math.sqrt(_saturation_ratio_sq(el.corner / s))
    x1, x2 = el.dropout / s, el.level / s
    b1, b2 = _held_barriers(x1, x2, split, sampling_step, "keq")
    if split == "hopkins":
        return math.sqrt(_compensated_ratio_sq(x1, x2))
    return math.sqrt(_saturation_ratio_sq(x2) + _band_held_excess(x1, x2, b1, b2))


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
    element : HysteresisLimiter, Saturation or Linear
        ``HysteresisLimiter(S2, S1)`` is Hopkins' compensated element (Eqs. 12-24),
        ``Saturation(S2)`` the uncompensated one (Eqs. 25-28; any slope).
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
    split = _check_split(split)
    s = _sigma_values(sigma)
    out = np.array(
        [_keq_scalar(element, float(v), split, sampling_step) for v in s.ravel()]
    ).reshape(s.shape)
    return float(out) if np.ndim(sigma) == 0 else out


# ------------------------------------------------------------------------------------------
# the output density, Eqs. 16-19
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class OutputDensity:
    """Output density ``P(z)`` of a limiter for a Gaussian input: a continuous part plus atoms.

    The continuous part lives on ``|z| < level``; the output sits at ``+level`` and ``-level``
    with probability :attr:`atom_mass` each (the Dirac terms of Eqs. 16-18). For the
    compensated limiter the density is the sum of the parts seen by the upper characteristic
    (Fig. 35, :meth:`upper`, Eq. 16) and the lower one (Fig. 36, :meth:`lower`, Eq. 17).

    Attributes
    ----------
    sigma : float
        Input rms value.
    level : float
        Output limit ``S2`` (the atoms sit at ``+-level``).
    dropout : float or None
        ``S1`` for the compensated limiter, None for plain saturation.
    slope : float
        Slope of the linear part.
    split : str
        ``"hopkins"`` or ``"first_order"`` (see :func:`keq`).
    atom_mass_upper, atom_mass_lower : float
        Mass at ``+level`` contributed by the upper (held) and lower characteristics.
    sampling_step : float
        ``w_c dt`` of a sampled element (see :func:`branch_probability`); 0 is continuous time.

    References
    ----------
    Hopkins 1964, Eqs. 16-19, Figs. 37-39.
    """

    sigma: float
    level: float
    dropout: float | None
    slope: float
    split: str
    atom_mass_upper: float
    atom_mass_lower: float
    _T: float = field(repr=False, default=0.0)
    sampling_step: float = 0.0

    @property
    def atom_location(self) -> float:
        return self.level

    @property
    def atom_mass(self) -> float:
        """Probability of ``z = +level`` (the same for ``-level``)."""
        return self.atom_mass_upper + self.atom_mass_lower

    def _p(self, y: np.ndarray) -> np.ndarray:
        return np.exp(-0.5 * (y / self.sigma) ** 2) / (self.sigma * math.sqrt(2 * math.pi))

    def _held(self, a: np.ndarray) -> np.ndarray:
        """Probability of the held branch for |y| = a inside the band."""
        if self.split == "hopkins":
            return np.full(a.shape, self._T)
        x1, x2 = self.dropout / self.sigma, self.level / self.sigma
        b1, b2 = _held_barriers(x1, x2, self.split, self.sampling_step, "OutputDensity")
        return _held_probability_ou(a / self.sigma, b1, b2)

    def upper(self, z: float | np.ndarray) -> np.ndarray:
        """Continuous part of ``P_U(z)`` (Eq. 16): the held branch, below the dropout point."""
        a = np.abs(np.asarray(z, dtype=float))
        if self.dropout is None:
            return np.zeros(a.shape)
        if self.split == "hopkins":
            return np.where(a < self.dropout, self._T * self._p(a), 0.0)
        # first-order split: below S1 every sample is on the linear branch
        return np.zeros(a.shape)

    def lower(self, z: float | np.ndarray) -> np.ndarray:
        """Continuous part of ``P_L(z)`` (Eq. 17): the linear branch."""
        a = np.abs(np.asarray(z, dtype=float))
        inside = a < self.level
        if self.dropout is None:
            y = a / self.slope
            return np.where(inside, self._p(y) / self.slope, 0.0)
        if self.split == "hopkins":
            return np.where(inside, (1 - self._T) * self._p(a), 0.0)
        band = (a > self.dropout) & inside
        w = np.where(band, 1.0 - self._held(np.clip(a, self.dropout, self.level)), 1.0)
        return np.where(inside, w * self._p(a), 0.0)

    def continuous(self, z: float | np.ndarray) -> np.ndarray:
        """Continuous part of ``P(z)`` (Eq. 18), an even function."""
        return self.upper(z) + self.lower(z)

    def _cont_mass(self, a: float, b: float) -> float:
        """Integral of the continuous part over [a, b] with 0 <= a <= b."""
        if self.dropout is None:
            hi = min(b, self.level) / self.slope
            lo = min(a, self.level) / self.slope
            return _Phi(hi / self.sigma) - _Phi(lo / self.sigma)
        S1, S2 = self.dropout, self.level

        def gauss(lo: float, hi: float) -> float:
            return _Phi(hi / self.sigma) - _Phi(lo / self.sigma) if hi > lo else 0.0

        inner = gauss(min(a, S1), min(b, S1))
        lo, hi = max(a, S1), min(b, S2)
        if hi <= lo:
            band = 0.0
        elif self.split == "hopkins":
            band = (1 - self._T) * gauss(lo, hi)
        else:
            band, _ = scipy.integrate.quad(
                lambda y: float(1 - self._held(np.array(y))) * float(self._p(np.array(y))),
                lo,
                hi,
                epsabs=1e-13,
            )
        return inner + band

    def interval_probability(self, a: float, b: float) -> float:
        """``P(a <= z < b)``, continuous part and atoms included (``a < b``).

        Keep the edges off ``+-level`` when comparing with a histogram (the atoms sit there).
        """
        a, b = float(a), float(b)
        if not (a < b):
            raise ValueError(f"need a < b, got a = {a!r}, b = {b!r}")
        if b <= 0:
            return self.interval_probability(-b, -a) if a < 0 else 0.0
        if a < 0:
            return self._cont_mass(0.0, -a) + self._cont_mass(0.0, b) + self._atoms_in(a, b)
        return self._cont_mass(a, b) + self._atoms_in(a, b)

    def _atoms_in(self, a: float, b: float) -> float:
        m = 0.0
        for loc in (-self.level, self.level):
            if a <= loc < b:
                m += self.atom_mass
        return m

    def histogram_check(self, estimate: KeqEstimate, *, alpha: float = 0.01) -> HistogramCheck:
        """Compare a Monte-Carlo output histogram with this density, bin by bin.

        Each bin's Monte-Carlo probability is the mean over independent realisations, so
        ``t = (p_MC - p) / se`` follows Student's t with ``n_chains - 1`` degrees of freedom
        when the density is right. The bins are tested together with Bonferroni's
        correction, which holds whatever the correlation between bins: the density is
        accepted at family-wise level ``alpha`` if every ``|t|`` is below
        ``t_{n-1}(1 - alpha / (2 n_bins))``.

        Parameters
        ----------
        estimate : KeqEstimate
            From :func:`keq_monte_carlo` with ``bins`` (keep the edges off ``+-level``).
        alpha : float
            Family-wise level, in (0, 1).

        Returns
        -------
        HistogramCheck

        Examples
        --------
        >>> sat = Saturation(0.5)
        >>> est = keq_monte_carlo(sat, 0.5, duration=100.0, n_chains=8, seed=1,
        ...                       bins=[-0.6, -0.499, -0.25, 0.0, 0.25, 0.499, 0.6])
        >>> output_density(sat, 0.5).histogram_check(est).accepted
        True
        """
        if estimate.bin_edges is None:
            raise ValueError("estimate has no histogram: call keq_monte_carlo with bins=...")
        alpha = float(alpha)
        if not (0.0 < alpha < 1.0):
            raise ValueError(f"alpha must lie in (0, 1), got {alpha!r}")
        edges = estimate.bin_edges
        expected = np.array(
            [self.interval_probability(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True)]
        )
        diff = estimate.bin_probability - expected
        se = estimate.bin_probability_se
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(se > 0, diff / np.where(se > 0, se, 1.0), np.where(diff == 0, 0.0, np.inf))
        n, dof = t.size, estimate.n_chains - 1
        worst = int(np.argmax(np.abs(t)))
        tmax = float(abs(t[worst]))
        return HistogramCheck(
            edges=edges,
            expected=expected,
            observed=estimate.bin_probability,
            se=se,
            t=t,
            max_abs_t=tmax,
            worst_bin=worst,
            threshold=float(scipy.stats.t.ppf(1.0 - alpha / (2 * n), dof)),
            p_value=float(min(1.0, 2 * n * scipy.stats.t.sf(tmax, dof))),
            alpha=alpha,
        )

    def total_mass(self) -> float:
        """Continuous part plus atoms; 1 up to rounding."""
        return 2 * self._cont_mass(0.0, self.level) + 2 * self.atom_mass

    def mean_square(self) -> float:
        """``sigma_z^2 = 2 int_0^inf z^2 P(z) dz`` (Eq. 20), by quadrature of the density."""
        cont, _ = scipy.integrate.quad(
            lambda z: z * z * float(self.continuous(z)),
            0.0,
            self.level,
            points=[self.dropout] if self.dropout else None,
            epsabs=1e-14,
            epsrel=1e-12,
            limit=200,
        )
        return 2 * cont + 2 * self.atom_mass * self.level**2


@dataclass(frozen=True)
class HistogramCheck:
    """A Monte-Carlo histogram against an output density (:meth:`OutputDensity.histogram_check`).

    Attributes
    ----------
    edges : ndarray
        Bin edges.
    expected, observed, se : ndarray
        Bin probabilities of the density, of the Monte Carlo, and the latter's standard errors.
    t : ndarray
        ``(observed - expected) / se`` per bin.
    max_abs_t : float
        Largest ``|t|``, in bin ``worst_bin``.
    worst_bin : int
    threshold : float
        Bonferroni threshold on ``|t|`` at family-wise level ``alpha``.
    p_value : float
        Bonferroni-adjusted p-value of the largest ``|t|`` (``min(1, 2 n P(T > |t|))``).
    alpha : float
    """

    edges: np.ndarray
    expected: np.ndarray
    observed: np.ndarray
    se: np.ndarray
    t: np.ndarray
    max_abs_t: float
    worst_bin: int
    threshold: float
    p_value: float
    alpha: float

    @property
    def accepted(self) -> bool:
        """Every bin within the threshold (the density is not rejected at level ``alpha``)."""
        return self.max_abs_t < self.threshold


def output_density(
    element: HysteresisLimiter | Saturation,
    sigma: float,
    *,
    split: str = "hopkins",
    sampling_step: float = 0.0,
) -> OutputDensity:
    """Output density ``P(z)`` of Hopkins' limiters for a Gaussian input of rms ``sigma``.

    Parameters
    ----------
    element : HysteresisLimiter or Saturation
    sigma : float
        Input rms value (> 0).
    split : {"hopkins", "first_order"}
        The split of the hysteresis band (see :func:`keq`).
    sampling_step : float
        ``w_c dt`` of a sampled element, first-order split only (see
        :func:`branch_probability`); 0 is continuous time.

    Returns
    -------
    OutputDensity

    Notes
    -----
    Eq. 18, re-derived (the OCR misprints the conditions of the Dirac terms as ``z < S2``):
    ``P(z) = P(y=z)`` for ``|z| < S1``, ``P(z) = P(y=z)/(1+m)`` for ``S1 < |z| < S2``, and at
    ``z = S2`` the mass ``[m/(1+m)] P(y > S1) + [1/(1+m)] P(y > S2)``.

    References
    ----------
    Hopkins 1964, Eqs. 16-19, Figs. 37-39.

    Examples
    --------
    >>> d = output_density(HysteresisLimiter(0.5, 0.12), 0.5)
    >>> round(d.atom_mass, 4), round(d.total_mass(), 12)   # the atom mass equals T
    (0.2106, 1.0)
    >>> round(d.mean_square() ** 0.5 / 0.5, 4)       # = K_eq
    0.7608
    """
    el = _hopkins_element(element, "output_density")
    split = _check_split(split)
    s = float(_sigma_values(sigma))
    if isinstance(el, Saturation):
        q = _Q(el.corner / s)
        return OutputDensity(s, el.level, None, el.slope, split, 0.0, q)
    x1, x2 = el.dropout / s, el.level / s
    b1, b2 = _held_barriers(x1, x2, split, sampling_step, "output_density")
    terms = KeqTerms.exact(x1, x2)
    if split == "hopkins":
        up, low = terms.T * terms.X, terms.R * terms.Z
        return OutputDensity(s, el.level, el.dropout, 1.0, split, up, low, terms.T)
    held, _ = scipy.integrate.quad(
        lambda u: float(_held_probability_ou(u, b1, b2)) * _phi(u), x1, x2, epsabs=1e-14
    )
    return OutputDensity(
        s, el.level, el.dropout, 1.0, split, held, terms.Z, sampling_step=float(sampling_step)
    )


# ------------------------------------------------------------------------------------------
# Monte-Carlo K_eq through the actual stateful element
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class KeqEstimate:
    """A Monte-Carlo estimate of ``K_eq`` with its statistics.

    Attributes
    ----------
    keq, keq_se : float
        ``sqrt(mean z^2) / sigma`` and its standard error (from independent realisations).
    ci95 : tuple of float
        95 % confidence interval (Student t over the realisations).
    cross_gain, cross_gain_se : float
        Booton's gain ``E[y z] / E[y^2]`` (not Hopkins' K_eq; shown for comparison).
    branch_fractions : dict of str to float
        Fraction of the samples spent on each branch.
    band_fraction, band_fraction_se : float or None
        Compensated limiter only: fraction of the samples with ``S1 < |y| < S2`` on a held
        branch, the quantity Hopkins models by ``T = m/(1+m)``.
    hopkins_T : float or None
        Hopkins' ``T`` at this ``sigma`` (Eq. 15), for comparison with ``band_fraction``.
    band_edges, band_probability, band_probability_se : ndarray or None
        With ``band_bins > 0``: the held fraction conditional on ``|y|`` in bins of the band.
    bin_edges, bin_probability, bin_probability_se : ndarray or None
        With ``bins``: the output histogram as probabilities per bin ``[a, b)``.
    sigma : float
    spectrum : GaussianSpectrum
    dt : float
    n_chains, n_samples : int
        Independent realisations and the samples kept in each (after the burn-in).
    """

    keq: float
    keq_se: float
    ci95: tuple[float, float]
    cross_gain: float
    cross_gain_se: float
    branch_fractions: dict[str, float]
    band_fraction: float | None
    band_fraction_se: float | None
    hopkins_T: float | None
    sigma: float
    spectrum: GaussianSpectrum
    dt: float
    n_chains: int
    n_samples: int
    band_edges: np.ndarray | None = None
    band_probability: np.ndarray | None = None
    band_probability_se: np.ndarray | None = None
    bin_edges: np.ndarray | None = None
    bin_probability: np.ndarray | None = None
    bin_probability_se: np.ndarray | None = None


def _mean_se(x: np.ndarray) -> tuple[float, float]:
    return float(np.mean(x)), float(np.std(x, ddof=1) / math.sqrt(x.size))


def _ratio_se(num: np.ndarray, den: np.ndarray) -> tuple[float, float]:
    """Pooled ratio sum(num)/sum(den) over independent chains, with its delta-method SE."""
    tot = den.sum()
    if tot <= 0:
        return math.nan, math.nan
    r = num.sum() / tot
    k = num.size
    resid = num - r * den
    se = math.sqrt(np.sum(resid**2) / (k * (k - 1))) / (tot / k)
    return float(r), float(se)


def _element_codes(element: Element, e: np.ndarray) -> tuple[np.ndarray, list[str]]:
    names = list(element.branches)
    code0 = names.index(element.initial_branch(float(e[0])))
    return element._state_sequence(e, code0), names


def keq_monte_carlo(
    element: Element,
    sigma: float,
    *,
    spectrum: str = "first_order",
    bandwidth: float = 1.0,
    dt: float | None = None,
    duration: float | None = None,
    n_chains: int = 16,
    burn_in: float | None = None,
    band_bins: int = 0,
    bins: np.ndarray | None = None,
    seed: int | np.random.Generator = 0,
) -> KeqEstimate:
    """Estimate ``K_eq`` by passing a stationary Gaussian process through the stateful element.

    Parameters
    ----------
    element : Element
        Any element of :mod:`nlservo` (its vectorised stateful ``output`` is used).
    sigma : float
        rms value of the input process (> 0).
    spectrum : {"first_order", "second_order", "gaussian", "band_limited"}
        Spectral shape (see :class:`GaussianSpectrum`); ``"first_order"`` is Eq. 30.
    bandwidth : float
        Corner frequency of the spectrum (> 0).
    dt : float, optional
        Sampling step (default ``0.005 / bandwidth``). The element sees the process only at
        the samples: for the first-order process, which is not differentiable, crossings
        between samples are missed and the band split converges like ``sqrt(dt)``.
    duration : float, optional
        Length of each realisation after the burn-in (default ``400`` correlation times).
    n_chains : int
        Independent realisations (>= 2); the standard errors are their spread.
    burn_in : float, optional
        Initial stretch discarded so the element forgets its rest state (default 10
        correlation times).
    band_bins : int
        If > 0, also estimate the held fraction conditional on ``|y|`` in that many bins of
        the band ``(S1, S2)`` (compensated limiter only).
    bins : array_like, optional
        Edges for an output histogram (probabilities per bin ``[a, b)``).
    seed : int or numpy.random.Generator

    Returns
    -------
    KeqEstimate

    References
    ----------
    Hopkins 1964, Section V.B (the definition of K_eq), Eqs. 12-15 (the ratio m it tests).

    Examples
    --------
    >>> est = keq_monte_carlo(Saturation(0.5), 1.0, duration=200.0, n_chains=8, seed=3)
    >>> abs(est.keq - keq(Saturation(0.5), 1.0)) < 4 * est.keq_se
    True
    """
    s = float(_sigma_values(sigma))
    if spectrum not in SPECTRA:
        raise ValueError(f"spectrum must be one of {SPECTRA}, got {spectrum!r}")
    sp = GaussianSpectrum(spectrum, bandwidth, s)
    dt = sp.check_step(0.005 / sp.bandwidth if dt is None else dt)
    tc = sp.correlation_time
    duration = 400.0 * tc if duration is None else float(duration)
    burn_in = 10.0 * tc if burn_in is None else float(burn_in)
    if not math.isfinite(duration) or duration <= 0:
        raise ValueError(f"duration must be a finite number > 0, got {duration!r}")
    if not math.isfinite(burn_in) or burn_in < 0:
        raise ValueError(f"burn_in must be a finite number >= 0, got {burn_in!r}")
    if isinstance(n_chains, bool) or not isinstance(n_chains, int | np.integer) or n_chains < 2:
        raise ValueError(f"n_chains must be an integer >= 2, got {n_chains!r}")
    n_keep = int(round(duration / dt))
    n_burn = int(round(burn_in / dt))
    if n_keep < 10:
        raise ValueError(f"duration / dt must give at least 10 samples, got {n_keep}")
    is_hl = isinstance(element, HysteresisLimiter)
    if band_bins and not is_hl:
        raise ValueError("band_bins needs a HysteresisLimiter (the band is S1 < |y| < S2)")
    if isinstance(band_bins, bool) or not isinstance(band_bins, int | np.integer) or band_bins < 0:
        raise ValueError(f"band_bins must be an integer >= 0, got {band_bins!r}")
    edges = None if bins is None else np.asarray(bins, dtype=float)
    if edges is not None and (edges.ndim != 1 or edges.size < 2 or np.any(np.diff(edges) <= 0)):
        raise ValueError("bins must be a strictly increasing 1-D array of at least two edges")

    rng = as_generator(seed)
    k = int(n_chains)
    m2z = np.empty(k)
    myz = np.empty(k)
    m2y = np.empty(k)
    names = list(element.branches)
    counts = np.zeros((k, len(names)))
    band_n = np.zeros(k)
    band_h = np.zeros(k)
    bedges = None
    if band_bins:
        bedges = np.linspace(element.dropout, element.level, int(band_bins) + 1)
        bn = np.zeros((k, band_bins))
        bh = np.zeros((k, band_bins))
    hist = None if edges is None else np.zeros((k, edges.size - 1))
    # Generate chain by chain (bounded memory); each chain has its own stream.
    streams = rng.spawn(k)
    gains = np.array([element.branches[n].gain for n in names])
    offs = np.array([element.branches[n].offset for n in names])
    for c in range(k):
        y = sp.sample(n_burn + n_keep, dt, seed=streams[c])
        code, _ = _element_codes(element, y)
        z = gains[code] * y + offs[code]
        y, z, code = y[n_burn:], z[n_burn:], code[n_burn:]
        m2z[c], myz[c], m2y[c] = np.mean(z * z), np.mean(y * z), np.mean(y * y)
        counts[c] = np.bincount(code, minlength=len(names)) / code.size
        if is_hl:
            a = np.abs(y)
            inband = (a > element.dropout) & (a < element.level)
            held = code != names.index("linear")
            band_n[c] = np.count_nonzero(inband)
            band_h[c] = np.count_nonzero(inband & held)
            if band_bins:
                idx = np.clip(np.searchsorted(bedges, a[inband]) - 1, 0, band_bins - 1)
                bn[c] = np.bincount(idx, minlength=band_bins)
                bh[c] = np.bincount(idx, weights=held[inband].astype(float), minlength=band_bins)
        if hist is not None:
            hist[c] = np.histogram(z, bins=edges)[0] / z.size
    mz, mz_se = _mean_se(m2z)
    K = math.sqrt(mz) / s
    K_se = mz_se / (2 * K * s * s)
    tq = float(scipy.stats.t.ppf(0.975, k - 1))
    cross, cross_se = _ratio_se(myz, m2y)
    bf = bf_se = hop_T = None
    bprob = bprob_se = None
    if is_hl:
        bf, bf_se = _ratio_se(band_h, band_n)
        hop_T = KeqTerms.exact(element.dropout / s, element.level / s).T
        if band_bins:
            pr = [_ratio_se(bh[:, j], bn[:, j]) for j in range(band_bins)]
            bprob = np.array([p[0] for p in pr])
            bprob_se = np.array([p[1] for p in pr])
    hp = hse = None
    if hist is not None:
        hp = hist.mean(axis=0)
        hse = hist.std(axis=0, ddof=1) / math.sqrt(k)
    return KeqEstimate(
        keq=K,
        keq_se=K_se,
        ci95=(K - tq * K_se, K + tq * K_se),
        cross_gain=cross,
        cross_gain_se=cross_se,
        branch_fractions={n: float(v) for n, v in zip(names, counts.mean(axis=0), strict=True)},
        band_fraction=bf,
        band_fraction_se=bf_se,
        hopkins_T=hop_T,
        sigma=s,
        spectrum=sp,
        dt=dt,
        n_chains=k,
        n_samples=n_keep,
        band_edges=bedges,
        band_probability=bprob,
        band_probability_se=bprob_se,
        bin_edges=edges,
        bin_probability=hp,
        bin_probability_se=hse,
    )


# ------------------------------------------------------------------------------------------
# Eqs. 29-38: the quasi-linear closed loop
# ------------------------------------------------------------------------------------------
def error_spectrum(
    omega: float | np.ndarray,
    keq: float,
    zeta: float,
    *,
    input: GaussianSpectrum | None = None,  # noqa: A002
) -> np.ndarray:
    """Error spectrum ``Phi_E = |E/R(j omega)|^2 Phi_R(omega)`` of the quasi-linear loop (Eq. 31).

    ``E/R = s (s + 2 zeta) / (s^2 + 2 zeta s + K_eq)`` (Eq. 29, Fig. 41, normalised
    ``omega_0 = 1``).

    Parameters
    ----------
    omega : float or array_like
        Frequencies (rad per time unit).
    keq : float
        Equivalent gain (>= 0).
    zeta : float
        Damping ratio (> 0; ``np.inf`` for the limit, where ``E = R``).
    input : GaussianSpectrum, optional
        Input spectrum (default :data:`EQ30`, Hopkins' ``1/(1 + omega^2)``).

    Returns
    -------
    ndarray

    References
    ----------
    Hopkins 1964, Eqs. 29-31.

    Examples
    --------
    >>> round(float(error_spectrum(1.0, 1.0, 0.5)), 12)   # (2 / 1) * Phi_R(1) = 2 * 0.5
    1.0
    """
    k, z = _check_keq(keq), _check_zeta(zeta)
    sp = _check_input(input)
    w = np.asarray(omega, dtype=float)
    phi_r = sp.density(w)
    if math.isinf(z):
        return np.asarray(phi_r, dtype=float)
    s = 1j * w
    ratio = np.abs(s * (s + 2 * z)) ** 2 / np.abs(s * s + 2 * z * s + k) ** 2
    return ratio * phi_r


def brown_nilsson_i3(a: tuple[complex, ...], b: tuple[complex, ...]) -> float:
    """Brown and Nilsson's integral ``I_3`` (Hopkins Eq. 34).

    ``I_3 = (-a2 b0 + a0 b1 - a0 a1 b2 / a3) / (2 a0 (a0 a3 - a1 a2))`` for
    ``h(x) = a0 x^3 + a1 x^2 + a2 x + a3`` and ``g(x) = b0 x^4 + b1 x^2 + b2``; the coefficients
    may be complex (Hopkins' Eq. 33 writes them in ``omega``: ``a0 = -j``, ...).

    Parameters
    ----------
    a : sequence of 4 complex
    b : sequence of 3 complex

    Returns
    -------
    float
        The (real) value of the integral.

    Raises
    ------
    ValueError
        On wrong lengths, a vanishing denominator (``h`` has roots on the axis or in pairs
        ``x, -x``), ``a3 = 0`` with ``b2 != 0``, or a complex result.

    References
    ----------
    Hopkins 1964, Eqs. 32-34; R. G. Brown and J. W. Nilsson, *Introduction to linear systems
    analysis*, Wiley, 1962.

    Examples
    --------
    Eq. 33 with ``zeta = 1``, ``K_eq = 0.6`` gives Eq. 35, ``6.6 / 14.4``:

    >>> z, K = 1.0, 0.6
    >>> round(brown_nilsson_i3((-1j, -(1 + 2 * z), 1j * (K + 2 * z), K), (1j, 4j * z * z, 0)), 6)
    0.458333
    """
    a = tuple(complex(v) for v in a)
    b = tuple(complex(v) for v in b)
    if len(a) != 4 or len(b) != 3:
        raise ValueError(f"a must have 4 and b 3 coefficients, got {len(a)} and {len(b)}")
    a0, a1, a2, a3 = a
    b0, b1, b2 = b
    den = 2 * a0 * (a0 * a3 - a1 * a2)
    if den == 0:
        raise ValueError("2 a0 (a0 a3 - a1 a2) = 0: h(x) has roots on the axis or pairs x, -x")
    if b2 != 0 and a3 == 0:
        raise ValueError("a3 = 0 with b2 != 0: the integral diverges at x = 0")
    num = -a2 * b0 + a0 * b1 - (a0 * a1 * b2 / a3 if b2 != 0 else 0)
    val = num / den
    if abs(val.imag) > 1e-12 * max(1.0, abs(val.real)):
        raise ValueError(f"I3 = {val} is not real: check the coefficients")
    return float(val.real)


def rms_error(
    keq: float,
    zeta: float,
    *,
    input: GaussianSpectrum | None = None,  # noqa: A002
    method: str = "closed_form",
) -> float:
    """Quasi-linear rms error ``sigma_E`` of the loop of Fig. 41 (Eq. 35, generalised).

    Parameters
    ----------
    keq : float
        Equivalent gain of the element (>= 0).
    zeta : float
        Damping ratio of the plant ``1/(s (s + 2 zeta))`` (> 0, ``np.inf`` for the limit).
    input : GaussianSpectrum, optional
        Input spectrum; default :data:`EQ30` (``Phi_R = 1/(1 + omega^2)``, mean square 1/2).
    method : {"closed_form", "brown_nilsson", "quadrature"}
        ``"closed_form"``: for a first-order input of corner ``w`` and rms ``sigma_R``,
        ``sigma_E^2 = 2 sigma_R^2 w (K + 2 zeta w + 4 zeta^2) / (4 zeta (K + w^2 + 2 zeta w))``,
        which is Eq. 35 at ``w = 1``, ``sigma_R^2 = 1/2``. ``"brown_nilsson"``: Eqs. 33-34
        (first-order input). ``"quadrature"``: ``(1/pi) int_0^inf Phi_E d omega`` numerically
        (any spectrum).

    Returns
    -------
    float
        ``sigma_E`` (the rms value, as tabulated in Table 21).

    Raises
    ------
    ValueError
        On ``keq < 0``, ``zeta <= 0``, an unknown method, or a non-first-order spectrum with a
        closed-form method.

    References
    ----------
    Hopkins 1964, Eqs. 29-35, Table 21.

    Examples
    --------
    >>> round(rms_error(1.0, 1.0), 4), round(rms_error(0.6, 0.5), 4)   # Table 21
    (0.6614, 0.7071)
    >>> round(rms_error(0.6, 1.3, method="quadrature"), 6) == round(rms_error(0.6, 1.3), 6)
    True
    """
    k, z = _check_keq(keq), _check_zeta(zeta)
    sp = _check_input(input)
    if method not in ("closed_form", "brown_nilsson", "quadrature"):
        raise ValueError(
            f"method must be 'closed_form', 'brown_nilsson' or 'quadrature', got {method!r}"
        )
    if math.isinf(z):
        return sp.sigma
    if method == "quadrature":
        val, _ = scipy.integrate.quad(
            lambda w: float(error_spectrum(w, k, z, input=sp)),
            0.0,
            np.inf,
            epsabs=1e-13,
            epsrel=1e-11,
            limit=400,
        )
        return math.sqrt(val / math.pi)
    if sp.kind != "first_order":
        raise ValueError(
            f"method {method!r} needs a first_order input spectrum, got {sp.kind!r}; "
            "use method='quadrature'"
        )
    w, g2 = sp.bandwidth, 2 * sp.sigma**2 * sp.bandwidth
    if method == "closed_form":
        ms = g2 * (k + 2 * z * w + 4 * z * z) / (4 * z * (k + w * w + 2 * z * w))
    else:
        ms = g2 * brown_nilsson_i3(
            (-1j, -(w + 2 * z), 1j * (k + 2 * z * w), k * w), (1j, 4j * z * z, 0.0)
        )
    return math.sqrt(ms)


def zeta_least_error(keq: float, *, input: GaussianSpectrum | None = None) -> float:  # noqa: A002
    """Damping ratio that minimises the quasi-linear rms error at fixed ``K_eq`` (Eqs. 36-38).

    ``zeta = (w + sqrt(2 w^2 + K_eq)) / 2`` for a first-order input of corner ``w``; at
    ``w = 1`` this is Hopkins' Eq. 38, ``0.5 + 0.5 sqrt(2 + K_eq)`` (re-derived: the numerator
    of Eq. 36 is ``4 K (4 zeta^2 - 4 zeta - (1 + K))``).

    Parameters
    ----------
    keq : float
        Equivalent gain (> 0; at ``K_eq = 0`` the error does not depend on ``zeta``).
    input : GaussianSpectrum, optional
        First-order input spectrum (default :data:`EQ30`).

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If ``keq <= 0`` (no unique minimum) or the spectrum is not first order.

    References
    ----------
    Hopkins 1964, Eqs. 36-38.

    Examples
    --------
    >>> round(zeta_least_error(0.6), 4)          # "approximately 1.3"
    1.3062
    """
    k = _check_keq(keq)
    if k == 0:
        raise ValueError(
            "keq must be > 0: at K_eq = 0 the loop is open and sigma_E does not depend on zeta"
        )
    sp = _check_input(input)
    if sp.kind != "first_order":
        raise ValueError(f"the closed form needs a first_order input spectrum, got {sp.kind!r}")
    w = sp.bandwidth
    return 0.5 * (w + math.sqrt(2 * w * w + k))


@dataclass(frozen=True)
class OperatingPoint:
    """Simultaneous solution of ``K_eq(sigma)`` and Eq. 35 (Fig. 40b).

    Attributes
    ----------
    zeta : float
    sigma_e : float
        rms error at the operating point (= rms input of the element).
    keq : float
        ``K_eq(sigma_e)``.
    input : GaussianSpectrum
    split : str
    """

    zeta: float
    sigma_e: float
    keq: float
    input: GaussianSpectrum
    split: str


def operating_point(
    element: Element,
    zeta: float,
    *,
    input: GaussianSpectrum | None = None,  # noqa: A002
    split: str = "hopkins",
) -> OperatingPoint:
    """Solve ``sigma = sigma_E(K_eq(sigma), zeta)``: the quasi-linear rms error of Fig. 41.

    Hopkins intersects the curve ``K_eq(sigma)`` of Fig. 40a with the curve of Eq. 35 drawn
    as ``K_eq`` versus ``sigma_E`` (Fig. 40b); this finds the intersection by bracketing and
    Brent's method.

    Parameters
    ----------
    element : HysteresisLimiter, Saturation or Linear
    zeta : float
        Damping ratio (> 0, ``np.inf`` allowed).
    input : GaussianSpectrum, optional
        Input spectrum (default :data:`EQ30`; other spectra use quadrature).
    split : {"hopkins", "first_order"}
        Model of the hysteresis band (see :func:`keq`).

    Returns
    -------
    OperatingPoint

    Raises
    ------
    ValueError
        On bad arguments, or if there is no solution or more than one.

    References
    ----------
    Hopkins 1964, Section V.C (Eqs. 35, Figs. 40a-b).

    Examples
    --------
    >>> op = operating_point(HysteresisLimiter(0.5, 0.12), 1.3)
    >>> round(op.sigma_e, 4), round(op.keq, 4)
    (0.6745, 0.6174)
    """
    z = _check_zeta(zeta)
    split = _check_split(split)
    sp = _check_input(input)
    method = "closed_form" if sp.kind == "first_order" else "quadrature"

    def f(s: float) -> float:
        return s - rms_error(_keq_scalar(element, s, split), z, input=sp, method=method)

    grid = sp.sigma * np.geomspace(1e-3, 1e2, 61)
    vals = np.array([f(s) for s in grid])
    roots = []
    for i in range(grid.size - 1):
        if vals[i] == 0.0:
            roots.append(float(grid[i]))
        elif vals[i] * vals[i + 1] < 0:
            roots.append(scipy.optimize.brentq(f, grid[i], grid[i + 1], xtol=1e-14, rtol=1e-13))
    if not roots:
        raise ValueError(
            f"no operating point for zeta = {z}: sigma - sigma_E(K_eq(sigma)) does not change "
            f"sign for sigma in [{grid[0]:.3g}, {grid[-1]:.3g}]"
        )
    if len(roots) > 1:
        raise ValueError(
            f"several operating points for zeta = {z}: sigma = {[round(r, 6) for r in roots]}"
        )
    s = roots[0]
    return OperatingPoint(z, s, _keq_scalar(element, s, split), sp, split)


def least_error_operating_point(
    element: Element,
    *,
    input: GaussianSpectrum | None = None,  # noqa: A002
    split: str = "hopkins",
    bounds: tuple[float, float] = (0.05, 20.0),
) -> OperatingPoint:
    """The damping ratio whose operating point has the least rms error.

    Unlike Eq. 38 (least error at a *fixed* ``K_eq``), the gain here moves with ``zeta``
    through the operating point.

    Parameters
    ----------
    element : HysteresisLimiter, Saturation or Linear
    input : GaussianSpectrum, optional
    split : {"hopkins", "first_order"}
    bounds : (float, float)
        Search interval for ``zeta``.

    Returns
    -------
    OperatingPoint

    Raises
    ------
    ValueError
        If the minimum lies on a bound of the search interval.

    References
    ----------
    Hopkins 1964, Eqs. 35-38.

    Examples
    --------
    >>> op = least_error_operating_point(HysteresisLimiter(0.5, 0.12))
    >>> round(op.zeta, 2), round(op.keq, 3)
    (1.31, 0.617)
    """
    lo, hi = (float(v) for v in bounds)
    if not (0 < lo < hi < math.inf):
        raise ValueError(f"bounds must satisfy 0 < lo < hi < inf, got {bounds!r}")

    def g(z: float) -> float:
        return operating_point(element, z, input=input, split=split).sigma_e

    res = scipy.optimize.minimize_scalar(
        g, bounds=(lo, hi), method="bounded", options={"xatol": 1e-7}
    )
    zbest = float(res.x)
    if min(zbest - lo, hi - zbest) < 1e-4 * (hi - lo):
        raise ValueError(f"the least error lies on a bound of {bounds}: zeta = {zbest}")
    return operating_point(element, zbest, input=input, split=split)


# ------------------------------------------------------------------------------------------
# the sampled closed loop with a random input
# ------------------------------------------------------------------------------------------
def _branch_table(element: Element) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Next-branch table for one sample, reproducing ``Element._state_sequence_loop``.

    The input line is cut at every threshold; position ``2i`` is the open interval with ``i``
    thresholds below the input, ``2i + 1`` the threshold ``t_(i+1)`` itself. Returns
    ``(thresholds, table[state, position], gains, offsets)``.
    """
    names = list(element.branches)
    thr = sorted({tr.threshold for n in names for tr in element.transitions(n)})
    t = np.array(thr, dtype=float)
    if t.size:
        inner = [(t[i] + t[i + 1]) / 2 for i in range(t.size - 1)]
        rep = [t[0] - 1.0]
        for i in range(t.size):
            rep.append(t[i])
            rep.append(inner[i] if i < t.size - 1 else t[-1] + 1.0)
    else:
        rep = [0.0]
    table = np.empty((len(names), len(rep)), dtype=np.intp)
    for s0 in range(len(names)):
        for j, x in enumerate(rep):
            table[s0, j] = element._state_sequence_loop(np.array([x]), s0)[0]
    gains = np.array([element.branches[n].gain for n in names])
    offs = np.array([element.branches[n].offset for n in names])
    return t, table, gains, offs


def _position(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    return np.searchsorted(t, e, side="left") + np.searchsorted(t, e, side="right")


def _discretise(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold transition ``x+ = Phi x + Gamma u`` over ``dt``."""
    n = A.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = A
    aug[:n, n] = B
    E = scipy.linalg.expm(aug * dt)
    return E[:n, :n], E[:n, n]


@dataclass(frozen=True)
class SampledLoop:
    """One run of the sampled loop: samples at ``t_k = k dt``.

    Attributes
    ----------
    t, r, e, u, c : ndarray
        Time, input, error ``e = r - c``, element output (held over ``[t_k, t_k + dt)``) and
        plant output, at the sample instants.
    branch : ndarray of str
        Branch of the element after each sample.
    """

    t: np.ndarray
    r: np.ndarray
    e: np.ndarray
    u: np.ndarray
    c: np.ndarray
    branch: np.ndarray


def _check_dt(dt: float, A: np.ndarray, B: np.ndarray, C: np.ndarray, wc: float) -> float:
    dt = float(dt)
    if not math.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt must be a finite number > 0, got {dt!r}")
    rate = max(
        wc,
        float(np.max(np.abs(np.linalg.eigvals(A)))),
        float(np.max(np.abs(np.linalg.eigvals(A - np.outer(B, C))))),
    )
    if dt * rate > 0.1:
        raise ValueError(
            f"dt must be <= 0.1 / {rate:.4g} = {0.1 / rate:.4g} (the fastest rate of the plant, "
            f"the unit-gain loop and the input), got {dt!r}"
        )
    return dt


def simulate_sampled_loop(
    plant: object,
    element: Element,
    r: np.ndarray,
    dt: float,
    *,
    x0: np.ndarray | None = None,
    branch0: str | None = None,
) -> SampledLoop:
    """The loop ``e = r - c``, ``u = N(e)``, ``c = G u`` sampled every ``dt``.

    At each instant ``t_k`` the error ``e_k = r_k - C x_k`` is formed, the stateful element
    gives ``u_k``, and ``u_k`` is held until ``t_(k+1)``; the plant moves over the step by its
    exact zero-order-hold transition (matrix exponential). The only approximation is the
    hold of ``u`` (and switching only at the samples): first order in ``dt`` for a smooth
    input; for an input that is not differentiable (first-order spectrum) the branch timing of
    a hysteresis element converges more slowly. Check by halving ``dt``.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Strictly proper SISO continuous-time plant.
    element : Element
    r : array_like
        Input samples ``r(t_k)``.
    dt : float
        Step (> 0, at most a tenth of the fastest time constant).
    x0 : array_like, optional
        Initial plant state (default rest).
    branch0 : str, optional
        Initial branch (default: ``element.initial_branch(e_0)``).

    Returns
    -------
    SampledLoop

    References
    ----------
    Hopkins 1964, Fig. 41 (the loop of Section V.C).

    Examples
    --------
    >>> import control
    >>> run = simulate_sampled_loop(control.tf([1], [1, 2, 0]), Saturation(0.5),
    ...                             np.ones(4001), 0.005)
    >>> abs(float(run.e[-1])) < 1e-4           # a unit step has settled by t = 20
    True
    """
    ss = as_state_space(plant)
    rr = np.asarray(r, dtype=float).reshape(-1)
    if rr.size == 0 or not np.all(np.isfinite(rr)):
        raise ValueError("r must be a non-empty array of finite values")
    dt = _check_dt(dt, ss.A, ss.B, ss.C, 0.0)
    Phi, Gam = _discretise(ss.A, ss.B, dt)
    t_thr, table, gains, offs = _branch_table(element)
    names = list(element.branches)
    x = np.zeros(ss.order) if x0 is None else np.asarray(x0, dtype=float).reshape(-1)
    if x.shape != (ss.order,):
        raise ValueError(f"x0 must have {ss.order} entries, got {x.size}")
    n = rr.size
    e = np.empty(n)
    u = np.empty(n)
    c = np.empty(n)
    code = np.empty(n, dtype=np.intp)
    e0 = rr[0] - ss.C @ x
    if branch0 is None:
        s = names.index(element.initial_branch(float(e0)))
    else:
        element.check_branch(branch0, float(e0))
        s = names.index(branch0)
    for k in range(n):
        c[k] = ss.C @ x
        e[k] = rr[k] - c[k]
        s = int(table[s, _position(t_thr, np.array([e[k]]))[0]])
        code[k] = s
        u[k] = gains[s] * e[k] + offs[s]
        x = Phi @ x + Gam * u[k]
    return SampledLoop(
        t=dt * np.arange(n), r=rr, e=e, u=u, c=c, branch=np.array(names, dtype=object)[code]
    )


class _MarkovInput:
    """Exact sampling, step by step, of first- and second-order Gaussian inputs (many chains)."""

    def __init__(self, sp: GaussianSpectrum, dt: float, k: int, rng: np.random.Generator):
        self.rng, self.k = rng, k
        wc, s = sp.bandwidth, sp.sigma
        if sp.kind == "first_order":
            Ac = np.array([[-wc]])
            G = np.array([s * math.sqrt(2 * wc)])
        else:  # second order: q' = -wc q + g w, r' = -wc r + wc q, g^2 = 4 sigma^2 wc
            Ac = np.array([[-wc, 0.0], [wc, -wc]])
            G = np.array([2 * s * math.sqrt(wc), 0.0])
        P = scipy.linalg.solve_continuous_lyapunov(Ac, -np.outer(G, G))
        F = scipy.linalg.expm(Ac * dt)
        Qd = P - F @ P @ F.T
        self.F = F
        self.Lq = _psd_sqrt(Qd)
        self.state = rng.standard_normal((k, Ac.shape[0])) @ _psd_sqrt(P).T

    def next(self) -> np.ndarray:
        r = self.state[:, -1].copy()
        w = self.rng.standard_normal((self.k, self.F.shape[0]))
        self.state = self.state @ self.F.T + w @ self.Lq.T
        return r


def _psd_sqrt(M: np.ndarray) -> np.ndarray:
    vals, vecs = np.linalg.eigh(0.5 * (M + M.T))
    return vecs * np.sqrt(np.clip(vals, 0.0, None))


@dataclass(frozen=True)
class RandomLoopResult:
    """Statistics of the sampled loop of Fig. 41 driven by a stationary Gaussian input.

    Attributes
    ----------
    sigma_e, sigma_e_se : float
        rms error at the step ``dt`` and its standard error (independent realisations).
    ci95 : tuple of float
        95 % confidence interval of ``sigma_e`` (Student t).
    sigma_e_coarse : float or None
        rms error on the same input paths with the step ``2 dt`` (if ``halving``).
    halving_difference, halving_difference_se : float or None
        ``sigma_e_coarse - sigma_e`` and its (paired) standard error: the discretisation error
        of the ``dt`` run is about ``difference / (2^p - 1)`` for a method of order ``p``.
    sigma_u : float
        rms element output.
    keq_measured, keq_measured_se : float
        ``sigma_u / sigma_e``, the equivalent gain the element shows in the loop.
    excess_kurtosis, excess_kurtosis_se : float
        Of the error samples (0 for a Gaussian error, the assumption of V.B.3).
    branch_fractions : dict of str to float
    band_fraction : float or None
        Compensated limiter: held fraction of the samples with ``S1 < |e| < S2``.
    dt, duration, burn_in : float
    n_chains : int
    input : GaussianSpectrum
    t, e_path, r_path : ndarray
        The first realisation (after the burn-in), for plotting.
    chain_mean_square, chain_mean_square_coarse : ndarray
        Mean square error of each realisation (step ``dt`` and ``2 dt``), for paired
        comparisons (:func:`loop_difference`).
    chain_input_mean_square : ndarray
        Mean square of the input samples of each realisation (a control variate: its
        expectation is ``input.sigma**2`` exactly).
    """

    sigma_e: float
    sigma_e_se: float
    ci95: tuple[float, float]
    sigma_e_coarse: float | None
    halving_difference: float | None
    halving_difference_se: float | None
    sigma_u: float
    keq_measured: float
    keq_measured_se: float
    excess_kurtosis: float
    excess_kurtosis_se: float
    branch_fractions: dict[str, float]
    band_fraction: float | None
    dt: float
    duration: float
    burn_in: float
    n_chains: int
    input: GaussianSpectrum
    t: np.ndarray
    e_path: np.ndarray
    r_path: np.ndarray
    chain_mean_square: np.ndarray
    chain_mean_square_coarse: np.ndarray | None
    chain_input_mean_square: np.ndarray

    def estimate(
        self, *, extrapolate: bool = False, control_variate: bool = False
    ) -> tuple[float, float]:
        """The rms error with its standard error, optionally refined.

        Parameters
        ----------
        extrapolate : bool
            First-order extrapolation to ``dt -> 0`` per realisation,
            ``2 <e^2>_dt - <e^2>_2dt`` (needs ``halving``).
        control_variate : bool
            Remove the part of the error's fluctuation explained by the fluctuation of the
            input's own mean square about its known expectation ``sigma_R^2`` (regression
            control variate over the realisations).

        Returns
        -------
        (float, float)
            ``sigma_e`` and its standard error.
        """
        y = self.chain_mean_square
        if extrapolate:
            if self.chain_mean_square_coarse is None:
                raise ValueError("extrapolate needs a run made with halving=True")
            y = 2 * y - self.chain_mean_square_coarse
        if control_variate:
            x = self.chain_input_mean_square - self.input.sigma**2
            beta = float(np.cov(y, x)[0, 1] / np.var(x, ddof=1))
            y = y - beta * x
        m = float(np.mean(y))
        if m <= 0:
            raise ValueError("the refined mean square is not positive: the run is too short")
        sig = math.sqrt(m)
        se = float(np.std(y, ddof=2 if control_variate else 1) / math.sqrt(y.size)) / (2 * sig)
        return sig, se

    @property
    def sigma_e_extrapolated(self) -> float:
        """First-order (Richardson) extrapolation to ``dt -> 0`` from the steps ``dt``, ``2 dt``.

        ``sqrt(2 <e^2>_dt - <e^2>_2dt)``; raises ``ValueError`` without ``halving``.
        """
        if self.chain_mean_square_coarse is None:
            raise ValueError("sigma_e_extrapolated needs a run made with halving=True")
        return math.sqrt(2 * self.chain_mean_square.mean() - self.chain_mean_square_coarse.mean())


def loop_difference(
    a: RandomLoopResult, b: RandomLoopResult, *, extrapolate: bool = False
) -> tuple[float, float]:
    """Paired difference ``a.sigma_e - b.sigma_e`` of two runs on the same input paths.

    Two runs of :func:`simulate_random_loop` with the same seed, input, step and length see the
    same input realisations; the difference of their rms errors is then far more precise than
    either (common random numbers).

    Parameters
    ----------
    a, b : RandomLoopResult
    extrapolate : bool
        Difference of the step-extrapolated values (:attr:`RandomLoopResult.sigma_e_extrapolated`;
        both runs need ``halving=True``).

    Returns
    -------
    (float, float)
        The difference and its standard error (delta method over the realisations).

    Raises
    ------
    ValueError
        If the runs did not see the same input paths.

    References
    ----------
    Hopkins 1964, Section V.C (the compensated against the uncompensated loop).

    Examples
    --------
    >>> import control
    >>> kw = dict(dt=0.02, duration=20.0, burn_in=5.0, n_chains=8, seed=4)
    >>> p = control.tf([1], [1, 2.0, 0])
    >>> d, se = loop_difference(simulate_random_loop(p, Saturation(0.5), **kw),
    ...                         simulate_random_loop(p, Saturation(0.5), **kw))
    >>> d, se
    (0.0, 0.0)
    """
    same = (
        a.n_chains == b.n_chains
        and a.dt == b.dt
        and a.duration == b.duration
        and a.input == b.input
        and np.array_equal(a.r_path, b.r_path)
    )
    if not same:
        raise ValueError(
            "a and b must be runs on the same input paths (same seed, input, dt, duration, "
            "burn_in and n_chains)"
        )
    ma, mb = a.chain_mean_square, b.chain_mean_square
    sa, sb = a.sigma_e, b.sigma_e
    if extrapolate:
        if a.chain_mean_square_coarse is None or b.chain_mean_square_coarse is None:
            raise ValueError("extrapolate needs runs made with halving=True")
        ma = 2 * ma - a.chain_mean_square_coarse
        mb = 2 * mb - b.chain_mean_square_coarse
        sa, sb = a.sigma_e_extrapolated, b.sigma_e_extrapolated
    d = sa - sb
    g = ma / (2 * sa) - mb / (2 * sb)
    return float(d), float(np.std(g, ddof=1) / math.sqrt(g.size))


def _excess_kurtosis(acc: _Accumulator) -> tuple[float, np.ndarray]:
    """Pooled and per-chain excess kurtosis from the raw power sums (central moments)."""

    def central(e1: np.ndarray, e2: np.ndarray, e3: np.ndarray, e4: np.ndarray, n: float):
        mu, r2, r3, r4 = e1 / n, e2 / n, e3 / n, e4 / n
        m2 = r2 - mu**2
        m4 = r4 - 4 * mu * r3 + 6 * mu**2 * r2 - 3 * mu**4
        return m4 / m2**2 - 3.0

    k = acc.e1.size
    pooled = central(acc.e1.sum(), acc.e2.sum(), acc.e3.sum(), acc.e4.sum(), acc.n * k)
    return float(pooled), central(acc.e1, acc.e2, acc.e3, acc.e4, acc.n)


class _Accumulator:
    """Per-chain running sums of e^2, e^4, u^2, branch counts, band counts."""

    def __init__(self, k: int, nb: int) -> None:
        self.n = 0
        self.e1 = np.zeros(k)
        self.e2 = np.zeros(k)
        self.e3 = np.zeros(k)
        self.e4 = np.zeros(k)
        self.u2 = np.zeros(k)
        self.r2 = np.zeros(k)
        self.cnt = np.zeros((k, nb))
        self.band_n = np.zeros(k)
        self.band_h = np.zeros(k)

    def add(
        self,
        e: np.ndarray,
        u: np.ndarray,
        code: np.ndarray,
        band: tuple | None,
        r: np.ndarray | None = None,
    ) -> None:
        self.n += e.shape[0]
        if r is not None:
            self.r2 += (r * r).sum(axis=0)
        self.e1 += e.sum(axis=0)
        e2 = e * e
        self.e2 += e2.sum(axis=0)
        self.e3 += (e2 * e).sum(axis=0)
        self.e4 += (e2 * e2).sum(axis=0)
        self.u2 += (u * u).sum(axis=0)
        for b in range(self.cnt.shape[1]):
            self.cnt[:, b] += np.count_nonzero(code == b, axis=0)
        if band is not None:
            s1, s2, lin = band
            a = np.abs(e)
            inb = (a > s1) & (a < s2)
            self.band_n += np.count_nonzero(inb, axis=0)
            self.band_h += np.count_nonzero(inb & (code != lin), axis=0)


def simulate_random_loop(
    plant: object,
    element: Element,
    *,
    input: GaussianSpectrum | None = None,  # noqa: A002
    dt: float = 0.01,
    duration: float = 200.0,
    burn_in: float = 40.0,
    n_chains: int = 100,
    halving: bool = True,
    seed: int | np.random.Generator = 0,
) -> RandomLoopResult:
    """Simulate the loop of Fig. 41 with a stationary Gaussian input and measure the rms error.

    Many independent realisations run side by side (vectorised over realisations, stepped in
    time by :func:`simulate_sampled_loop`'s scheme: exact plant transition over each step, the
    element output held between samples). The input is sampled exactly at the instants (AR(1)
    recursion for the first-order spectrum, the exact two-state recursion for the second-order
    one, FFT synthesis otherwise). With ``halving`` the same input paths are also run with
    the step ``2 dt`` (every other sample) to measure the discretisation error.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Strictly proper SISO plant, e.g. ``control.tf([1], [1, 2 * zeta, 0])``.
    element : Element
    input : GaussianSpectrum, optional
        Input process (default :data:`EQ30`, Hopkins' Eq. 30).
    dt : float
        Step (at most a tenth of the fastest time constant of plant, loop and input).
    duration : float
        Length of each realisation after the burn-in.
    burn_in : float
        Initial stretch discarded (the loop starts at rest).
    n_chains : int
        Independent realisations (>= 2).
    halving : bool
        Also run with ``2 dt`` on the same paths.
    seed : int or numpy.random.Generator

    Returns
    -------
    RandomLoopResult

    References
    ----------
    Hopkins 1964, Section V.C, Fig. 41, Eqs. 29-35.

    Examples
    --------
    >>> import control
    >>> res = simulate_random_loop(control.tf([1], [1, 2.0, 0]), Linear(1.0), dt=0.02,
    ...                            duration=100.0, burn_in=20.0, n_chains=20, seed=1)
    >>> abs(res.sigma_e - rms_error(1.0, 1.0)) < 4 * res.sigma_e_se + 0.01
    True
    """
    ss = as_state_space(plant)
    sp = _check_input(input)
    dt = _check_dt(dt, ss.A, ss.B, ss.C, sp.bandwidth)
    if sp.kind != "first_order":
        sp.check_step(2 * dt if halving else dt)
    duration, burn_in = float(duration), float(burn_in)
    if not math.isfinite(duration) or duration <= 0:
        raise ValueError(f"duration must be a finite number > 0, got {duration!r}")
    if not math.isfinite(burn_in) or burn_in < 0:
        raise ValueError(f"burn_in must be a finite number >= 0, got {burn_in!r}")
    if isinstance(n_chains, bool) or not isinstance(n_chains, int | np.integer) or n_chains < 2:
        raise ValueError(f"n_chains must be an integer >= 2, got {n_chains!r}")
    k = int(n_chains)
    rng = as_generator(seed)
    n_burn = int(round(burn_in / dt))
    n_keep = int(round(duration / dt))
    if halving:  # keep both grids aligned: even counts
        n_burn += n_burn % 2
        n_keep += n_keep % 2
    n_tot = n_burn + n_keep

    Phi, Gam = _discretise(ss.A, ss.B, dt)
    Phi2, Gam2 = _discretise(ss.A, ss.B, 2 * dt)
    C = ss.C
    t_thr, table, gains, offs = _branch_table(element)
    names = list(element.branches)
    band = None
    if isinstance(element, HysteresisLimiter):
        band = (element.dropout, element.level, names.index("linear"))

    if sp.kind in ("first_order", "second_order"):
        src = _MarkovInput(sp, dt, k, rng)
        pre = None
    else:
        if k * n_tot > 50_000_000:
            raise ValueError(
                f"n_chains * samples = {k * n_tot} is too large to pre-generate a {sp.kind} "
                "input (limit 5e7); shorten the run or use a first/second-order spectrum"
            )
        pre = sp.sample(n_tot, dt, n_chains=k, seed=rng)

    x = np.zeros((k, ss.order))
    x2 = np.zeros((k, ss.order))
    code = code2 = None
    fine, coarse = _Accumulator(k, len(names)), _Accumulator(k, len(names))
    block = 512
    buf_e = np.empty((block, k))
    buf_u = np.empty((block, k))
    buf_c = np.empty((block, k), dtype=np.intp)
    buf_r = np.empty((block, k))
    cb_e = np.empty((block // 2, k))
    cb_u = np.empty((block // 2, k))
    cb_c = np.empty((block // 2, k), dtype=np.intp)
    rec_e = np.empty(n_keep)
    rec_r = np.empty(n_keep)
    bi = cj = 0
    for step in range(n_tot):
        r = src.next() if pre is None else pre[:, step]
        e = r - x @ C
        if code is None:
            code = np.array([names.index(element.initial_branch(float(v))) for v in e])
        code = table[code, _position(t_thr, e)]
        u = gains[code] * e + offs[code]
        x = x @ Phi.T + u[:, None] * Gam
        if halving and step % 2 == 0:
            e2 = r - x2 @ C
            if code2 is None:
                code2 = np.array([names.index(element.initial_branch(float(v))) for v in e2])
            code2 = table[code2, _position(t_thr, e2)]
            u2 = gains[code2] * e2 + offs[code2]
            x2 = x2 @ Phi2.T + u2[:, None] * Gam2
        if step >= n_burn:
            i = step - n_burn
            rec_e[i], rec_r[i] = e[0], r[0]
            buf_e[bi], buf_u[bi], buf_c[bi], buf_r[bi] = e, u, code, r
            bi += 1
            if halving and step % 2 == 0:
                cb_e[cj], cb_u[cj], cb_c[cj] = e2, u2, code2
                cj += 1
            if bi == block or step == n_tot - 1:
                fine.add(buf_e[:bi], buf_u[:bi], buf_c[:bi], band, buf_r[:bi])
                if halving and cj:
                    coarse.add(cb_e[:cj], cb_u[:cj], cb_c[:cj], band)
                bi = cj = 0

    ms = fine.e2 / fine.n  # per-chain mean squares
    m_ms, se_ms = _mean_se(ms)
    sig = math.sqrt(m_ms)
    sig_se = se_ms / (2 * sig)
    tq = float(scipy.stats.t.ppf(0.975, k - 1))
    sc = dsc = dsc_se = None
    if halving:
        ms2 = coarse.e2 / coarse.n
        sc = math.sqrt(ms2.mean())
        dsc = sc - sig
        # paired: the same paths; delta method on the per-chain difference of mean squares
        d_ms = ms2 - ms
        dsc_se = float(np.std(d_ms, ddof=1) / math.sqrt(k) / (2 * sig))
    kurt, kurt_chain = _excess_kurtosis(fine)
    kurt_se = float(np.std(kurt_chain, ddof=1) / math.sqrt(k))
    ku, ku_se = _ratio_se(fine.u2, fine.e2)
    return RandomLoopResult(
        sigma_e=sig,
        sigma_e_se=sig_se,
        ci95=(sig - tq * sig_se, sig + tq * sig_se),
        sigma_e_coarse=sc,
        halving_difference=dsc,
        halving_difference_se=dsc_se,
        sigma_u=math.sqrt(fine.u2.sum() / (fine.n * k)),
        keq_measured=math.sqrt(ku),
        keq_measured_se=ku_se / (2 * math.sqrt(ku)),
        excess_kurtosis=kurt,
        excess_kurtosis_se=kurt_se,
        branch_fractions={
            n: float(v) for n, v in zip(names, fine.cnt.sum(axis=0) / (fine.n * k), strict=True)
        },
        band_fraction=None if band is None else float(fine.band_h.sum() / fine.band_n.sum()),
        dt=dt,
        duration=n_keep * dt,
        burn_in=n_burn * dt,
        n_chains=k,
        input=sp,
        t=dt * np.arange(n_keep),
        e_path=rec_e,
        r_path=rec_r,
        chain_mean_square=ms,
        chain_mean_square_coarse=(coarse.e2 / coarse.n) if halving else None,
        chain_input_mean_square=fine.r2 / fine.n,
    )
