"""The step-response side of Hopkins' closing remark (V.C): settling with and without the compensator.

Hopkins (1964, Section V.C) closes the random-input study by recalling that the compensator
was designed for step responses. :func:`settling_comparison` designs the dropout point along a
range of damping ratios (his trajectory-2 rule, :func:`phase_plane_construction`) and compares
the settling times of the compensated and uncompensated servo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._elements import Element, HysteresisLimiter, Saturation
from .._simulate import simulate
from ._fig3 import phase_plane_construction
from ._servo import hopkins_plant, linear_overshoot

__all__ = ["SettlingComparison", "settling_comparison"]

#: Relative widening of the settling band, so that a peak designed to touch the band (the
#: overshoot criterion puts it exactly on the edge) counts as inside: the band is closed.
_CLOSED_BAND = 1e-9

_CRITERIA = ("overshoot limit", "linear overshoot", "limit not reached", "no design")


@dataclass(frozen=True)
class SettlingComparison:
    """Settling times of Hopkins' servo with and without the compensator, over damping ratios.

    Arrays are indexed like ``zetas``. ``reading`` is ``"first_entry"`` (Hopkins' definition
    read literally: the first time ``|e| <= band``) or ``"settled"`` (the time after which
    ``|e| <= band`` for good); ``design`` is ``"designed"`` (the dropout of Hopkins' overshoot
    criterion at each ``zeta``) or ``"fixed"`` (one dropout for every ``zeta``, e.g. the
    ``S1`` of Section V).

    Attributes
    ----------
    zetas : ndarray
    e0, level, overshoot, band : float
        Step, saturation level, overshoot limit and settling band (absolute units).
    criterion : tuple of str
        Per ``zeta``: ``"overshoot limit"`` (dropout for exactly ``overshoot``, Hopkins'
        Fig. 3 rule); ``"linear overshoot"`` (the uncompensated servo already overshoots more
        than the limit: dropout for the linear servo's overshoot, the rule behind Hopkins'
        0.215 at ``zeta = 0.5``); ``"limit not reached"`` (even holding saturation to
        ``e = 0`` overshoots less than the limit: dropout at ``0+``); ``"no design"`` (no rule
        applies; the compensated servo is taken as the uncompensated one).
    dropout : ndarray
        The designed dropout (nan for ``"no design"``).
    fixed_dropout : float or None
    overshoot_uncompensated, overshoot_designed, overshoot_fixed : ndarray
    first_entry_uncompensated, first_entry_designed, first_entry_fixed : ndarray
    settled_uncompensated, settled_designed, settled_fixed : ndarray
        The ``*_fixed`` arrays are nan without ``fixed_dropout``. A response that has not
        settled within four times ``t_end`` (at light damping the compensated loop can keep
        oscillating) has both times ``inf`` and overshoot nan.
    """

    zetas: np.ndarray
    e0: float
    level: float
    overshoot: float
    band: float
    criterion: tuple[str, ...]
    dropout: np.ndarray
    fixed_dropout: float | None
    overshoot_uncompensated: np.ndarray
    overshoot_designed: np.ndarray
    overshoot_fixed: np.ndarray
    first_entry_uncompensated: np.ndarray
    first_entry_designed: np.ndarray
    first_entry_fixed: np.ndarray
    settled_uncompensated: np.ndarray
    settled_designed: np.ndarray
    settled_fixed: np.ndarray

    def _pick(self, reading: str, design: str) -> tuple[np.ndarray, np.ndarray]:
        if reading not in ("first_entry", "settled"):
            raise ValueError(f"reading must be 'first_entry' or 'settled', got {reading!r}")
        if design not in ("designed", "fixed"):
            raise ValueError(f"design must be 'designed' or 'fixed', got {design!r}")
        if design == "fixed" and self.fixed_dropout is None:
            raise ValueError("design='fixed' needs settling_comparison(..., fixed_dropout=...)")
        return getattr(self, f"{reading}_uncompensated"), getattr(self, f"{reading}_{design}")

    def saving(self, reading: str = "settled", design: str = "designed") -> np.ndarray:
        """``T_s(uncompensated) - T_s(compensated)``: > 0 where the compensator is faster."""
        unc, comp = self._pick(reading, design)
        return unc - comp

    def shortens(
        self, reading: str = "settled", design: str = "designed", *, tol: float = 1e-6
    ) -> np.ndarray:
        """Where the compensator shortens the settling time by more than ``tol`` time units."""
        return self.saving(reading, design) > tol

    def ranges(
        self, reading: str = "settled", design: str = "designed", *, tol: float = 1e-6
    ) -> list[tuple[float, float]]:
        """The runs of consecutive grid ``zetas`` where :meth:`shortens` holds, as (first, last)."""
        ok = self.shortens(reading, design, tol=tol)
        runs: list[tuple[float, float]] = []
        start = None
        for i, flag in enumerate(ok):
            if flag and start is None:
                start = i
            if not flag and start is not None:
                runs.append((float(self.zetas[start]), float(self.zetas[i - 1])))
                start = None
        if start is not None:
            runs.append((float(self.zetas[start]), float(self.zetas[-1])))
        return runs


def _metrics_or_inf(plant, element: Element, e0: float, band: float, t_end: float):
    """Step metrics, lengthening the run up to 4x; None if the response never settles."""
    for k in range(3):
        try:
            return simulate(plant, element, r=e0, t_end=t_end * 2**k).metrics(band)
        except ValueError:
            continue
    return None


def _fill(out: dict[str, np.ndarray], key: str, i: int, m: object) -> None:
    """Store overshoot, first entry and settled time (nan, inf, inf if it never settles)."""
    if m is None:
        out["o" + key][i], out["f" + key][i], out["s" + key][i] = math.nan, math.inf, math.inf
    else:
        out["o" + key][i] = m.overshoot
        out["f" + key][i], out["s" + key][i] = m.first_entry_time, m.settling_time


def _design_dropout(zeta: float, level: float, e0: float, overshoot: float, os_unc: float):
    """Hopkins' dropout rule at one zeta: (criterion, dropout)."""
    try:
        return "overshoot limit", phase_plane_construction(zeta, level, e0, overshoot).dropout
    except ValueError:
        pass
    if os_unc >= overshoot:
        try:
            target = linear_overshoot(zeta, e0)
            return "linear overshoot", phase_plane_construction(zeta, level, e0, target).dropout
        except ValueError:
            return "no design", math.nan
    return "limit not reached", 1e-9 * level


def settling_comparison(
    zetas: np.ndarray | list[float],
    *,
    e0: float = 1.0,
    level: float = 0.5,
    overshoot: float = 0.05,
    band: float = 0.05,
    fixed_dropout: float | None = None,
    t_end: float = 60.0,
) -> SettlingComparison:
    """Does the compensator shorten the step response's settling time? Over a grid of zeta.

    For each damping ratio the servo ``1/(s(s + 2 zeta))`` behind the saturating amplifier
    is stepped by ``e0`` from rest, uncompensated and with the hysteresis compensator whose
    dropout follows Hopkins' design rules (see :class:`SettlingComparison`, ``criterion``):
    the overshoot limit of his Fig. 3 where it can be met, else the linear overshoot (his
    rule at ``zeta = 0.5``), else (the limit is never reached) holding saturation to
    ``e = 0``. The dropouts come from the closed-form phase-plane construction
    (:func:`nlservo.hopkins.phase_plane_construction`; the same as
    :func:`nlservo.dropout_for_overshoot` finds by root finding), the responses from the
    exact engine, the settling times from :func:`nlservo.step_metrics` with both readings of
    Hopkins' definition. The band is taken as closed (a peak touching it counts as inside).

    Parameters
    ----------
    zetas : array_like
        Damping ratios (each finite and > 0).
    e0 : float
        Step (> level, so that the amplifier saturates).
    level : float
        Saturation level (> 0).
    overshoot : float
        Overshoot limit, absolute units (> 0).
    band : float
        Settling band, absolute units (> 0).
    fixed_dropout : float, optional
        Also run the compensator with this one dropout at every zeta, in (0, level).
    t_end : float
        Length of each simulation (> 0); long enough for the slowest response to settle.

    Returns
    -------
    SettlingComparison

    References
    ----------
    Hopkins 1964, Sections II.A.2 (design rule), II.B.2 (settling time), II.C (conclusions),
    V.C (the closing remark on the range of zeta).

    Examples
    --------
    >>> sc = settling_comparison([0.4, 1.0], fixed_dropout=0.12)
    >>> sc.criterion
    ('linear overshoot', 'overshoot limit')
    >>> sc.shortens("settled").tolist(), sc.shortens("first_entry").tolist()
    ([False, True], [True, True])
    """
    z = np.asarray(zetas, dtype=float).reshape(-1)
    if z.size == 0 or np.any(~np.isfinite(z)) or np.any(z <= 0):
        raise ValueError("zetas must be a non-empty array of finite numbers > 0")
    level = float(level)
    if not math.isfinite(level) or level <= 0:
        raise ValueError(f"level must be a finite number > 0, got {level!r}")
    e0 = float(e0)
    if not math.isfinite(e0) or e0 <= level:
        raise ValueError(
            f"e0 must be finite and > level = {level:g} (a saturating step), got {e0!r}"
        )
    for name, v in (("overshoot", overshoot), ("band", band), ("t_end", t_end)):
        if not math.isfinite(float(v)) or float(v) <= 0:
            raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
    if fixed_dropout is not None and not (0.0 < float(fixed_dropout) < level):
        raise ValueError(f"fixed_dropout must lie in (0, level = {level:g}), got {fixed_dropout!r}")
    b = float(band) * (1.0 + _CLOSED_BAND)
    n = z.size
    out = {
        k: np.full(n, math.nan) for k in ("d", "ou", "od", "of", "fu", "fd", "ff", "su", "sd", "sf")
    }
    crit: list[str] = []
    for i, zeta in enumerate(z):
        plant = hopkins_plant(float(zeta))
        mu = _metrics_or_inf(plant, Saturation(level), e0, b, t_end)
        if mu is None:  # pragma: no cover - the saturating servo always settles
            raise ValueError(f"the uncompensated servo does not settle by t_end at zeta = {zeta}")
        c, d = _design_dropout(float(zeta), level, e0, float(overshoot), mu.overshoot)
        crit.append(c)
        md = (
            mu
            if c == "no design"
            else _metrics_or_inf(plant, HysteresisLimiter(level, d), e0, b, t_end)
        )
        out["d"][i] = d
        for key, m in (("u", mu), ("d", md)):
            _fill(out, key, i, m)
        if fixed_dropout is not None:
            mf = _metrics_or_inf(
                plant, HysteresisLimiter(level, float(fixed_dropout)), e0, b, t_end
            )
            _fill(out, "f", i, mf)
    return SettlingComparison(
        zetas=z,
        e0=e0,
        level=level,
        overshoot=float(overshoot),
        band=float(band),
        criterion=tuple(crit),
        dropout=out["d"],
        fixed_dropout=None if fixed_dropout is None else float(fixed_dropout),
        overshoot_uncompensated=out["ou"],
        overshoot_designed=out["od"],
        overshoot_fixed=out["of"],
        first_entry_uncompensated=out["fu"],
        first_entry_designed=out["fd"],
        first_entry_fixed=out["ff"],
        settled_uncompensated=out["su"],
        settled_designed=out["sd"],
        settled_fixed=out["sf"],
    )
