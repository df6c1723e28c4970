"""Design of the compensated amplifier for any plant: the dropout point for an overshoot.

A design routine on top of the engine (it simulates), kept out of the figures of merit that
the simulator itself uses, so the import graph runs one way: ``_metrics`` <- ``_simulate`` <-
``_dropout_design``.
"""

from __future__ import annotations

import math

from scipy.optimize import brentq

from ._elements import HysteresisLimiter
from ._simulate import simulate
from ._types import Plant

__all__ = ["dropout_for_overshoot"]


def dropout_for_overshoot(
    plant: Plant,
    level: float,
    r: float,
    overshoot: float,
    *,
    t_end: float | None = None,
    xtol: float = 1e-12,
) -> float:
    """The dropout point of a :class:`HysteresisLimiter` that gives exactly this first overshoot.

    The overshoot falls monotonically as the dropout rises from 0 (saturated until e = 0) to
    ``level`` (the plain saturating amplifier); the dropout is found by Brent's method on the
    exact response.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        The plant behind the compensated amplifier.
    level : float
        Saturation level of the amplifier (> 0).
    r : float
        Step size (!= 0).
    overshoot : float
        Required first overshoot, absolute units (> 0).

    Returns
    -------
    float
        The dropout point, in (0, level).

    Raises
    ------
    ValueError
        If the required overshoot lies outside what a dropout in (0, level) can give (the
        message states the achievable range).

    References
    ----------
    Hopkins 1964, Section II.A.2 (trajectory 2 of Fig. 3: the dropout point e).

    Examples
    --------
    Hopkins' design example, zeta = 0.8, e0 = 1, overshoot 0.05 (graphical answer 0.14):

    >>> import control
    >>> d = dropout_for_overshoot(control.tf([1], [1, 1.6, 0]), 0.5, 1.0, 0.05)
    >>> round(d, 4)
    0.1494
    """
    level = float(level)
    if not math.isfinite(level) or level <= 0:
        raise ValueError(f"level must be a finite number > 0, got {level!r}")
    r = float(r)
    if not math.isfinite(r) or r == 0:
        raise ValueError(f"r must be a finite, non-zero step, got {r!r}")
    overshoot = float(overshoot)
    if not math.isfinite(overshoot) or overshoot <= 0:
        raise ValueError(f"overshoot must be a finite number > 0, got {overshoot!r}")

    def os_of(d: float) -> float:
        resp = simulate(plant, HysteresisLimiter(level, d), r=r, t_end=t_end)
        return resp.metrics(band=abs(r)).overshoot

    lo, hi = level * 1e-9, level * (1 - 1e-9)
    f_lo, f_hi = os_of(lo) - overshoot, os_of(hi) - overshoot
    if f_lo < 0 or f_hi > 0:
        raise ValueError(
            f"overshoot must lie between {f_hi + overshoot:.6g} (dropout at the level) and "
            f"{f_lo + overshoot:.6g} (dropout at 0) for this plant and step; got {overshoot}"
        )
    return float(brentq(lambda d: os_of(d) - overshoot, lo, hi, xtol=xtol))
