"""Hopkins' quasi-linear closed loop with a random input (Section V.C, Eqs. 29-38).

The loop of Fig. 41, ``E/R = s(s + 2 zeta)/(s^2 + 2 zeta s + K_eq)``, with the input spectrum
of Eq. 30: the error spectrum, the mean-square error of Eq. 35 (closed form, quadrature or the
Brown-Nilsson integral), the damping of least error (Eqs. 36-38) and the operating point where
the element's K_eq and the loop agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.optimize
import scipy.special
import scipy.stats

from .._elements import Element
from .._keq import (
    _SPLITS,
    _check_input,
    _keq_grid,
    _keq_scalar,
)
from .._random_process import GaussianSpectrum
from .._spectral import brown_nilsson_i3
from .._validate import nonnegative, one_of, positive_or_inf

__all__ = [
    "error_spectrum",
    "rms_error",
    "zeta_least_error",
    "OperatingPoint",
    "operating_point",
    "least_error_operating_point",
]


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
        Input spectrum (default :data:`~nlservo.EQ30`, Hopkins' ``1/(1 + omega^2)``).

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
    k, z = nonnegative("keq", keq), positive_or_inf("zeta", zeta)
    sp = _check_input(input)
    w = np.asarray(omega, dtype=float)
    phi_r = sp.density(w)
    if math.isinf(z):
        return np.asarray(phi_r, dtype=float)
    s = 1j * w
    ratio = np.abs(s * (s + 2 * z)) ** 2 / np.abs(s * s + 2 * z * s + k) ** 2
    return ratio * phi_r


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
        Input spectrum; default :data:`~nlservo.EQ30` (``Phi_R = 1/(1 + omega^2)``, mean square 1/2).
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
    k, z = nonnegative("keq", keq), positive_or_inf("zeta", zeta)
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
        First-order input spectrum (default :data:`~nlservo.EQ30`).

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
    k = nonnegative("keq", keq)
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
        Input spectrum (default :data:`~nlservo.EQ30`; other spectra use quadrature).
    split : {"hopkins", "first_order"}
        Model of the hysteresis band (see :func:`~nlservo.keq`).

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
    >>> from nlservo import HysteresisLimiter
    >>> op = operating_point(HysteresisLimiter(0.5, 0.12), 1.3)
    >>> round(op.sigma_e, 4), round(op.keq, 4)
    (0.6745, 0.6174)
    """
    z = positive_or_inf("zeta", zeta)
    split = one_of("split", split, _SPLITS)
    sp = _check_input(input)
    method = "closed_form" if sp.kind == "first_order" else "quadrature"

    def f(s: float) -> float:
        return s - rms_error(_keq_scalar(element, s, split), z, input=sp, method=method)

    grid = sp.sigma * np.geomspace(1e-3, 1e2, 61)
    vals = _residuals(element, grid, z, sp, split, method)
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


def _residuals(
    element: Element, grid: np.ndarray, z: float, sp: GaussianSpectrum, split: str, method: str
) -> np.ndarray:
    """``sigma - rms_error(K_eq(sigma), zeta)`` over the bracketing grid of :func:`operating_point`.

    With the closed form of Eq. 35, one pass of array operations over the grid (the K_eq of
    :func:`nlservo._keq._keq_grid` and the same expression as :func:`rms_error`, in the same
    order): the values of the scalar residual, point by point. Otherwise the scalar residual
    at each point.
    """
    if method != "closed_form":
        return np.array(
            [
                s - rms_error(_keq_scalar(element, s, split), z, input=sp, method=method)
                for s in grid
            ]
        )
    k = _keq_grid(element, grid, split)
    if math.isinf(z):
        return grid - sp.sigma
    w, g2 = sp.bandwidth, 2 * sp.sigma**2 * sp.bandwidth
    ms = g2 * (k + 2 * z * w + 4 * z * z) / (4 * z * (k + w * w + 2 * z * w))
    return grid - np.sqrt(ms)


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
    >>> from nlservo import HysteresisLimiter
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
