"""How far Hopkins' servos are from time-optimal: settling times along steps and over (zeta, e0).

Hopkins (1964, Section III) compares the settling time of his saturated and compensated
normalised servo with the time-optimal (bang-bang) one. :func:`settling_gap` does it along a
range of steps, :func:`optimality_gap_map` over the (zeta, e0) plane; the optimal responses
come from the engine's :func:`nlservo.time_optimal`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import control
import numpy as np

from .._dropout_design import dropout_for_overshoot
from .._elements import HysteresisLimiter, Saturation
from .._optimal import TimeOptimalResult, time_optimal
from .._quasi_optimal import _loop_metrics
from .._validate import finite as _finite
from .._validate import positive as _positive

__all__ = ["SettlingGap", "settling_gap", "GapMap", "optimality_gap_map"]


def _optimal_entry(res: TimeOptimalResult, band: float) -> float:
    """First time ``|e| <= band`` on the optimal trajectory (which has no overshoot)."""
    if abs(res.r) <= band:
        return 0.0
    tc = res.crossings(math.copysign(band, res.r), direction=-1 if res.r > 0 else 1)
    if tc.size == 0:
        raise ValueError("the optimal trajectory never enters the band")
    return float(tc[0])


def _horizon(zeta: float, t_opt: float) -> float:
    """Simulation length: the optimal time plus 12 time constants of the linear loop's
    slowest mode (long enough to settle in the band; not so long that the response decays
    to rounding level, where the engine's crossing search is fragile)."""
    slow = zeta - math.sqrt(zeta * zeta - 1) if zeta > 1 else zeta
    return 1.5 * t_opt + 12.0 / max(slow, 0.05)


@dataclass(frozen=True)
class SettlingGap:
    """Settling times of the saturated servo and the time-optimal one over a range of steps.

    Attributes
    ----------
    e0 : ndarray
        Steps.
    t_saturated, t_optimal : ndarray
        First entry into the band (Hopkins' T_s and Eq. 10's area from e0 to the band).
    difference : ndarray
        ``t_saturated - t_optimal``.
    percent : ndarray
        ``100 * difference / t_optimal``.
    switch_error : ndarray
        The error at which the optimal system reverses (where it leaves the saturated
        trajectory, which follows u = +level until e = level).
    """

    zeta: float
    level: float
    band: float
    e0: np.ndarray
    t_saturated: np.ndarray
    t_optimal: np.ndarray
    difference: np.ndarray
    percent: np.ndarray
    switch_error: np.ndarray


def settling_gap(
    zeta: float, e0s: Sequence[float] | np.ndarray, *, level: float = 0.5, band: float = 0.05
) -> SettlingGap:
    """Settling-time difference between Hopkins' saturated servo and the time-optimal one.

    Parameters
    ----------
    zeta : float
        Damping ratio of ``1 / (s (s + 2 zeta))`` (>= 0).
    e0s : array_like
        Steps (each > ``band``).
    level : float
        Saturation level = relay output of the optimal system (> 0).
    band : float
        Settling band (> 0).

    Returns
    -------
    SettlingGap

    References
    ----------
    Hopkins 1964, Section III (Eq. 10 and the remark after it: "if the initial error is
    large enough so that the system is velocity-limited, the difference between the settling
    times of the two systems is a constant").

    Examples
    --------
    >>> g = settling_gap(1.0, [3.0, 6.0])
    >>> bool(abs(g.difference[1] - g.difference[0]) < 1e-4)
    True
    """
    zeta = _finite("zeta", zeta)
    if zeta < 0:
        raise ValueError(f"zeta must be >= 0, got {zeta!r}")
    level = _positive("level", level)
    band = _positive("band", band)
    e0 = np.asarray(e0s, dtype=float).reshape(-1)
    if e0.size == 0 or np.any(~np.isfinite(e0)) or np.any(e0 <= band):
        raise ValueError(f"e0s must be a non-empty array of finite steps > band = {band}")
    plant = control.tf([1], [1, 2 * zeta, 0])
    ts, to, sw = (np.empty(e0.size) for _ in range(3))
    guess = None
    for k, x in enumerate(e0):
        res = time_optimal(plant, level, x, guess=guess)
        guess = res
        to[k] = _optimal_entry(res, band)
        sw[k] = float(res.e_at(float(res.switch_times[0])))
        horizon = _horizon(zeta, res.final_time)
        ts[k] = _loop_metrics(plant, Saturation(level), x, horizon, band).first_entry_time
    diff = ts - to
    return SettlingGap(zeta, level, band, e0, ts, to, diff, 100 * diff / to, sw)


@dataclass(frozen=True)
class GapMap:
    """Percentage gap to the time-optimal settling time over the (zeta, e0) plane.

    Arrays are indexed ``[i_zeta, j_e0]``. ``*_first`` use the first entry into the band
    (Hopkins' T_s, Eq. 10), ``*_settled`` the time after which the error stays in it. The
    compensated arrays are masked where no compensator design exists (``reason``).

    Attributes
    ----------
    t_optimal : ndarray
        Optimal system (no overshoot: both definitions agree).
    t_uncompensated_first, t_uncompensated_settled : ndarray
    t_compensated_first, t_compensated_settled : MaskedArray
    dropout : MaskedArray
        The dropout giving the overshoot limit (or ``min_dropout`` where even that
        overshoots less than the limit: saturated down to e ~ 0).
    gap_uncompensated, gap_compensated : ndarray / MaskedArray
        ``100 (T - T_opt) / T_opt`` with first-entry times; ``*_settled`` variants likewise.
    reason : ndarray of str
        Why there is no compensated design (empty where there is one).
    """

    zetas: np.ndarray
    e0s: np.ndarray
    level: float
    band: float
    overshoot_limit: float
    t_optimal: np.ndarray
    t_uncompensated_first: np.ndarray
    t_uncompensated_settled: np.ndarray
    t_compensated_first: np.ma.MaskedArray
    t_compensated_settled: np.ma.MaskedArray
    dropout: np.ma.MaskedArray
    reason: np.ndarray

    def _gap(self, t: np.ndarray) -> np.ndarray:
        return 100 * (t - self.t_optimal) / self.t_optimal

    @property
    def gap_uncompensated(self) -> np.ndarray:
        return self._gap(self.t_uncompensated_first)

    @property
    def gap_compensated(self) -> np.ma.MaskedArray:
        return self._gap(self.t_compensated_first)

    @property
    def gap_uncompensated_settled(self) -> np.ndarray:
        return self._gap(self.t_uncompensated_settled)

    @property
    def gap_compensated_settled(self) -> np.ma.MaskedArray:
        return self._gap(self.t_compensated_settled)


def optimality_gap_map(
    zetas: Sequence[float] | np.ndarray,
    e0s: Sequence[float] | np.ndarray,
    *,
    level: float = 0.5,
    band: float = 0.05,
    overshoot: float = 0.05,
    min_dropout: float = 1e-6,
) -> GapMap:
    """Settling times of the saturated, compensated and time-optimal servos over (zeta, e0).

    The compensated servo has, in every cell, the dropout giving exactly the overshoot limit
    for that step (:func:`nlservo.dropout_for_overshoot`, Hopkins' design rule 5); where even
    a dropout at ``min_dropout * level`` overshoots less, that dropout is used; where the
    uncompensated servo already overshoots more than the limit there is no design (masked).
    Steps not above the saturation level are masked too (the compensator never acts).

    Parameters
    ----------
    zetas : array_like
        Damping ratios (> 0).
    e0s : array_like
        Steps (> band).
    level, band, overshoot : float
        Saturation level, settling band and overshoot limit (all > 0).
    min_dropout : float
        Smallest dropout, as a fraction of ``level`` (in (0, 1)).

    Returns
    -------
    GapMap

    References
    ----------
    Hopkins 1964, Section III (Figs. 28-31) and Section II.C (conclusions 1, 4 and 5).

    Examples
    --------
    >>> gm = optimality_gap_map([1.0], [1.0])
    >>> bool(gm.gap_compensated[0, 0] < 0.1 < gm.gap_uncompensated[0, 0])
    True
    """
    z = np.asarray(zetas, dtype=float).reshape(-1)
    e = np.asarray(e0s, dtype=float).reshape(-1)
    level = _positive("level", level)
    band = _positive("band", band)
    overshoot = _positive("overshoot", overshoot)
    if not 0 < float(min_dropout) < 1:
        raise ValueError(f"min_dropout must lie in (0, 1), got {min_dropout!r}")
    if z.size == 0 or np.any(~np.isfinite(z)) or np.any(z <= 0):
        raise ValueError("zetas must be a non-empty array of finite values > 0")
    if e.size == 0 or np.any(~np.isfinite(e)) or np.any(e <= band):
        raise ValueError(f"e0s must be a non-empty array of finite steps > band = {band}")
    shape = (z.size, e.size)
    t_opt, tu_f, tu_s, tc_f, tc_s, drop = (np.zeros(shape) for _ in range(6))
    reason = np.full(shape, "", dtype=object)
    for i, zeta in enumerate(z):
        plant = control.tf([1], [1, 2 * zeta, 0])
        guess = None
        for j, x in enumerate(e):
            res = time_optimal(plant, level, x, guess=guess)
            guess = res
            t_opt[i, j] = _optimal_entry(res, band)
            horizon = _horizon(zeta, res.final_time)
            mu = _loop_metrics(plant, Saturation(level), x, horizon, band)
            tu_f[i, j], tu_s[i, j] = mu.first_entry_time, mu.settling_time
            if x <= level:
                reason[i, j] = "the step does not saturate the amplifier"
                continue
            if mu.overshoot >= overshoot:
                reason[i, j] = f"uncompensated overshoot {mu.overshoot:.3g} >= limit"
                continue
            try:
                d = dropout_for_overshoot(plant, level, x, overshoot, t_end=horizon, xtol=1e-10)
            except ValueError:
                d = min_dropout * level
            drop[i, j] = d
            mc = _loop_metrics(plant, HysteresisLimiter(level, d), x, horizon, band)
            tc_f[i, j], tc_s[i, j] = mc.first_entry_time, mc.settling_time
    mask = reason != ""
    return GapMap(
        zetas=z,
        e0s=e,
        level=level,
        band=band,
        overshoot_limit=overshoot,
        t_optimal=t_opt,
        t_uncompensated_first=tu_f,
        t_uncompensated_settled=tu_s,
        t_compensated_first=np.ma.MaskedArray(tc_f, mask),
        t_compensated_settled=np.ma.MaskedArray(tc_s, mask),
        dropout=np.ma.MaskedArray(drop, mask),
        reason=reason,
    )
