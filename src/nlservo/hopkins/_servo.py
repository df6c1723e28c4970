"""Hopkins' normalised servo: the plant, the three amplifiers and their step responses.

Hopkins (1964, Section II) normalises the servo to ``e'' + 2 zeta e' = -u`` with the
amplifier saturating at 0.5 (Eqs. 5 and 6). Everything thesis-specific in
:mod:`nlservo.hopkins` is built on these four functions; the responses themselves come from
the exact engine (:func:`nlservo.simulate`).
"""

from __future__ import annotations

import math

import control

from .._elements import Element, HysteresisLimiter, Linear, Saturation
from .._simulate import Response, simulate
from .._validate import finite as _finite
from .._validate import positive as _positive

__all__ = ["hopkins_plant", "hopkins_elements", "hopkins_responses", "linear_overshoot"]


SYSTEMS = ("uncompensated", "compensated", "linear")


def hopkins_plant(zeta: float) -> control.TransferFunction:
    """Hopkins' normalised motor and load, ``C/V = 1 / (s (s + 2 zeta))`` (Eq. 2, omega0 = 1).

    Parameters
    ----------
    zeta : float
        Damping ratio of the linear closed loop (> 0).

    Returns
    -------
    control.TransferFunction

    References
    ----------
    Hopkins 1964, Eqs. 1 and 2.

    Examples
    --------
    >>> G = hopkins_plant(0.8)
    >>> G.den[0][0].tolist()
    [1.0, 1.6, 0.0]
    """
    zeta = _positive("zeta", zeta)
    return control.tf([1.0], [1.0, 2.0 * zeta, 0.0])


def hopkins_elements(level: float, dropout: float) -> dict[str, Element]:
    """The amplifiers of Hopkins' three systems: saturating, compensated, and linear.

    Parameters
    ----------
    level : float
        Saturation level (> 0); Hopkins uses 0.5.
    dropout : float
        Dropout point of the compensator, in (0, level).

    Returns
    -------
    dict
        ``{"uncompensated": Saturation(level), "compensated": HysteresisLimiter(level,
        dropout), "linear": Linear(1.0)}``.

    References
    ----------
    Hopkins 1964, Figs. 1, 2 and 6.

    Examples
    --------
    >>> sorted(hopkins_elements(0.5, 0.14))
    ['compensated', 'linear', 'uncompensated']
    """
    return {
        "uncompensated": Saturation(level),
        "compensated": HysteresisLimiter(level, dropout),
        "linear": Linear(1.0),
    }


def hopkins_responses(
    zeta: float, e0: float, dropout: float, level: float = 0.5, t_end: float = 25.0
) -> dict[str, Response]:
    """Exact step responses of the three systems for a step ``e0`` from rest.

    Parameters
    ----------
    zeta : float
        Damping ratio (> 0).
    e0 : float
        Step size = initial error (> 0).
    dropout : float
        Dropout point of the compensator, in (0, level).
    level : float
        Saturation level (> 0).
    t_end : float
        Length of the simulations (> 0).

    Returns
    -------
    dict of str to Response
        Keyed ``"uncompensated"``, ``"compensated"``, ``"linear"``.

    References
    ----------
    Hopkins 1964, Section II.A.3 (Tables 1-9) and II.B (Tables 10-12).

    Examples
    --------
    >>> resp = hopkins_responses(0.8, 1.0, 0.14)
    >>> round(float(resp["compensated"].events[0].time), 3)     # dropout instant
    3.374
    """
    zeta = _positive("zeta", zeta)
    e0 = _positive("e0", e0)
    t_end = _positive("t_end", t_end)
    plant = hopkins_plant(zeta)
    return {
        name: simulate(plant, el, r=e0, t_end=t_end)
        for name, el in hopkins_elements(level, dropout).items()
    }


def linear_overshoot(zeta: float, e0: float = 1.0) -> float:
    """First overshoot of the linear servo for a step ``e0``: ``e0 exp(-pi zeta / sqrt(1 - zeta^2))``.

    Zero for ``zeta >= 1`` (no overshoot).

    References
    ----------
    Hopkins 1964, Eq. 1; Tables 10-12 (the linear rows).

    Examples
    --------
    >>> round(linear_overshoot(0.5), 4)
    0.163
    >>> linear_overshoot(1.0)
    0.0
    """
    zeta = _positive("zeta", zeta)
    e0 = _finite("e0", e0)
    if zeta >= 1.0:
        return 0.0
    return abs(e0) * math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta))
