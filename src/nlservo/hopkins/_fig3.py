"""Hopkins' Fig. 3: the phase-plane design of the dropout point, computed exactly.

Hopkins (1964, Section II.A) designs the dropout point of the compensator on the phase plane of
the normalised servo ``e'' + 2 zeta e' = -u`` (Eqs. 5 and 6; the amplifier saturates at 0.5):

* trajectory 1: saturated, from the initial error at rest (Eq. 6);
* trajectory 3: linear, from the same point (Eq. 5), to its first overshoot;
* trajectory 2: the linear trajectory whose first overshoot is the allowed one (point d), run
  backwards until it meets trajectory 1 (point e): the error there is the dropout point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from .._lti import AffineFlow
from .._phaseplane import _bracketed_newton
from .._validate import positive as _positive
from ._trajectories import (
    _cross2,
    _grid_values,
    _lin_flow,
    _root_in,
    _sat_flow,
    _time_to_level,
    _TwoWayFlow,
)

__all__ = ["PhasePoint", "Fig3Construction", "phase_plane_construction"]


@dataclass(frozen=True)
class PhasePoint:
    """A point of the construction: ``(e, edot)`` and its time on the trajectory named."""

    e: float
    edot: float
    t: float

    def hopkins(self) -> tuple[float, float]:
        """The point in Hopkins' orientation (he plots ``-e``: trajectory 1 starts at -1)."""
        return -self.e, -self.edot


@dataclass(frozen=True)
class Fig3Construction:
    """Hopkins' Figure 3, exactly: trajectories 1, 2, 3 and the points a to e.

    The signs are the model's (a positive step: ``e`` starts at ``+e0`` and falls); Hopkins
    plots the mirror image (``-e``), which :meth:`PhasePoint.hopkins` gives.

    Attributes
    ----------
    zeta, level, e0, overshoot : float
        The design data (``overshoot`` is the allowed first overshoot, absolute units).
    a : PhasePoint
        Trajectory 1 at ``e = level``: where the uncompensated system leaves saturation
        (``t`` on trajectory 1).
    b : PhasePoint
        Where the ray from the origin through ``a`` meets trajectory 3 (``t`` on trajectory 3).
    c : PhasePoint
        Trajectory 1 at ``e = 0``: the latest possible dropout (``t`` on trajectory 1).
    d : PhasePoint
        The allowed overshoot ``(-overshoot, 0)``, end of trajectory 2 (``t = 0``).
    e : PhasePoint
        Trajectory 2 meets trajectory 1: the dropout point ``e.e`` (``t`` on trajectory 1).
    trajectory2_duration : float
        Time along trajectory 2 from ``e`` to ``d``.
    overshoot_time_3 : float or None
        Time of trajectory 3's first overshoot (None for ``zeta >= 1``: it has none).
    b_to_overshoot : float or None
        ``overshoot_time_3 - b.t``: Hopkins' "3.8 time units from the first overshoot".
    """

    zeta: float
    level: float
    e0: float
    overshoot: float
    a: PhasePoint
    b: PhasePoint
    c: PhasePoint
    d: PhasePoint
    e: PhasePoint
    trajectory2_duration: float
    overshoot_time_3: float | None
    b_to_overshoot: float | None
    _sat: AffineFlow = field(repr=False)
    _lin: _TwoWayFlow = field(repr=False)

    @property
    def dropout(self) -> float:
        """The dropout point: the error at point e."""
        return self.e.e

    def trajectory1(self, t: np.ndarray) -> np.ndarray:
        """Trajectory 1 (saturated, from ``(e0, 0)``) at times ``t``; shape (len(t), 2)."""
        return self._sat.states([self.e0, 0.0], np.atleast_1d(t))

    def trajectory3(self, t: np.ndarray) -> np.ndarray:
        """Trajectory 3 (linear, from ``(e0, 0)``) at times ``t``; shape (len(t), 2)."""
        return self._lin.states([self.e0, 0.0], np.atleast_1d(t))

    def trajectory2(self, t: np.ndarray) -> np.ndarray:
        """Trajectory 2 at times ``t`` measured from point e (``0 <= t <= trajectory2_duration``)."""
        return self._lin.states([self.e.e, self.e.edot], np.atleast_1d(t))

    def time_near_overshoot(self, radius: float) -> float:
        """Time trajectory 3 spends within ``radius`` of its first-overshoot point before it.

        On a drawn phase plane the timing marks closer than the plot's resolution to the
        overshoot point cannot be told apart from it, so a count of marks "to the first
        overshoot" is uncertain by this much.

        Parameters
        ----------
        radius : float
            Resolution of the plot in phase-plane units (> 0), e.g. 0.01 = 1 % of a 1-unit
            full scale.

        Returns
        -------
        float

        Raises
        ------
        ValueError
            If ``radius`` is not positive or trajectory 3 has no overshoot (``zeta >= 1``).

        References
        ----------
        Hopkins 1964, Section II.A.1 (Fig. 3: "counting the time units from point b to the
        first overshoot").

        Examples
        --------
        >>> fig3 = phase_plane_construction(0.8)
        >>> round(fig3.time_near_overshoot(0.01), 3)
        0.455
        """
        radius = _positive("radius", radius)
        if self.overshoot_time_3 is None:
            raise ValueError(f"trajectory 3 has no overshoot for zeta = {self.zeta} >= 1")
        t_os = self.overshoot_time_3
        x_os = self._lin.state([self.e0, 0.0], t_os)

        def dist(s: float | np.ndarray) -> float | np.ndarray:
            x = self._lin.state([self.e0, 0.0], t_os - s)
            if np.ndim(s):  # a grid at once (the scan; its doubtful signs are rechecked)
                return np.hypot(x[0] - x_os[0], x[1] - x_os[1]) - radius
            return float(math.hypot(x[0] - x_os[0], x[1] - x_os[1]) - radius)

        if dist(t_os) <= 0:
            return float(t_os)
        root = _root_in(dist, 0.0, t_os, n=2000)
        return float(t_os if root is None else root)

    def meets_trajectory3(self) -> PhasePoint:
        """Where trajectory 1 crosses trajectory 3 again after the start (``t`` on trajectory 1).

        A dropout there puts the compensated system on trajectory 3 itself: its overshoot is
        the linear system's (the criterion of Hopkins' zeta = 0.5 design).

        Raises ``ValueError`` if the trajectories do not cross while trajectory 1 is above
        ``e = 0``.
        """
        return _trajectory1_meets_linear(self._sat, self._lin, self.e0, (self.e0, 0.0))


def _trajectory1_meets_linear(
    sat: AffineFlow, lin: _TwoWayFlow, e0: float, lin_start: tuple[float, float]
) -> PhasePoint:
    """First crossing (0 < e < e0) of trajectory 1 with the linear trajectory from ``lin_start``.

    Both are graphs ``e' = v(e)`` on their first monotone runs; the crossing is the root of
    ``v_1(e) - v_3(e)``, scanned downwards from the start.
    """
    x1 = np.array([e0, 0.0])
    x3 = np.asarray(lin_start, dtype=float)
    zeta = -0.5 * float(lin.M[1, 1])
    t_end3 = math.pi / math.sqrt(1.0 - zeta * zeta) if zeta < 1.0 else 80.0 / zeta
    e_end3 = float(lin.state(x3, t_end3)[0])

    def rate1(e: float) -> float:
        return float(sat.state(x1, _time_to_level(sat, x1, e, "trajectory 1"))[1])

    def rate3(e: float) -> float:
        t = brentq(lambda s: float(lin.state(x3, s)[0] - e), 0.0, t_end3, xtol=1e-15)
        return float(lin.state(x3, t)[1])

    def gap(e: float | np.ndarray) -> float | np.ndarray:
        if np.ndim(e) == 0:
            return rate1(e) - rate3(e)
        # a grid at once: both times by safeguarded Newton steps on the batched states
        # (_grid_values rechecks every doubtful sign with the scalar gap above)
        ea = np.asarray(e, dtype=float)
        t1 = _falling_times(sat, x1, ea, _time_to_level(sat, x1, float(ea.min()), "trajectory 1"))
        t3 = _falling_times(lin, x3, ea, t_end3)
        return sat.states(x1, t1)[:, 1] - lin.states(x3, t3)[:, 1]

    lo = max(0.0, e_end3)
    grid = np.linspace(e0 * (1 - 1e-6), lo + 1e-9 * e0, 801)
    # the signs of the point-by-point scan (one vectorised call, doubtful signs rechecked)
    vals = _grid_values(gap, grid)
    prev_e, prev = None, None
    for ee, val in zip(grid, vals, strict=True):
        if prev is not None and prev > 0 >= val:
            root = brentq(lambda x: rate1(x) - rate3(x), ee, prev_e, xtol=1e-15)
            t = _time_to_level(sat, x1, root, "trajectory 1")
            return PhasePoint(float(root), rate1(root), t)
        prev_e, prev = ee, val
    raise ValueError(
        "trajectory 1 does not cross trajectory 3 above e = 0: no dropout in (0, level) puts "
        "the compensated system on trajectory 3"
    )


def _falling_times(flow, x0: np.ndarray, levels: np.ndarray, t_hi: float) -> np.ndarray:
    """Times in ``[0, t_hi]`` where ``e`` (falling there from ``x0``) equals each of ``levels``.

    All at once: safeguarded Newton steps (a step leaving its bracket bisects instead) on the
    batched states, until no time moves by more than ``1e-15 max(1, t_hi)``; levels outside
    the run's range end at the bracket's ends. Accurate to rounding, not the bits of a
    scalar root search: it decides only signs that are far from doubtful.
    """
    lo, hi = np.zeros(levels.size), np.full(levels.size, float(t_hi))

    def e_and_rate(t):
        x = flow.states(x0, t)
        return x[:, 0], x[:, 1]

    return _bracketed_newton(e_and_rate, levels, lo, hi, 0.5 * (lo + hi), -1, t_hi, 200)


def phase_plane_construction(
    zeta: float, level: float = 0.5, e0: float = 1.0, overshoot: float = 0.05
) -> Fig3Construction:
    """Hopkins' Figure 3 computed exactly: the dropout point for an allowed overshoot.

    Trajectory 2 is the linear trajectory through ``d = (-overshoot, 0)`` (its first
    overshoot), run backwards in time until it meets trajectory 1, the saturated trajectory
    from ``(e0, 0)``; the error at the meeting point e is the dropout point. Trajectory 1 is
    written in closed form as a function of the rate,
    ``e_1(v) = e0 - v / (2 zeta) + (level / (4 zeta^2)) ln(1 + 2 zeta v / level)``.

    Parameters
    ----------
    zeta : float
        Damping ratio (> 0).
    level : float
        Saturation level (> 0).
    e0 : float
        Initial error, at rest (> level: the amplifier must saturate).
    overshoot : float
        Allowed first overshoot in absolute units (> 0).

    Returns
    -------
    Fig3Construction

    Raises
    ------
    ValueError
        If a parameter is out of range, or no dropout in ``(0, level)`` gives the overshoot:
        the uncompensated system (dropout at the level) already overshoots at least this much,
        or even holding saturation down to ``e = 0`` overshoots less. The message gives the
        achievable range.

    References
    ----------
    Hopkins 1964, Section II.A.1-2, Eqs. 5 and 6, Fig. 3 (points a to e).

    Examples
    --------
    Hopkins' example (zeta = 0.8, overshoot 0.05; graphical answer 0.14):

    >>> fig3 = phase_plane_construction(0.8)
    >>> round(fig3.dropout, 4), round(fig3.a.edot, 4)
    (0.1494, -0.3033)
    """
    zeta = _positive("zeta", zeta)
    level = _positive("level", level)
    e0 = _positive("e0", e0)
    overshoot = _positive("overshoot", overshoot)
    if e0 <= level:
        raise ValueError(
            f"e0 must exceed the saturation level {level} (else the amplifier never "
            f"saturates and there is nothing to compensate), got {e0!r}"
        )
    sat, lin = _sat_flow(zeta, level), _TwoWayFlow(_lin_flow(zeta))
    x_start = np.array([e0, 0.0])
    # point a: uncompensated dropout; point c: trajectory 1 at e = 0
    t_a = _time_to_level(sat, x_start, level, "trajectory 1")
    xa = sat.state(x_start, t_a)
    a = PhasePoint(float(xa[0]), float(xa[1]), t_a)
    t_c = _time_to_level(sat, x_start, 0.0, "trajectory 1")
    xc = sat.state(x_start, t_c)
    c = PhasePoint(0.0, float(xc[1]), t_c)
    # trajectory 3: its first overshoot, and point b on the ray O-a
    t_os3 = math.pi / math.sqrt(1.0 - zeta * zeta) if zeta < 1.0 else None
    t_b_max = t_os3 if t_os3 is not None else 60.0 / zeta
    t_b = _root_in(lambda t: _cross2(lin.state(x_start, t), (a.e, a.edot)), 1e-12, t_b_max)
    if t_b is None:
        raise ValueError(
            "the ray from the origin through point a misses trajectory 3 (a heavily damped "
            "servo leaving saturation faster than the linear one ever moves)"
        )
    xb = lin.state(x_start, t_b)
    b = PhasePoint(float(xb[0]), float(xb[1]), t_b)
    # point e: trajectory 2 (backwards from d) meets trajectory 1
    vinf = level / (2.0 * zeta)
    d = PhasePoint(-overshoot, 0.0, 0.0)
    xd = np.array([-overshoot, 0.0])

    def e1_of_rate(v: float) -> float:
        return (
            e0
            - v / (2.0 * zeta)
            + (level / (4.0 * zeta * zeta)) * math.log1p(2.0 * zeta * v / level)
        )

    def g(tau: float) -> float:
        x2 = lin.state(xd, -tau)
        if x2[1] <= -vinf:
            return math.inf  # past trajectory 1's speed limit: certainly beyond it
        return float(x2[0] - e1_of_rate(float(x2[1])))

    # backwards from d, e rises; the first tau where trajectory 2 passes trajectory 1
    tau_hi = 0.05
    while g(tau_hi) < 0:
        tau_hi *= 1.5
        x2 = lin.state(xd, -tau_hi)
        if x2[0] > 50.0 * e0 or tau_hi > 1e3:
            raise ValueError("trajectory 2 does not meet trajectory 1")  # pragma: no cover
    if math.isinf(g(tau_hi)):
        # bracket the crossing below the speed limit
        lo = 0.0
        hi = tau_hi
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            gm = g(mid)
            if math.isinf(gm):
                hi = mid
            elif gm < 0:
                lo = mid
            else:
                hi = mid
                break
        tau_hi = hi
    tau_e = float(brentq(g, 0.0, tau_hi, xtol=1e-15, rtol=1e-15))
    xe = lin.state(xd, -tau_e)
    e_drop = float(xe[0])
    # the construction is valid for a dropout in (0, level)
    if e_drop >= level or e_drop <= 0.0:
        unc = _linear_first_overshoot(lin, np.array([a.e, a.edot]))
        full = _linear_first_overshoot(lin, np.array([0.0, c.edot]))
        raise ValueError(
            f"no dropout in (0, level) = (0, {level}) gives an overshoot of {overshoot}: it "
            f"must lie between {unc:.6g} (the uncompensated system, dropout at the level) and "
            f"{full:.6g} (saturated down to e = 0) for zeta = {zeta}, e0 = {e0}"
        )
    t_e = _time_to_level(sat, x_start, e_drop, "trajectory 1")
    return Fig3Construction(
        zeta=zeta,
        level=level,
        e0=e0,
        overshoot=overshoot,
        a=a,
        b=b,
        c=c,
        d=d,
        e=PhasePoint(e_drop, float(xe[1]), t_e),
        trajectory2_duration=tau_e,
        overshoot_time_3=t_os3,
        b_to_overshoot=None if t_os3 is None else t_os3 - t_b,
        _sat=sat,
        _lin=lin,
    )


def _linear_first_overshoot(lin: _TwoWayFlow, x0: np.ndarray) -> float:
    """First overshoot (>= 0) of the linear motion from ``x0`` (e > 0): ``-e`` at ``e' = 0``."""

    def v(t: float) -> float:
        return float(lin.state(x0, t)[1])

    # the rate is negative until the first turning point (if any)
    grid = np.linspace(0.0, 60.0, 6001)[1:]
    vals = lin.states(x0, grid)[:, 1]
    idx = np.flatnonzero(vals >= 0)
    if idx.size == 0:
        return 0.0
    k = int(idx[0])
    lo = grid[k - 1] if k > 0 else 0.0
    t_turn = brentq(v, lo, grid[k], xtol=1e-15) if vals[k] != 0 else grid[k]
    return max(0.0, -float(lin.state(x0, t_turn)[0]))
