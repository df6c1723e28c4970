"""Error models of Hopkins' graphical work: what his drawn constructions can be trusted to.

:func:`graphical_error` (a construction with Hopkins' step against the exact one),
:func:`graphical_b_to_overshoot` (his "time from b to the first overshoot" read off
Pell-drawn trajectories) and :func:`pell_rule_rms` (a Pell-drawn response against a printed
column).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._elements import Element
from .._pell import pell_trajectory
from .._simulate import Response, simulate
from .._validate import positive as _positive
from ._pell_servo import pell_response, servo_acceleration
from ._servo import hopkins_plant
from ._trajectories import _root_in

__all__ = ["graphical_error", "graphical_b_to_overshoot", "pell_rule_rms"]


def graphical_error(
    zeta: float,
    element: Element,
    e0: float,
    times: Sequence[float] | np.ndarray,
    *,
    step: float = 0.4,
    centers: Sequence[str] = ("start", "midpoint", "chord"),
    response: Response | None = None,
) -> np.ndarray:
    """How far a Pell construction with Hopkins' step lands from the exact response.

    For each centre rule the whole step response is drawn by Pell's method
    (:func:`pell_response`) and read at ``times``; the result is the largest
    ``|e_Pell - e_exact| / e0`` over the rules, per time. It measures the accuracy that a
    graphical construction with that step has, independently of any thesis number.

    Parameters
    ----------
    zeta : float
        Damping ratio (> 0).
    element : Element
        The amplifier.
    e0 : float
        Step (> 0).
    times : array_like
        Times to read (>= 0).
    step : float
        Arc angle = time step of the construction (> 0); Hopkins' marks are 0.4 apart.
    centers : sequence of str
        The centre rules to envelope (see :func:`nlservo.pell_step`).
    response : Response, optional
        The exact response (simulated if omitted).

    Returns
    -------
    ndarray
        Largest deviation in units of ``e/e0``, per time.

    References
    ----------
    Hopkins 1964, Section II.A.1 ("The graphical method, if carefully done, seems to give
    sufficiently accurate results"); Pell 1957.

    Examples
    --------
    >>> from nlservo import Linear
    >>> err = graphical_error(0.8, Linear(), 1.0, [0.8, 1.2, 2.0])
    >>> bool(0.02 < err.max() < 0.08)
    True
    """
    zeta = _positive("zeta", zeta)
    e0 = _positive("e0", e0)
    times = np.asarray(times, dtype=float).reshape(-1)
    if times.size == 0 or np.any(times < 0) or not np.all(np.isfinite(times)):
        raise ValueError("times must be a non-empty array of finite values >= 0")
    if len(centers) == 0:
        raise ValueError("centers must name at least one centre rule")
    t_end = float(times.max()) + 1e-9
    if response is None:
        response = simulate(hopkins_plant(zeta), element, r=e0, t_end=max(t_end, 1e-6))
    exact = np.asarray(response.e_at(times), dtype=float)
    worst = np.zeros(times.size)
    for c in centers:
        tr = pell_response(zeta, element, e0, step, max(t_end, step), center=c)
        worst = np.maximum(worst, np.abs(tr.at(times)[0] - exact) / e0)
    return worst


def graphical_b_to_overshoot(
    zeta: float,
    level: float = 0.5,
    e0: float = 1.0,
    *,
    step: float = 0.4,
    center: str = "midpoint",
) -> float | None:
    """Hopkins' "time from b to the first overshoot", read off Pell-drawn trajectories 1 and 3.

    Trajectory 1 (saturated) is drawn by Pell's method from ``(e0, 0)`` down to ``e = level``
    (point a), trajectory 3 (linear) from the same start to its first turning point; the ray
    from the origin through a meets the drawn trajectory 3 at b, and the result is the arc
    time from b to the end of trajectory 3. Compare with
    ``Fig3Construction.b_to_overshoot``, the exact value.

    Parameters
    ----------
    zeta : float
        Damping ratio, ``0 < zeta < 1`` (trajectory 3 must overshoot).
    level : float
        Saturation level (> 0).
    e0 : float
        Initial error (> level).
    step : float
        Arc angle = time step (> 0); Hopkins' marks are 0.4 apart.
    center : {"midpoint", "start", "chord"}
        Pell's centre rule (:func:`nlservo.pell_step`).

    Returns
    -------
    float or None
        None if the ray misses the drawn trajectory 3.

    References
    ----------
    Hopkins 1964, Section II.A.1 (Fig. 3, points a and b); Pell 1957.

    Examples
    --------
    >>> round(graphical_b_to_overshoot(0.8, center="chord"), 2)     # exact 4.21
    4.18
    """
    zeta = _positive("zeta", zeta)
    if zeta >= 1.0:
        raise ValueError(f"zeta must lie in (0, 1) (trajectory 3 must overshoot), got {zeta!r}")
    level = _positive("level", level)
    e0 = _positive("e0", e0)
    if e0 <= level:
        raise ValueError(f"e0 must exceed the saturation level {level}, got {e0!r}")
    step = _positive("step", step)
    t1 = pell_trajectory(
        servo_acceleration(zeta, saturated=level), e0, 0.0, step, stop_e=level, center=center
    )
    t3 = pell_trajectory(servo_acceleration(zeta), e0, 0.0, step, stop_at_turn=True, center=center)
    a = (float(t1.e[-1]), float(t1.edot[-1]))

    def cross(t: float | np.ndarray) -> float | np.ndarray:
        e, v = t3.at(t)
        if np.ndim(t):  # a grid at once: the same products, element by element
            return e * a[1] - v * a[0]
        return float(e[0] * a[1] - v[0] * a[0])

    root = _root_in(cross, float(t3.t[0]) + 1e-9, float(t3.t[-1]), n=2000)
    return None if root is None else float(t3.t[-1] - root)


def pell_rule_rms(
    zeta: float,
    element: Element,
    e0: float,
    times: Sequence[float] | np.ndarray,
    values: Sequence[float] | np.ndarray,
    *,
    step: float = 0.4,
    centers: Sequence[str] = ("start", "midpoint", "chord"),
) -> dict[str, float]:
    """How close a printed column is to a Pell construction with each centre rule.

    Parameters
    ----------
    zeta : float
        Damping ratio (> 0).
    element : Element
        The amplifier of the column's system.
    e0 : float
        Step (> 0).
    times, values : array_like
        Printed ``T`` and ``e/e0`` (leave out the misprints).
    step : float
        Arc angle = time step (> 0).
    centers : sequence of str
        Centre rules to try (:func:`nlservo.pell_step`).

    Returns
    -------
    dict of str to float
        ``rms(printed - e_Pell(T) / e0)`` per centre rule.

    References
    ----------
    Hopkins 1964, Section II.A.1 ("Both trajectories were plotted using Pell's method") and
    Tables 1-9; Pell 1957.

    Examples
    --------
    A column drawn with the chord rule is recognised as such:

    >>> from nlservo import Linear
    >>> from nlservo.hopkins import pell_response
    >>> T = np.arange(0.0, 4.4, 0.4)
    >>> v = pell_response(0.8, Linear(), 1.0, 0.4, 4.0, center="chord").at(T)[0]
    >>> r = pell_rule_rms(0.8, Linear(), 1.0, T, v)
    >>> min(r, key=r.get)
    'chord'
    """
    zeta = _positive("zeta", zeta)
    e0 = _positive("e0", e0)
    T = np.asarray(times, dtype=float).reshape(-1)
    v = np.asarray(values, dtype=float).reshape(-1)
    if T.shape != v.shape or T.size == 0 or np.any(T < 0) or not np.all(np.isfinite(T)):
        raise ValueError("times and values must be non-empty arrays of the same length, T >= 0")
    if len(centers) == 0:
        raise ValueError("centers must name at least one centre rule")
    t_end = max(float(T.max()), step) + 1e-9
    out = {}
    for c in centers:
        tr = pell_response(zeta, element, e0, step, t_end, center=c)
        out[c] = float(np.sqrt(np.mean((v - tr.at(T)[0] / e0) ** 2)))
    return out
