"""Pell's graphical phase-plane construction, as a teaching aid and an error model.

Hopkins (1964, Section II.A.1) plotted and time-scaled his phase-plane trajectories "using
Pell's method" (Pell 1957, his reference 7). For a second-order equation written as

    e'' = a(e, e'),        (Hopkins Eqs. 5 and 6: a = -2 zeta e' - e  or  -2 zeta e' -+ 0.5)

with the error ``e`` on the abscissa and the rate ``e'`` on the ordinate (equal scales,
normalised time), the normal to the trajectory at a point ``P = (e, e')`` meets the ``e`` axis
at

    C = (e + a(e, e'), 0).

Pell draws a short arc about ``C`` through ``P``. About that point the phase point turns
clockwise at exactly unit angular rate: with ``theta`` the angle of ``P - C``,
``e - x_c = -a`` and ``|P - C|^2 = a^2 + e'^2``,

    d(theta)/dt = [(e - x_c) e'' - e'^2] / |P - C|^2 = -(a^2 + e'^2) / (a^2 + e'^2) = -1,

so an arc of angle ``dtheta`` radians takes ``dt = dtheta`` time units: the construction is
time-scaled as it is drawn (for the undamped oscillator, the arcs are the exact circles). With
``C`` taken at the start of each arc the construction is first-order accurate; taking ``C`` at
the (predicted) middle of the arc, as a careful draftsman does, makes it second-order.

The classical alternative time scale, ``dt = de / e'_mean`` along a drawn trajectory, is
:func:`mean_velocity_times`.

This module is a model of the graphical work, not a solver for the book's numbers: those come
from the exact engine. The construction applied to Hopkins' servo, and the accuracy of his
0.4-unit steps, are in :mod:`nlservo.hopkins` (``pell_convergence``, ``pell_response``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ._validate import finite as _finite
from ._validate import one_of
from ._validate import positive as _positive

__all__ = [
    "pell_center",
    "pell_step",
    "PellTrajectory",
    "pell_trajectory",
    "mean_velocity_times",
]

_CENTERS = ("start", "midpoint", "chord")

Acceleration = Callable[[float, float], float]


def pell_center(accel: Acceleration, e: float, edot: float) -> float:
    """Abscissa of Pell's centre: where the normal to the trajectory at ``(e, e')`` meets the axis.

    Parameters
    ----------
    accel : callable
        ``accel(e, edot)`` returns ``e''``.
    e, edot : float
        The phase point.

    Returns
    -------
    float
        ``x_c = e + accel(e, edot)``.

    References
    ----------
    Pell 1957 (Hopkins 1964, ref. 7); Hopkins 1964, Section II.A.1.

    Examples
    --------
    The undamped oscillator turns about the origin:

    >>> pell_center(lambda e, v: -e, 0.7, -0.2)
    0.0
    """
    return float(e + accel(e, edot))


def _rotate(e: float, edot: float, xc: float, dtheta: float) -> tuple[float, float]:
    """Turn the phase point clockwise by ``dtheta`` about ``(xc, 0)`` (forward in time)."""
    c, s = math.cos(dtheta), math.sin(dtheta)
    dx, dy = e - xc, edot
    return xc + dx * c + dy * s, -dx * s + dy * c


def pell_step(
    accel: Acceleration, e: float, edot: float, dtheta: float, *, center: str = "midpoint"
) -> tuple[float, float, float]:
    """One arc of Pell's construction.

    Parameters
    ----------
    accel : callable
        ``accel(e, edot)`` returns ``e''``.
    e, edot : float
        Start of the arc.
    dtheta : float
        Angle of the arc in radians, which is also its duration; negative runs backwards in
        time (counter-clockwise), as Hopkins does for trajectory 2.
    center : {"midpoint", "start", "chord"}
        Where the centre is taken: at the start of the arc (Pell's construction as drawn,
        first order); at the middle of the arc predicted with the start centre (second
        order); or at the midpoint of the chord of a trial arc, the trial redrawn twice (the
        draftsman's correction; second order).

    Returns
    -------
    e1, edot1, xc : float
        End of the arc and the centre used.

    References
    ----------
    Pell 1957 (Hopkins 1964, ref. 7).

    Examples
    --------
    A quarter turn of the undamped oscillator is exact:

    >>> e1, v1, xc = pell_step(lambda e, v: -e, 1.0, 0.0, math.pi / 2)
    >>> round(e1, 12) + 0.0, round(v1, 12)
    (0.0, -1.0)
    """
    one_of("center", center, _CENTERS)
    dtheta = _finite("dtheta", dtheta)
    xc = pell_center(accel, e, edot)
    if center == "midpoint":
        em, vm = _rotate(e, edot, xc, 0.5 * dtheta)
        xc = pell_center(accel, em, vm)
    elif center == "chord":
        for _ in range(2):
            e1, v1 = _rotate(e, edot, xc, dtheta)
            xc = pell_center(accel, 0.5 * (e + e1), 0.5 * (edot + v1))
    e1, v1 = _rotate(e, edot, xc, dtheta)
    return e1, v1, xc


@dataclass(frozen=True)
class PellTrajectory:
    """The points of a Pell construction.

    Attributes
    ----------
    t : ndarray
        Time of each point by the arc angles (``dt = dtheta``); decreasing when run backwards.
    e, edot : ndarray
        The phase points.
    centers : ndarray
        Abscissa of the centre of each arc (``len(t) - 1`` values).
    step : float
        The nominal arc angle (time step).
    center : str
        ``"start"`` or ``"midpoint"``.
    """

    t: np.ndarray
    e: np.ndarray
    edot: np.ndarray
    centers: np.ndarray
    step: float
    center: str

    def __len__(self) -> int:
        return self.t.size

    def at(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Read the drawn construction at time(s) ``t``: a point along the arc that spans it.

        Raises ``ValueError`` outside the constructed time range.
        """
        tq = np.atleast_1d(np.asarray(t, dtype=float))
        lo, hi = min(self.t[0], self.t[-1]), max(self.t[0], self.t[-1])
        tol = 1e-12 * max(1.0, abs(hi))
        if np.any(tq < lo - tol) or np.any(tq > hi + tol):
            raise ValueError(f"t must lie in the constructed range [{lo}, {hi}]")
        sgn = 1.0 if self.t[-1] >= self.t[0] else -1.0
        k = np.clip(np.searchsorted(sgn * self.t, sgn * tq, side="right") - 1, 0, self.t.size - 2)
        e_out = np.empty(tq.size)
        v_out = np.empty(tq.size)
        for i, (kk, tt) in enumerate(zip(k, tq, strict=True)):
            e_out[i], v_out[i] = _rotate(
                self.e[kk], self.edot[kk], self.centers[kk], tt - self.t[kk]
            )
        return e_out, v_out

    def mean_velocity_times(self) -> np.ndarray:
        """The same points time-scaled by ``dt = de / e'_mean``; see :func:`mean_velocity_times`."""
        return mean_velocity_times(self.e, self.edot, t0=float(self.t[0]))


def _event_value(e: float, v: float, stop_e: float | None, stop_turn: bool) -> float:
    return (e - stop_e) if stop_e is not None else v


def pell_trajectory(
    accel: Acceleration,
    e0: float,
    edot0: float,
    step: float,
    *,
    t_end: float | None = None,
    stop_e: float | None = None,
    stop_at_turn: bool = False,
    center: str = "midpoint",
    backward: bool = False,
    max_steps: int = 100_000,
) -> PellTrajectory:
    """Draw a trajectory by Pell's method, arc by arc, from ``(e0, edot0)``.

    Parameters
    ----------
    accel : callable
        ``accel(e, edot)`` returns ``e''`` (e.g. :func:`nlservo.hopkins.servo_acceleration`).
    e0, edot0 : float
        Starting point.
    step : float
        Arc angle = time step (> 0). Hopkins' timing marks are 0.4 units apart.
    t_end : float, optional
        Stop after this much time (> 0); the last arc is shortened to land on it.
    stop_e : float, optional
        Stop where ``e`` first reaches this value (e.g. the saturation level, where the
        amplifier leaves saturation); the last arc is shortened to land on it.
    stop_at_turn : bool
        Stop at the first turning point ``e' = 0`` (e.g. the first overshoot); a start at rest
        does not count.
    center : {"midpoint", "start", "chord"}
        See :func:`pell_step`.
    backward : bool
        Draw backwards in time (Hopkins' trajectory 2 is run backwards from its overshoot).
    max_steps : int
        Guard against a stop condition that is never met.

    Returns
    -------
    PellTrajectory

    Raises
    ------
    ValueError
        If no stop condition is given, a parameter is out of range, or the stop condition is
        not met within ``max_steps`` arcs.

    References
    ----------
    Pell 1957 (Hopkins 1964, ref. 7); Hopkins 1964, Section II.A.1 and Fig. 3.

    Examples
    --------
    Hopkins' trajectory 3 (linear, zeta = 0.8, from e = 1 at rest) with his 0.4-unit steps,
    to its first overshoot:

    >>> accel = lambda e, v: -1.6 * v - e            # Hopkins' Eq. 5 at zeta = 0.8
    >>> tr = pell_trajectory(accel, 1.0, 0.0, 0.4, stop_at_turn=True)
    >>> tr.e[:6].round(2).tolist()                   # exact: 1, 0.94, 0.79, 0.62, 0.46, 0.32
    [1.0, 0.95, 0.81, 0.65, 0.49, 0.35]
    >>> round(float(tr.t[-1]), 2), round(float(tr.e[-1]), 3)   # exact: pi / 0.6 = 5.24, -0.015
    (5.09, -0.025)
    """
    one_of("center", center, _CENTERS)
    e0 = _finite("e0", e0)
    edot0 = _finite("edot0", edot0)
    step = _positive("step", step)
    if t_end is None and stop_e is None and not stop_at_turn:
        raise ValueError("give a stop condition: t_end, stop_e or stop_at_turn=True")
    if t_end is not None:
        t_end = _positive("t_end", t_end)
    if stop_e is not None:
        stop_e = _finite("stop_e", stop_e)
        if stop_e == e0:
            raise ValueError(f"stop_e must differ from e0 = {e0}, got {stop_e!r}")
    if int(max_steps) < 1:
        raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
    sgn = -1.0 if backward else 1.0
    use_event = stop_e is not None or stop_at_turn
    ts, es, vs, cs = [0.0], [e0], [edot0], []
    e, v, t = e0, edot0, 0.0
    for _ in range(int(max_steps)):
        h = step if t_end is None else min(step, t_end - t)
        e1, v1, xc = pell_step(accel, e, v, sgn * h, center=center)
        if use_event:
            g0 = _event_value(e, v, stop_e, stop_at_turn)
            g1 = _event_value(e1, v1, stop_e, stop_at_turn)
            crossed = g0 * g1 < 0 or (g1 == 0 and g0 != 0)
            if crossed:

                def g(frac: float, _e=e, _v=v, _h=h) -> float:
                    ee, vv, _ = pell_step(accel, _e, _v, sgn * frac * _h, center=center)
                    return _event_value(ee, vv, stop_e, stop_at_turn)

                frac = 1.0 if g1 == 0 else brentq(g, 0.0, 1.0, xtol=1e-15, rtol=1e-15)
                h = frac * h
                e1, v1, xc = pell_step(accel, e, v, sgn * h, center=center)
                if stop_e is not None:
                    e1 = stop_e
                else:
                    v1 = 0.0
        t += h
        ts.append(sgn * t)
        es.append(e1)
        vs.append(v1)
        cs.append(xc)
        e, v = e1, v1
        if use_event and crossed:
            break
        if t_end is not None and t >= t_end * (1 - 1e-15):
            if not use_event:
                break
            raise ValueError(
                f"the stop condition was not met by t_end = {t_end}; increase t_end or drop it"
            )
    else:
        raise ValueError(
            f"the stop condition was not met within max_steps = {max_steps} arcs of {step}"
        )
    return PellTrajectory(
        t=np.array(ts),
        e=np.array(es),
        edot=np.array(vs),
        centers=np.array(cs),
        step=step,
        center=center,
    )


def mean_velocity_times(e: np.ndarray, edot: np.ndarray, *, t0: float = 0.0) -> np.ndarray:
    """Time-scale a drawn trajectory by ``dt = de / e'_mean`` (the classical phase-plane rule).

    Parameters
    ----------
    e, edot : array_like
        Points along the trajectory, in order.
    t0 : float
        Time of the first point.

    Returns
    -------
    ndarray
        Times of the points.

    Raises
    ------
    ValueError
        If the arrays differ in length, hold non-finite values, or a step has zero mean
        velocity (at a turning point the rule cannot time the step: use the arc angles).

    References
    ----------
    Hopkins 1964, Eq. 9 (``dT = de / e'``) and Section II.A.1 (time scaling).

    Examples
    --------
    Uniform motion at rate -0.25 over 0.5 units of error takes 2 time units:

    >>> mean_velocity_times([1.0, 0.5], [-0.25, -0.25]).tolist()
    [0.0, 2.0]
    """
    e = np.asarray(e, dtype=float).reshape(-1)
    v = np.asarray(edot, dtype=float).reshape(-1)
    if e.shape != v.shape:
        raise ValueError(f"e and edot must have the same length, got {e.size} and {v.size}")
    if not (np.all(np.isfinite(e)) and np.all(np.isfinite(v))):
        raise ValueError("e and edot must contain only finite values")
    vm = 0.5 * (v[1:] + v[:-1])
    if np.any(vm == 0):
        k = int(np.flatnonzero(vm == 0)[0])
        raise ValueError(
            f"step {k} has zero mean velocity (a turning point): de / e'_mean is undefined there"
        )
    return _finite("t0", t0) + np.concatenate([[0.0], np.cumsum(np.diff(e) / vm)])
