"""The compensator designed over (zeta, e0), and for a real servo through the normalised map.

:func:`design_map` designs the dropout point for every cell of a grid of damping ratios and
steps with Hopkins' trajectory-2 rule and reports the settling-time gain;
:func:`design_for_servo` maps a real servo onto the normalised design and back.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._elements import Element, HysteresisLimiter, Saturation
from .._metrics import StepMetrics
from .._simulate import simulate
from .._types import Plant
from .._validate import positive as _positive
from ._fig3 import phase_plane_construction
from ._servo import hopkins_plant

__all__ = ["DesignMap", "design_map", "ServoDesign", "design_for_servo"]


@dataclass(frozen=True)
class DesignMap:
    """Compensator design over a grid of damping ratios and steps.

    Arrays are indexed ``[i_zeta, j_e0]`` and masked where no design exists (``reason``
    says why: the step does not saturate the amplifier, the uncompensated system already
    overshoots more than the limit, or even holding saturation to ``e = 0`` overshoots less).

    Attributes
    ----------
    zetas, e0s : ndarray
    overshoot, level, band : float
    settling : str
        ``"first_entry"`` (Hopkins' T_s) or ``"settled"``.
    dropout : MaskedArray
        Dropout point giving exactly the overshoot limit for that step.
    ts_uncompensated, ts_compensated : MaskedArray
        Settling times with that dropout.
    gain : MaskedArray
        ``ts_uncompensated / ts_compensated`` (> 1: the compensator is faster).
    overshoot_at_design : MaskedArray
        Overshoot at each step with the dropout designed for the largest step of the row
        (how a single setting behaves for smaller steps).
    reason : ndarray of str
        Empty where a design exists.
    """

    zetas: np.ndarray
    e0s: np.ndarray
    overshoot: float
    level: float
    band: float
    settling: str
    dropout: np.ma.MaskedArray
    ts_uncompensated: np.ma.MaskedArray
    ts_compensated: np.ma.MaskedArray
    gain: np.ma.MaskedArray
    overshoot_at_design: np.ma.MaskedArray
    reason: np.ndarray

    @property
    def feasible(self) -> np.ndarray:
        """Boolean array: a design exists."""
        return self.reason == ""


def _ts(m: StepMetrics, settling: str) -> float:
    return m.first_entry_time if settling == "first_entry" else m.settling_time


def _step_metrics(plant: Plant, element: Element, e0: float, band: float) -> StepMetrics:
    """Hopkins' step metrics of the exact step response ``e0`` from rest."""
    return simulate(plant, element, r=e0).metrics(band)


def design_map(
    zetas: Sequence[float] | np.ndarray,
    e0s: Sequence[float] | np.ndarray,
    overshoot: float = 0.05,
    *,
    level: float = 0.5,
    band: float = 0.05,
    settling: str = "first_entry",
) -> DesignMap:
    """Design the compensator for each ``(zeta, e0)``: dropout, settling-time gain, overshoot.

    For every cell the dropout point that gives exactly ``overshoot`` is found by Hopkins'
    trajectory-2 rule in closed form (:func:`phase_plane_construction`; the same number as
    :func:`nlservo.dropout_for_overshoot` finds by root finding on simulated responses); the
    settling times of the uncompensated and compensated systems follow. The last map,
    ``overshoot_at_design``, applies the dropout designed for the largest step of each row to
    every step of the row.

    Parameters
    ----------
    zetas : array_like
        Damping ratios (each > 0).
    e0s : array_like
        Steps (each > 0); sorted ascending in the result.
    overshoot : float
        Overshoot limit, absolute units (> 0).
    level : float
        Saturation level (> 0).
    band : float
        Settling band, absolute (> 0); Hopkins 0.05.
    settling : {"first_entry", "settled"}
        Settling-time definition.

    Returns
    -------
    DesignMap

    References
    ----------
    Hopkins 1964, Section II.A.2 (design rule) and II.C (conclusions 1, 4 and 5).

    Examples
    --------
    >>> dm = design_map([0.5, 0.8], [0.4, 1.0])
    >>> dm.reason[0].tolist()[1][:40]
    'the uncompensated system already oversho'
    >>> round(float(dm.dropout[1, 1]), 4), bool(dm.gain[1, 1] > 1)
    (0.1494, True)
    """
    z = np.asarray(zetas, dtype=float).reshape(-1)
    e = np.sort(np.asarray(e0s, dtype=float).reshape(-1))
    if z.size == 0 or e.size == 0:
        raise ValueError("zetas and e0s must be non-empty")
    if np.any(~np.isfinite(z)) or np.any(z <= 0):
        raise ValueError("zetas must all be finite and > 0")
    if np.any(~np.isfinite(e)) or np.any(e <= 0):
        raise ValueError("e0s must all be finite and > 0")
    overshoot = _positive("overshoot", overshoot)
    level = _positive("level", level)
    band = _positive("band", band)
    if settling not in ("first_entry", "settled"):
        raise ValueError(f"settling must be 'first_entry' or 'settled', got {settling!r}")
    shape = (z.size, e.size)
    drop = np.zeros(shape)
    ts_u = np.zeros(shape)
    ts_c = np.zeros(shape)
    os_design = np.zeros(shape)
    reason = np.full(shape, "", dtype=object)
    for i, zeta in enumerate(z):
        plant = hopkins_plant(zeta)
        os_c = np.zeros(e.size)  # overshoot of each cell's compensated response
        for j, e0 in enumerate(e):
            if e0 <= level:
                reason[i, j] = f"e0 = {e0:g} <= level {level:g}: the amplifier never saturates"
                continue
            try:
                # Hopkins' rule, trajectory 2 against trajectory 1 (closed form); the tests
                # check it against the engine's dropout_for_overshoot
                d = phase_plane_construction(zeta, level, e0, overshoot).dropout
            except ValueError as exc:
                unc = _step_metrics(plant, Saturation(level), e0, band)
                if unc.overshoot >= overshoot:
                    reason[i, j] = (
                        f"the uncompensated system already overshoots {unc.overshoot:.3g} "
                        f">= {overshoot:g}"
                    )
                else:
                    full = _step_metrics(plant, HysteresisLimiter(level, 1e-9 * level), e0, band)
                    if full.overshoot < overshoot:
                        reason[i, j] = (
                            f"holding saturation down to e = 0 overshoots only "
                            f"{full.overshoot:.3g} < {overshoot:g}: every dropout meets the limit"
                        )
                    else:  # pragma: no cover - the construction failed for another reason
                        reason[i, j] = str(exc)
                continue
            drop[i, j] = d
            mu = _step_metrics(plant, Saturation(level), e0, band)
            mc = _step_metrics(plant, HysteresisLimiter(level, d), e0, band)
            ts_u[i, j] = _ts(mu, settling)
            ts_c[i, j] = _ts(mc, settling)
            os_c[j] = mc.overshoot
        # one setting for the whole row: the dropout designed for the largest feasible step
        ok = np.flatnonzero(reason[i] == "")
        if ok.size:
            d_row = drop[i, ok[-1]]
            for j, e0 in enumerate(e):
                if reason[i, j] == "":
                    if drop[i, j] == d_row:  # the same response as the design's own (mc)
                        os_design[i, j] = os_c[j]
                        continue
                    m = _step_metrics(plant, HysteresisLimiter(level, d_row), e0, band)
                    os_design[i, j] = m.overshoot
    mask = reason != ""
    gain = np.divide(ts_u, ts_c, out=np.ones(shape), where=~mask)
    return DesignMap(
        zetas=z,
        e0s=e,
        overshoot=overshoot,
        level=level,
        band=band,
        settling=settling,
        dropout=np.ma.MaskedArray(drop, mask=mask),
        ts_uncompensated=np.ma.MaskedArray(ts_u, mask=mask),
        ts_compensated=np.ma.MaskedArray(ts_c, mask=mask),
        gain=np.ma.MaskedArray(gain, mask=mask),
        overshoot_at_design=np.ma.MaskedArray(os_design, mask=mask),
        reason=reason.astype(str),
    )


@dataclass(frozen=True)
class ServoDesign:
    """A compensator designed for a real servo via Hopkins' normalised design.

    Attributes
    ----------
    omega0, zeta, saturation, step, overshoot, band : float
        The servo and the specification, in its own units (rad/s, error units).
    scale : float
        Normalised error per real error unit, ``level / saturation``.
    e0_normalised, overshoot_normalised, band_normalised : float
        The specification on the normalised map (amplifier saturating at ``level``,
        ``omega0 = 1``).
    dropout_normalised, dropout : float
        The dropout point, normalised and in real error units.
    ts_uncompensated, ts_compensated : float
        Settling times in seconds.
    gain : float
        ``ts_uncompensated / ts_compensated``.
    """

    omega0: float
    zeta: float
    saturation: float
    step: float
    overshoot: float
    band: float
    scale: float
    e0_normalised: float
    overshoot_normalised: float
    band_normalised: float
    dropout_normalised: float
    dropout: float
    ts_uncompensated: float
    ts_compensated: float
    gain: float


def design_for_servo(
    omega0: float,
    zeta: float,
    saturation: float,
    step: float,
    overshoot: float,
    band: float | None = None,
    *,
    level: float = 0.5,
    settling: str = "first_entry",
) -> ServoDesign:
    """Map a real servo onto Hopkins' normalised design and back.

    The servo is ``e'' + 2 zeta omega0 e' = -omega0^2 u`` with an amplifier of unit slope
    saturating when ``|e|`` reaches ``saturation`` (the error at which the motor input
    saturates, in the servo's error units). With ``tau = omega0 t`` and
    ``x = e level / saturation`` it becomes Hopkins' normalised servo
    ``x'' + 2 zeta x' = -sat_level(x)`` (Eqs. 5, 6), so the step, the overshoot limit and the
    settling band are scaled by ``level / saturation``, the dropout point back by
    ``saturation / level``, and the times divided by ``omega0``. (For an amplifier of gain
    ``k`` saturating at output ``V``, ``saturation = V / k`` and ``omega0^2`` includes ``k``.)

    Parameters
    ----------
    omega0 : float
        Undamped natural frequency of the linear loop, rad/s (> 0).
    zeta : float
        Damping ratio (> 0).
    saturation : float
        Error at which the amplifier saturates, error units (> 0).
    step : float
        Largest step to design for, error units (> saturation).
    overshoot : float
        Overshoot limit, error units (> 0).
    band : float, optional
        Settling band, error units (> 0); default the overshoot limit (Hopkins: both 0.05
        on the normalised scale).
    level : float
        Saturation level of the normalised map (> 0); Hopkins 0.5.
    settling : {"first_entry", "settled"}
        Settling-time definition.

    Returns
    -------
    ServoDesign

    References
    ----------
    Hopkins 1964, Eqs. 1, 2, 5 and 6 (the normalisation omega0 = 1) and Section II.A.2.

    Examples
    --------
    A 10 rad/s servo whose amplifier saturates at 2 degrees of error, a 4-degree step and
    an overshoot limit of 0.2 degrees is Hopkins' design (0.5 / 2 = 0.25 per degree):

    >>> d = design_for_servo(10.0, 0.8, 2.0, 4.0, 0.2)
    >>> d.e0_normalised, d.overshoot_normalised
    (1.0, 0.05)
    >>> round(d.dropout, 3), round(d.ts_compensated, 3)      # degrees, seconds
    (0.598, 0.375)
    """
    omega0 = _positive("omega0", omega0)
    zeta = _positive("zeta", zeta)
    saturation = _positive("saturation", saturation)
    step = _positive("step", step)
    overshoot = _positive("overshoot", overshoot)
    band = overshoot if band is None else _positive("band", band)
    level = _positive("level", level)
    if settling not in ("first_entry", "settled"):
        raise ValueError(f"settling must be 'first_entry' or 'settled', got {settling!r}")
    if step <= saturation:
        raise ValueError(
            f"step must exceed the saturation error {saturation} (else the amplifier never "
            f"saturates), got {step!r}"
        )
    scale = level / saturation
    e0n, osn, bandn = step * scale, overshoot * scale, band * scale
    dn = phase_plane_construction(zeta, level, e0n, osn).dropout
    plant = hopkins_plant(zeta)
    mu = _step_metrics(plant, Saturation(level), e0n, bandn)
    mc = _step_metrics(plant, HysteresisLimiter(level, dn), e0n, bandn)
    tu, tc = _ts(mu, settling), _ts(mc, settling)
    return ServoDesign(
        omega0=omega0,
        zeta=zeta,
        saturation=saturation,
        step=step,
        overshoot=overshoot,
        band=band,
        scale=scale,
        e0_normalised=e0n,
        overshoot_normalised=osn,
        band_normalised=bandn,
        dropout_normalised=dn,
        dropout=dn / scale,
        ts_uncompensated=tu / omega0,
        ts_compensated=tc / omega0,
        gain=tu / tc,
    )
