"""Integrals of rational spectra: the Brown-Nilsson table (the mean square of a filtered process).

``I_n = (1 / 2 pi j) int c(s) c(-s) / (d(s) d(-s)) ds`` over the imaginary axis, in closed form
for a stable ``d`` of degree ``n`` (Brown and Nilsson 1962, the table Hopkins 1964 uses for
Eq. 35).
"""

from __future__ import annotations

__all__ = ["brown_nilsson_i3"]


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
