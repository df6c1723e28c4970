"""Ito's infinite cosine and sine sums of Appendix II: closed forms and direct series.

    C_{j,k}(lam, alpha) = sum_{n>=1} n^j cos(n alpha) / (1 + n^2 lam^2)^k      (j even)
    S_{j,k}(lam, alpha) = sum_{n>=1} n^j sin(n alpha) / (1 + n^2 lam^2)^k      (j odd)

Derivation (re-done here; the OCR of Appendix II is garbled). With a = 1/lam, Poisson
summation (or the Mittag-Leffler expansion of coth) gives, for 0 <= alpha <= 2 pi,

    f_1(a, alpha) = sum_{n in Z} e^{i n alpha} / (n^2 + a^2) = (pi / a) cosh(a (pi - alpha)) / sinh(a pi).

The series themselves are defined for every real alpha and are 2 pi-periodic (C even, S odd
in alpha), so the functions accept any finite alpha and reduce it to [0, pi] first; only a
non-finite alpha is an error.

Higher powers follow from d/da: f_{k+1} = -(1 / (2 k a)) df_k/da; the n^2 factors from
n^2 / (n^2 + a^2) = 1 - a^2 / (n^2 + a^2); the sine sums from d/dalpha; the 1/n factor from the
partial fraction 1 / (n (n^2 + a^2)) = (1/n - n / (n^2 + a^2)) / a^2 and
sum sin(n alpha)/n = (pi - alpha)/2. The one-sided sums are (f_k - a^{-2k}) / 2.

Two regimes keep every value accurate to rounding level:

* lam <= 2: the hyperbolic forms, written with e^{-a alpha}, e^{-a (2 pi - alpha)} and
  1 / (1 - e^{-2 pi a}) so that nothing overflows as lam -> 0 (sinh(pi / lam) overflows for
  lam < 0.0044), and with expm1 where two exponentials nearly cancel (alpha near pi);
* lam > 2: the convergent expansion in powers of 1/lam^2,
  1 / (1 + n^2 lam^2)^k = sum_m binom(-k, m) (n lam)^(-2k-2m), whose coefficients are
  Clausen-type sums sum cos(n alpha)/n^(2p) and sum sin(n alpha)/n^(2p+1), i.e. Bernoulli
  polynomials. (The hyperbolic forms lose about lam^(2k) * 1e-16 relative there.)
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ito_cosine_sum", "ito_sine_sum", "ito_series_sum", "COSINE_SUMS", "SINE_SUMS"]

COSINE_SUMS: tuple[tuple[int, int], ...] = ((0, 1), (0, 2), (2, 2), (0, 3), (2, 3), (4, 3))
SINE_SUMS: tuple[tuple[int, int], ...] = ((-1, 1), (1, 1), (-1, 2), (1, 2), (-1, 3), (1, 3), (3, 3))

_TWO_PI = 2.0 * math.pi
_LAM_SWITCH = 2.0  # hyperbolic forms below, 1/lam^2 expansion above


# --------------------------------------------------------------------------------------------
# validation
def _check_jk(kind: str, j: int, k: int) -> None:
    allowed = COSINE_SUMS if kind == "cos" else SINE_SUMS
    if (j, k) not in allowed:
        name = "C" if kind == "cos" else "S"
        raise ValueError(
            f"(j, k) must be one of {list(allowed)} for {name}_(j,k) (Ito 1965, Appendix II), "
            f"got {(j, k)}"
        )


def _check_lam_alpha(lam: object, alpha: object) -> tuple[np.ndarray, np.ndarray]:
    lam_a = np.asarray(lam, dtype=float)
    alpha_a = np.asarray(alpha, dtype=float)
    if not np.all(np.isfinite(lam_a)) or np.any(lam_a <= 0):
        raise ValueError("lam must be finite and > 0 (lam = omega T)")
    if not np.all(np.isfinite(alpha_a)):
        raise ValueError(
            "alpha must be finite (an angle in radians: any real value, the sums are 2 pi-periodic)"
        )
    return np.broadcast_arrays(lam_a, alpha_a)


def _reduce(alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """alpha mod 2 pi folded into [0, pi]: (folded, sign for sine sums, on_zero mask)."""
    x = np.mod(alpha, _TWO_PI)
    upper = x > math.pi
    folded = np.where(upper, _TWO_PI - x, x)
    sign = np.where(upper, -1.0, 1.0)
    on_zero = (x == 0.0) | (folded == 0.0)
    return folded, sign, on_zero


# --------------------------------------------------------------------------------------------
# hyperbolic regime (lam <= 2), alpha in [0, pi]
def _hyperbolic_blocks(lam: np.ndarray, alpha: np.ndarray) -> dict[str, np.ndarray]:
    """Building blocks of the hyperbolic forms for alpha in [0, pi], a = 1/lam.

    ``f1, f2, f3``: the two-sided cosine sums sum_{n in Z} e^{i n alpha} / (n^2 + a^2)^k;
    ``G0, G1, G2``: g = d f_1 / d alpha = pi (e2 - e1) / (1 - q) and its first two a-derivatives;
    ``W1``: (pi - alpha)/2 - T_1 with T_1 = sum n sin(n alpha)/(n^2 + a^2), free of cancellation.
    Here e1 = e^{-a alpha}, e2 = e^{-a (2 pi - alpha)}, q = e^{-2 pi a}.
    """
    a = 1.0 / lam
    eps = math.pi - alpha  # >= 0
    bp = _TWO_PI - alpha
    e1 = np.exp(-a * alpha)
    e2 = np.exp(-a * bp)
    ex = np.expm1(-2.0 * a * eps)  # e2 / e1 - 1, in (-1, 0]
    near = 2.0 * a * eps < 1.0  # e2 close to e1: use the expm1 forms
    q = np.exp(-_TWO_PI * a)
    D0 = -1.0 / np.expm1(-_TWO_PI * a)  # 1 / (1 - q)
    D1 = -_TWO_PI * q * D0**2
    D2 = 4.0 * math.pi**2 * q * (1.0 + q) * D0**3
    # P = e1 + e2 and its a-derivatives; M = e2 - e1 = (d P / d alpha) / a and its a-derivatives.
    P0 = e1 + e2
    P1 = -alpha * e1 - bp * e2
    P2 = alpha**2 * e1 + bp**2 * e2
    M0 = np.where(near, e1 * ex, e2 - e1)
    M1 = np.where(near, e1 * (-2.0 * eps - bp * ex), alpha * e1 - bp * e2)
    M2 = np.where(near, e1 * (4.0 * math.pi * eps + bp**2 * ex), bp**2 * e2 - alpha**2 * e1)
    H0 = P0 * D0
    H1 = P1 * D0 + P0 * D1
    H2 = P2 * D0 + 2.0 * P1 * D1 + P0 * D2
    F0 = math.pi * H0 / a
    F1 = math.pi * (H1 / a - H0 / a**2)
    F2 = math.pi * (H2 / a - 2.0 * H1 / a**2 + 2.0 * H0 / a**3)
    G0 = math.pi * (M0 * D0)
    G1 = math.pi * (M1 * D0 + M0 * D1)
    G2 = math.pi * (M2 * D0 + 2.0 * M1 * D1 + M0 * D2)
    # W1 = eps/2 - T1 = (pi/2) (1 - e1 + e2 - q) / (1 - q) - alpha/2, each difference stable
    small = a * alpha < 1.0
    e2_minus_q = np.where(small, q * np.expm1(np.where(small, a * alpha, 0.0)), e2 - q)
    W1_low = 0.5 * math.pi * (-np.expm1(-a * alpha) + e2_minus_q) * D0 - 0.5 * alpha
    W1_high = 0.5 * eps + 0.5 * G0  # relative accuracy near alpha = pi, where W1 = O(eps)
    W1 = np.where(alpha > 0.5 * math.pi, W1_high, W1_low)
    return {
        "a": a,
        "f1": F0,
        "f2": -F1 / (2.0 * a),
        "f3": F2 / (8.0 * a**2) - F1 / (8.0 * a**3),
        "G0": G0,
        "G1": G1,
        "G2": G2,
        "W1": W1,
    }


def _cos_hyperbolic(j: int, k: int, lam: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    b = _hyperbolic_blocks(lam, alpha)
    a, f1, f2, f3 = b["a"], b["f1"], b["f2"], b["f3"]
    scale = lam ** (-2 * k)
    if (j, k) == (0, 1):
        return 0.5 * (lam**-2 * f1 - 1.0)
    if (j, k) == (0, 2):
        return 0.5 * (lam**-4 * f2 - 1.0)
    if (j, k) == (0, 3):
        return 0.5 * (lam**-6 * f3 - 1.0)
    if (j, k) == (2, 2):
        return 0.5 * scale * (f1 - a**2 * f2)
    if (j, k) == (2, 3):
        return 0.5 * scale * (f2 - a**2 * f3)
    if (j, k) == (4, 3):
        return 0.5 * scale * (f1 - 2.0 * a**2 * f2 + a**4 * f3)
    raise AssertionError((j, k))  # pragma: no cover


def _sin_hyperbolic(j: int, k: int, lam: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    b = _hyperbolic_blocks(lam, alpha)
    a, G0, G1, G2, W1 = b["a"], b["G0"], b["G1"], b["G2"], b["W1"]
    # one-sided T_k = sum n sin(n alpha) / (n^2 + a^2)^k = -(1/2) d f_k / d alpha, with
    # f_{k+1} = -(1/(2 k a)) d f_k / d a
    T1 = -0.5 * G0
    T2 = G1 / (4.0 * a)
    T3 = -0.5 * (G2 / (8.0 * a**2) - G1 / (8.0 * a**3))
    scale = lam ** (-2 * k)
    if (j, k) == (1, 1):
        return scale * T1
    if (j, k) == (1, 2):
        return scale * T2
    if (j, k) == (1, 3):
        return scale * T3
    if (j, k) == (3, 3):
        return scale * (T2 - a**2 * T3)
    # U_k = sum sin(n alpha) / (n (n^2 + a^2)^k): U_1 = W1 / a^2 (partial fractions), then the
    # same a-recursion U_{k+1} = -(1/(2 k a)) dU_k/da (no cancelling partial fractions).
    U1 = W1 / a**2
    U1p = -2.0 * W1 / a**3 + G1 / (2.0 * a**2)
    if (j, k) == (-1, 1):
        return scale * U1
    if (j, k) == (-1, 2):
        return scale * (-U1p / (2.0 * a))
    if (j, k) == (-1, 3):
        U1pp = 6.0 * W1 / a**4 - 2.0 * G1 / a**3 + G2 / (2.0 * a**2)
        return scale * (U1pp / (8.0 * a**2) - U1p / (8.0 * a**3))
    raise AssertionError((j, k))  # pragma: no cover


# --------------------------------------------------------------------------------------------
# 1/lam^2 expansion (lam > 2): Clausen-type sums by Bernoulli polynomials
_BERNOULLI = [
    1.0,
    -0.5,
    1 / 6,
    0.0,
    -1 / 30,
    0.0,
    1 / 42,
    0.0,
    -1 / 30,
    0.0,
    5 / 66,
    0.0,
    -691 / 2730,
]
_BERNOULLI_MAX = 11  # polynomial form for orders <= this, direct sum above
_DIRECT_TERMS = 60


def _bernoulli_half_poly(m: int, t: np.ndarray) -> np.ndarray:
    """B_m(1/2 + t) as a polynomial in t (B_k(1/2) = (2^(1-k) - 1) B_k): odd m gives odd powers,
    so values near t = 0 (alpha near pi) keep their relative accuracy."""
    coeffs = [math.comb(m, i) * (2.0 ** (1 - i) - 1.0) * _BERNOULLI[i] for i in range(m + 1)]
    return np.polyval(coeffs, t)  # coefficient of t^(m - i)


def _clausen(kind: str, p: int, eps: np.ndarray) -> np.ndarray:
    """sum_{n>=1} cos(n x)/n^p (p even >= 2) or sin(n x)/n^p (p odd >= 1), x = pi - eps."""
    if p <= _BERNOULLI_MAX:
        t = -eps / _TWO_PI  # x / (2 pi) - 1/2
        c = (-1) ** ((p // 2 if kind == "cos" else (p - 1) // 2) + 1) * _TWO_PI**p
        return c / (2.0 * math.factorial(p)) * _bernoulli_half_poly(p, t)
    nmax = min(_DIRECT_TERMS, int(math.ceil(10.0 ** (19.0 / p))) + 1)  # n^-p < 1e-19 beyond
    n = np.arange(1, nmax + 1, dtype=float)
    alt = np.where(n % 2 == 0, 1.0, -1.0)  # (-1)^n
    if kind == "cos":
        return np.sum(alt * np.cos(eps[..., None] * n) / n**p, axis=-1)
    return np.sum(-alt * np.sin(eps[..., None] * n) / n**p, axis=-1)


def _expansion(kind: str, j: int, k: int, lam: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    inv = lam**-2.0
    worst = float(np.max(inv)) if inv.size else 0.25
    # terms ~ binom(k+m-1, m) worst^m; stop below 1e-18 relative
    m_max = 0
    while math.comb(k + m_max - 1, m_max) * worst**m_max > 1e-18 and m_max < 400:
        m_max += 1
    # the Clausen sums depend on alpha only: evaluate them once per distinct angle
    ualpha, where = np.unique(alpha, return_inverse=True)
    eps = math.pi - ualpha
    total = np.zeros_like(lam)
    power = lam ** (-2.0 * k)
    for m in range(m_max + 1):
        coef = (-1) ** m * math.comb(k + m - 1, m)
        p = 2 * k + 2 * m - j
        total = total + coef * power * _clausen(kind, p, eps)[where.reshape(alpha.shape)]
        power = power * inv
    return total


# --------------------------------------------------------------------------------------------
# public closed forms
def _hyperbolic_or_expansion(kind: str, j: int, k: int, lam, x) -> np.ndarray:
    """The hyperbolic closed form up to ``_LAM_SWITCH``, the 1/lambda^2 expansion above it."""
    hyperbolic = _cos_hyperbolic if kind == "cos" else _sin_hyperbolic
    out = np.empty(lam.shape, dtype=float)
    low = lam <= _LAM_SWITCH
    if np.any(low):
        out[low] = hyperbolic(j, k, lam[low], x[low])
    if np.any(~low):
        out[~low] = _expansion(kind, j, k, lam[~low], x[~low])
    return out


def ito_cosine_sum(
    j: int, k: int, lam: float | np.ndarray, alpha: float | np.ndarray
) -> np.ndarray:
    """Ito's cosine sum ``C_{j,k}(lam, alpha) = sum_{n>=1} n^j cos(n alpha) / (1 + n^2 lam^2)^k``.

    Closed form (Appendix II), accurate to rounding level for every ``lam > 0``: from
    ``lam = 1e-3`` (where ``sinh(pi/lam)`` overflows) to ``lam = 1e3`` (where the hyperbolic
    form cancels); see the module notes for the derivation and the two regimes.

    Parameters
    ----------
    j, k : int
        One of ``(0, 1), (0, 2), (2, 2), (0, 3), (2, 3), (4, 3)`` (the sums of Appendix II).
    lam : float or array_like
        Normalised frequency ``lam = omega T`` (> 0).
    alpha : float or array_like
        Angle (rad), any finite value; broadcast against ``lam``. The sum is even and
        2 pi-periodic in alpha (Ito states the closed forms for ``0 <= alpha <= 2 pi``; other
        angles are reduced to ``[0, pi]`` first, so ``C(alpha + 2 pi m) = C(-alpha) = C(alpha)``).

    Returns
    -------
    ndarray
        The sum, broadcast shape of ``lam`` and ``alpha``.

    Raises
    ------
    ValueError
        If ``(j, k)`` is not one of Ito's sums, ``lam <= 0`` or ``lam`` or ``alpha`` is not
        finite.

    References
    ----------
    Ito 1965, Appendix II(1) and Eqs. 158, 171, 174-175; L. B. W. Jolley, *Summation of
    Series*, 1961, p. 104 (cited by Ito).

    Examples
    --------
    ``C_{0,1}(lam, alpha) = pi cosh((pi - alpha)/lam) / (2 lam sinh(pi/lam)) - 1/2``:

    >>> import math
    >>> lam, a = 0.7, 1.1
    >>> closed = math.pi * math.cosh((math.pi - a) / lam) / (2 * lam * math.sinh(math.pi / lam)) - 0.5
    >>> bool(abs(ito_cosine_sum(0, 1, lam, a) - closed) < 1e-15)
    True
    >>> float(ito_cosine_sum(0, 1, 1e-3, 1.0))   # no overflow: -1/2 + O(lam^2)
    -0.5
    >>> bool(abs(ito_cosine_sum(0, 1, 1.0, 7.0) - ito_cosine_sum(0, 1, 1.0, 7.0 - 2 * math.pi)) < 1e-15)
    True
    """
    _check_jk("cos", j, k)
    lam_a, alpha_a = _check_lam_alpha(lam, alpha)
    x, _, _ = _reduce(alpha_a)
    out = _hyperbolic_or_expansion("cos", j, k, lam_a, x)
    return out


def ito_sine_sum(j: int, k: int, lam: float | np.ndarray, alpha: float | np.ndarray) -> np.ndarray:
    """Ito's sine sum ``S_{j,k}(lam, alpha) = sum_{n>=1} n^j sin(n alpha) / (1 + n^2 lam^2)^k``.

    Closed form (Appendix II), accurate to rounding level for every ``lam > 0``. At
    ``alpha = 0 (mod 2 pi)`` the value of the series, 0, is returned (``S_{1,1}``, whose series
    converges only conditionally, jumps there).

    Parameters
    ----------
    j, k : int
        One of ``(-1, 1), (1, 1), (-1, 2), (1, 2), (-1, 3), (1, 3), (3, 3)``.
    lam : float or array_like
        Normalised frequency ``lam = omega T`` (> 0).
    alpha : float or array_like
        Angle (rad), any finite value. The sum is odd and 2 pi-periodic in alpha (Ito states
        the closed forms for ``0 <= alpha <= 2 pi``; other angles are reduced first, so
        ``S(alpha + 2 pi m) = -S(-alpha) = S(alpha)``).

    Returns
    -------
    ndarray

    Raises
    ------
    ValueError
        If ``(j, k)`` is not one of Ito's sums, ``lam <= 0`` or ``lam`` or ``alpha`` is not
        finite.

    References
    ----------
    Ito 1965, Appendix II(2) and Eqs. 157, 170, 172-173.

    Examples
    --------
    ``S_{-1,1}(lam, alpha) = (pi/2) [1 - sinh((pi - alpha)/lam) / sinh(pi/lam)] - alpha/2``
    (Eq. 157 with alpha = 2 beta):

    >>> import math
    >>> lam, a = 0.7, 1.1
    >>> closed = math.pi / 2 * (1 - math.sinh((math.pi - a) / lam) / math.sinh(math.pi / lam)) - a / 2
    >>> bool(abs(ito_sine_sum(-1, 1, lam, a) - closed) < 1e-15)
    True
    >>> bool(ito_sine_sum(-1, 1, lam, -a) == -ito_sine_sum(-1, 1, lam, a))   # odd in alpha
    True
    """
    _check_jk("sin", j, k)
    lam_a, alpha_a = _check_lam_alpha(lam, alpha)
    x, sign, on_zero = _reduce(alpha_a)
    out = _hyperbolic_or_expansion("sin", j, k, lam_a, x)
    out = sign * out
    return np.where(on_zero, 0.0, out)


# --------------------------------------------------------------------------------------------
# direct series with a truncation bound
def ito_series_sum(
    kind: str,
    j: int,
    k: int,
    lam: float | np.ndarray,
    alpha: float | np.ndarray,
    nterms: int = 10_000,
) -> tuple[np.ndarray, np.ndarray]:
    """The same sums by direct summation of ``nterms`` terms, with a bound on the tail.

    Parameters
    ----------
    kind : {"cos", "sin"}
        ``C_{j,k}`` or ``S_{j,k}``.
    j, k : int
        As in :func:`ito_cosine_sum` / :func:`ito_sine_sum`.
    lam, alpha : float or array_like
        As there.
    nterms : int
        Number of terms summed (>= 1); raised internally to the index past which the terms
        decrease, so that the bound holds.

    Returns
    -------
    value : ndarray
        The partial sum.
    bound : ndarray
        An upper bound on ``|sum - partial sum|``: the smaller of the integral bound
        ``lam^(-2k) N^(j-2k+1) / (2k-j-1)`` (when ``2k - j > 1``) and the Dirichlet (Abel)
        bound ``b_(N+1) / |sin(alpha/2)|`` with ``b_n = n^j / (1 + n^2 lam^2)^k``.

    Raises
    ------
    ValueError
        On a bad ``kind``, ``(j, k)``, ``lam``, ``alpha`` or ``nterms``.

    References
    ----------
    Ito 1965, Appendix II (the series as defined there).

    Examples
    --------
    >>> v, b = ito_series_sum("cos", 0, 1, 0.5, 1.0, nterms=2000)
    >>> bool(abs(v - ito_cosine_sum(0, 1, 0.5, 1.0)) <= b)
    True
    """
    if kind not in ("cos", "sin"):
        raise ValueError(f"kind must be 'cos' or 'sin', got {kind!r}")
    _check_jk(kind, j, k)
    lam_a, alpha_a = _check_lam_alpha(lam, alpha)
    nterms = int(nterms)
    if nterms < 1:
        raise ValueError(f"nterms must be >= 1, got {nterms}")
    # b_n decreases for n^2 lam^2 > j / (2k - j)
    if j > 0:
        nstar = math.ceil(math.sqrt(j / (2 * k - j)) / float(np.min(lam_a))) if lam_a.size else 1
        nterms = max(nterms, nstar)
    trig = np.cos if kind == "cos" else np.sin
    lam_f = lam_a.reshape(-1, 1)
    alpha_f = alpha_a.reshape(-1, 1)
    total = np.zeros(lam_f.shape[0])
    chunk = max(1, min(nterms, 2_000_000 // max(1, lam_f.shape[0])))
    for start in range(1, nterms + 1, chunk):
        n = np.arange(start, min(nterms, start + chunk - 1) + 1, dtype=float)[None, :]
        total += np.sum(n**j * trig(n * alpha_f) / (1.0 + (n * lam_f) ** 2) ** k, axis=1)
    N = float(nterms)
    b_next = (N + 1) ** j / (1.0 + ((N + 1) * lam_f[:, 0]) ** 2) ** k
    s_half = np.abs(np.sin(0.5 * alpha_f[:, 0]))
    with np.errstate(divide="ignore", over="ignore"):
        abel = np.where(s_half > 0, b_next / np.where(s_half > 0, s_half, 1.0), np.inf)
    if 2 * k - j > 1:
        integral = lam_f[:, 0] ** (-2 * k) * N ** (j - 2 * k + 1) / (2 * k - j - 1)
        bound = np.minimum(abel, integral)
    else:
        bound = abel
    if kind == "sin":  # every term vanishes at alpha = 0 (mod 2 pi)
        bound = np.where(np.mod(alpha_f[:, 0], _TWO_PI) == 0.0, 0.0, bound)
    return total.reshape(lam_a.shape), bound.reshape(lam_a.shape)
