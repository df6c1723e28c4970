"""Pell's construction applied to Hopkins' servo: the accuracy of his graphical responses.

Hopkins (1964, Section II.A.1) drew and time-scaled his phase-plane trajectories "using Pell's
method" (the general construction is :func:`nlservo.pell_trajectory`). Here it is applied to
his normalised servo, region by region of the amplifier (:func:`pell_response`), and its
accuracy measured against the exact flow as the step shrinks (:func:`pell_convergence`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .._elements import Element
from .._lti import AffineFlow
from .._pell import _CENTERS, PellTrajectory, pell_step, pell_trajectory
from .._validate import finite as _finite
from .._validate import one_of
from .._validate import positive as _positive

__all__ = [
    "ServoAcceleration",
    "servo_acceleration",
    "PellConvergence",
    "pell_convergence",
    "pell_response",
]


@dataclass(frozen=True)
class ServoAcceleration:
    """The error acceleration of Hopkins' servo on one region of the amplifier.

    ``e'' = -2 zeta e' - (gain e + drive)``: with ``gain = 1, drive = 0`` the linear region
    (Hopkins Eq. 5), with ``gain = 0, drive = +-0.5`` saturation (Eq. 6 and Eq. 7).

    Calling it returns the acceleration; :meth:`flow` gives the exact affine flow of the same
    equation (state ``(e, e')``), used as the reference in :func:`pell_convergence`.
    """

    zeta: float
    gain: float = 1.0
    drive: float = 0.0

    def __call__(self, e: float, edot: float) -> float:
        return -2.0 * self.zeta * edot - (self.gain * e + self.drive)

    def flow(self) -> AffineFlow:
        """The exact flow of ``(e, e')' = M (e, e') + b``."""
        return AffineFlow([[0.0, 1.0], [-self.gain, -2.0 * self.zeta]], [0.0, -self.drive])


def servo_acceleration(
    zeta: float, *, saturated: float | None = None, gain: float = 1.0
) -> ServoAcceleration:
    """The phase-plane equation of Hopkins' normalised servo, for Pell's construction.

    Parameters
    ----------
    zeta : float
        Damping ratio (>= 0).
    saturated : float, optional
        The constant motor input of a saturated region (e.g. ``+0.5`` for ``e`` above the
        saturation level with a positive step). Omit for the linear region.
    gain : float
        Amplifier gain of the linear region (> 0; Hopkins normalises it to 1).

    Returns
    -------
    ServoAcceleration

    References
    ----------
    Hopkins 1964, Eqs. 5 (linear region) and 6 (saturated region).

    Examples
    --------
    >>> servo_acceleration(0.8)(1.0, 0.0)            # e'' = -e at rest at e = 1
    -1.0
    >>> servo_acceleration(0.8, saturated=0.5)(1.0, 0.0)
    -0.5
    """
    zeta = _finite("zeta", zeta)
    if zeta < 0:
        raise ValueError(f"zeta must be a finite number >= 0, got {zeta!r}")
    if saturated is None:
        return ServoAcceleration(zeta, _positive("gain", gain), 0.0)
    return ServoAcceleration(zeta, 0.0, _finite("saturated", saturated))


@dataclass(frozen=True)
class PellConvergence:
    """Error of Pell's construction against the exact trajectory, versus the step.

    Attributes
    ----------
    steps : ndarray
        Arc angles (time steps).
    error : ndarray
        Largest ``|e_Pell(t_k) - e_exact(t_k)|`` over the points, time by the arc angles.
    error_edot : ndarray
        The same for the rate.
    error_mean_velocity : ndarray
        Largest ``|e_Pell,k - e_exact(t'_k)|`` with the times ``t'_k`` from
        :func:`~nlservo.mean_velocity_times` (``inf`` where that rule breaks down at a turning point).
    order : float
        Least-squares slope of ``log(error)`` against ``log(step)``.
    center : str
    """

    steps: np.ndarray
    error: np.ndarray
    error_edot: np.ndarray
    error_mean_velocity: np.ndarray
    order: float
    center: str


def pell_convergence(
    accel: ServoAcceleration,
    e0: float,
    edot0: float,
    t_end: float,
    steps: np.ndarray,
    *,
    center: str = "midpoint",
) -> PellConvergence:
    """Measure the accuracy of Pell's construction as the step shrinks.

    Parameters
    ----------
    accel : ServoAcceleration
        An affine phase-plane equation (its :meth:`~ServoAcceleration.flow` is the exact
        reference).
    e0, edot0 : float
        Starting point.
    t_end : float
        Length of the construction (> 0).
    steps : array_like
        Arc angles to try (each > 0), at least two distinct values.
    center : {"midpoint", "start", "chord"}
        See :func:`~nlservo.pell_step`.

    Returns
    -------
    PellConvergence

    References
    ----------
    Pell 1957 (Hopkins 1964, ref. 7); Hopkins 1964, Section II.A.1.

    Examples
    --------
    The start-centre construction is first order, the midpoint one second order:

    >>> acc = servo_acceleration(0.8)
    >>> [round(pell_convergence(acc, 1.0, 0.0, 4.0, [0.1, 0.05], center=c).order)
    ...  for c in ("start", "midpoint", "chord")]
    [1, 2, 2]
    """
    if not isinstance(accel, ServoAcceleration):
        raise ValueError(
            "accel must be a ServoAcceleration (from servo_acceleration), which has an exact flow"
        )
    steps = np.asarray(steps, dtype=float).reshape(-1)
    if steps.size < 2 or np.unique(steps).size < 2 or np.any(~np.isfinite(steps)):
        raise ValueError("steps must hold at least two distinct finite values > 0")
    if np.any(steps <= 0):
        raise ValueError("steps must all be > 0")
    t_end = _positive("t_end", t_end)
    flow = accel.flow()
    x0 = np.array([_finite("e0", e0), _finite("edot0", edot0)])
    err, err_v, err_mv = [], [], []
    for h in steps:
        tr = pell_trajectory(accel, x0[0], x0[1], float(h), t_end=t_end, center=center)
        ex = flow.states(x0, tr.t)
        err.append(float(np.max(np.abs(tr.e - ex[:, 0]))))
        err_v.append(float(np.max(np.abs(tr.edot - ex[:, 1]))))
        try:
            tm = tr.mean_velocity_times()
            exm = flow.states(x0, tm)
            err_mv.append(float(np.max(np.abs(tr.e - exm[:, 0]))))
        except ValueError:
            err_mv.append(math.inf)
    err_a = np.array(err)
    if np.any(err_a <= 0):
        order = math.inf  # the construction is exact for this equation
    else:
        order = float(np.polyfit(np.log(steps), np.log(err_a), 1)[0])
    return PellConvergence(
        steps=steps,
        error=err_a,
        error_edot=np.array(err_v),
        error_mean_velocity=np.array(err_mv),
        order=order,
        center=center,
    )


def pell_response(
    zeta: float,
    element: Element,
    e0: float,
    step: float,
    t_end: float,
    *,
    center: str = "midpoint",
) -> PellTrajectory:
    """Hopkins' graphical step response: Pell arcs through every region of the amplifier.

    The servo ``e'' + 2 zeta e' = -u`` with ``u`` from ``element`` (a step ``e0`` from rest).
    In each region the arcs are drawn with the region's equation (Eqs. 5, 6); where ``e``
    reaches a switching threshold of the element the arc is shortened to land on it, and the
    construction continues from there with fresh steps of ``step``, as in Hopkins' tables
    (e.g. Table 1, compensated: 3.5, 3.9, ...).

    Parameters
    ----------
    zeta : float
        Damping ratio (>= 0).
    element : Element
        The amplifier (e.g. ``Saturation(0.5)``, ``HysteresisLimiter(0.5, 0.14)``, ``Linear()``).
    e0 : float
        Initial error (the step), at rest.
    step : float
        Arc angle = time step (> 0).
    t_end : float
        Length of the construction (> 0).
    center : {"midpoint", "start", "chord"}
        See :func:`~nlservo.pell_step`.

    Returns
    -------
    PellTrajectory
        The points (switching points included) and their arcs; :meth:`~nlservo.PellTrajectory.at`
        reads it at any time.

    References
    ----------
    Hopkins 1964, Section II.A.1-3 (Tables 1-9), Eqs. 5 and 6; Pell 1957.

    Examples
    --------
    >>> from nlservo import Saturation
    >>> tr = pell_response(0.8, Saturation(0.5), 1.0, 0.4, 6.0)
    >>> float(round(tr.at(2.0)[0][0], 3))             # exact 0.562; Hopkins Table 1: 0.58
    0.575
    """
    one_of("center", center, _CENTERS)
    zeta = _finite("zeta", zeta)
    if zeta < 0:
        raise ValueError(f"zeta must be a finite number >= 0, got {zeta!r}")
    if not isinstance(element, Element):
        raise ValueError(f"element must be an nlservo Element, got {type(element).__name__}")
    e0 = _finite("e0", e0)
    step = _positive("step", step)
    t_end = _positive("t_end", t_end)
    branch = element.initial_branch(e0)
    ts, es, vs, cs = [0.0], [e0], [0.0], []
    t, e, v = 0.0, e0, 0.0
    guard = 0
    while t < t_end * (1 - 1e-15):
        guard += 1
        if guard > 1_000_000:  # pragma: no cover - defensive
            raise ValueError("too many arcs: step is too small for t_end")
        br = element.branches[branch]
        acc = ServoAcceleration(zeta, br.gain, br.offset)
        h = min(step, t_end - t)
        e1, v1, xc = pell_step(acc, e, v, h, center=center)
        hit = None
        for tr in element.transitions(branch):
            g0 = (e - tr.threshold) * tr.direction
            g1 = (e1 - tr.threshold) * tr.direction
            if g0 < 0 <= g1:

                def g(frac: float, _e=e, _v=v, _thr=tr.threshold, _acc=acc, _h=h) -> float:
                    return pell_step(_acc, _e, _v, frac * _h, center=center)[0] - _thr

                frac = brentq(g, 0.0, 1.0, xtol=1e-15, rtol=1e-15)
                if hit is None or frac < hit[0]:
                    hit = (frac, tr)
        if hit is not None:
            frac, tr = hit
            h = frac * h
            e1, v1, xc = pell_step(acc, e, v, h, center=center)
            e1 = tr.threshold
            branch = tr.target
        t += h
        ts.append(t)
        es.append(e1)
        vs.append(v1)
        cs.append(xc)
        e, v = e1, v1
    return PellTrajectory(
        t=np.array(ts),
        e=np.array(es),
        edot=np.array(vs),
        centers=np.array(cs),
        step=step,
        center=center,
    )
