"""Figures of merit of a response: Hopkins' step metrics and relay oscillations.

They read a response only through the response protocol (:class:`ResponseLike`: values,
level crossings and turning points), so every response class of the library shares them, by
deriving from :class:`ResponseBase`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ._response import ResponseLike

__all__ = [
    "StepMetrics",
    "SteadyOscillation",
    "ResponseBase",
    "step_metrics",
    "detect_oscillation",
]


@dataclass(frozen=True)
class StepMetrics:
    """Step-response figures of merit with Hopkins' definitions (1964, before Table 10).

    Attributes
    ----------
    delay_time : float
        Time for the output to make 50 % of its total change.
    rise_time : float
        Time from 10 % to 90 % of the total change (first crossings).
    settling_time : float
        Time after which ``|e - e_final| <= band`` for good (absolute units; a peak on the
        band edge, beyond it only by rounding, 1e-12 of the step, stays within).
    first_entry_time : float
        First time ``|e - e_final| <= band`` (Hopkins' "shortest time required for the system
        error to be reduced to a magnitude of 0.05 units" read literally).
    overshoot : float
        Magnitude of the first overshoot past the final value (0 if the error never changes
        sign), in the units of ``e``.
    overshoot_percent : float
        ``100 * overshoot / |total change|``.
    peak_time : float or None
        Time of the first overshoot (None without overshoot).
    band : float
        The settling band used.
    """

    delay_time: float
    rise_time: float
    settling_time: float
    first_entry_time: float
    overshoot: float
    overshoot_percent: float
    peak_time: float | None
    band: float


def _first(times: np.ndarray, after: float = -math.inf) -> float | None:
    later = times[times > after]
    return float(later[0]) if later.size else None


_GRAZE_WINDOW = 1e-7  # relative: turning points this close to a graze's crossings are its own


def _without_grazes(
    response: ResponseLike,
    boundary: np.ndarray,
    exits: set[float],
    e_final: float,
    band: float,
    tol: float,
) -> np.ndarray:
    """The band crossings without the last excursions that leave the band only by rounding.

    A design that puts the peak exactly on the band edge (the dropout for an overshoot equal
    to the band) has ``|e - e_final| = band`` there, which is within the band; computed, the
    peak lies a rounding error to either side. An exit and re-entry around a peak beyond the
    band by at most ``tol`` is that touch, not a departure; so is a last crossing that leaves
    the band (``exits`` holds the crossings that leave it) with no re-entry after it, though
    the response ends within the band: a peak on the edge to the last digit, where the level
    is met (a crossing) but not crossed back.
    """
    out = boundary.tolist()
    if out and out[-1] in exits:
        turns = response.extrema(after=out[-2] if len(out) >= 2 else 0.0, before=response.t_end)
        if turns.size:
            peak = max(abs(float(response.e_at(float(t))) - e_final) for t in turns)
            if peak - band <= tol:
                del out[-1]
    while len(out) >= 2:
        # a peak on the edge to rounding is flat there over ~sqrt(eps) of the time scale: the
        # two crossings of a graze are anywhere in that stretch, its turning point with them
        a, b = out[-2], out[-1]
        w = _GRAZE_WINDOW * max(1.0, abs(b))
        turns = response.extrema(after=max(a - w, 0.0), before=min(b + w, response.t_end))
        if not turns.size:
            break
        peak = max(abs(float(response.e_at(float(t))) - e_final) for t in turns)
        if peak - band > tol:
            break
        del out[-2:]
    return np.array(out)


def step_metrics(response: ResponseLike, band: float = 0.05) -> StepMetrics:
    """Delay, rise and settling times and the first overshoot of a step response.

    All crossing instants are found by root finding on the exact segments, so the figures do
    not depend on the output grid.

    Parameters
    ----------
    response : ResponseLike
        A step response that settles (its last branch has a stable equilibrium): any
        response of the library (:class:`nlservo.Response`, :class:`nlservo.ChainedResponse`,
        ...).
    band : float
        Settling band in absolute units (> 0); Hopkins uses 0.05.

    Returns
    -------
    StepMetrics

    Raises
    ------
    ValueError
        If ``band`` is not positive, the step is zero, or the response has not settled into
        the band by ``t_end``.

    References
    ----------
    Hopkins 1964, Section II.B.2 (definitions before Table 10).

    Examples
    --------
    The linear servo with zeta = 0.8 (Hopkins Table 10, first row):

    >>> import control
    >>> from nlservo import Linear, simulate
    >>> m = simulate(control.tf([1], [1, 1.6, 0]), Linear(), r=1.0, t_end=20).metrics()
    >>> round(m.overshoot_percent, 3)           # exp(-pi zeta / sqrt(1 - zeta^2))
    1.516
    """
    band = float(band)
    if not math.isfinite(band) or band <= 0:
        raise ValueError(f"band must be a finite number > 0, got {band!r}")
    e0 = float(response.e_at(0.0))
    e_final = response.final_error()
    change = e0 - e_final
    if change == 0.0:
        raise ValueError("the step is zero (e(0) equals the final error): set r != 0")
    sgn = 1.0 if change > 0 else -1.0
    # a response that finds its first crossing alone (nlservo.Response) skips the later ones
    first_crossing = getattr(response, "first_crossing", None)
    if first_crossing is None:

        def first_crossing(level: float, direction: int) -> float | None:
            return _first(response.crossings(level, direction=direction))

    def first_at(frac: float) -> float:
        level = e_final + frac * change
        hit = first_crossing(level, -int(sgn))
        if hit is None:
            raise ValueError(
                f"the response does not reach {100 * (1 - frac):.0f} % of its change by "
                f"t_end = {response.t_end}; increase t_end"
            )
        return hit

    delay = first_at(0.5)
    rise = first_at(0.1) - first_at(0.9)

    # Settling: the band around the final value, entered for good.
    # leaving the band: below its lower edge, above its upper one; entering: the reverse
    exits = [
        response.crossings(e_final - band, direction=-1),
        response.crossings(e_final + band, direction=1),
    ]
    entries = [
        response.crossings(e_final - band, direction=1),
        response.crossings(e_final + band, direction=-1),
    ]
    boundary = np.sort(np.concatenate([*exits, *entries]))
    e_end = float(response.e_at(response.t_end))
    if abs(e_end - e_final) > band:
        raise ValueError(
            f"the response has not settled within the band {band} by t_end = "
            f"{response.t_end} (|e - e_final| = {abs(e_end - e_final):.3g}); increase t_end"
        )
    inside_at_start = abs(change) <= band
    boundary = _without_grazes(
        response,
        boundary,
        set(np.concatenate(exits).tolist()),
        e_final,
        band,
        1e-12 * max(1.0, abs(change)),
    )
    settling = float(boundary[-1]) if boundary.size else 0.0
    if inside_at_start:
        first_entry = 0.0
    else:
        first_entry = float(boundary[0])

    # First overshoot: the extremum after the first crossing of the final value.
    zero_cross = first_crossing(e_final, -int(sgn))
    overshoot, peak_time = 0.0, None
    if zero_cross is not None:
        turns = response.extrema(after=zero_cross)
        if turns.size:
            peak_time = float(turns[0])
            overshoot = max(0.0, -sgn * (float(response.e_at(peak_time)) - e_final))
        else:  # still moving away at t_end
            overshoot = max(0.0, -sgn * (e_end - e_final))
            peak_time = response.t_end
        if overshoot == 0.0:  # a crossing of e_final at rounding level is no overshoot
            peak_time = None
    return StepMetrics(
        delay_time=delay,
        rise_time=rise,
        settling_time=settling,
        first_entry_time=first_entry,
        overshoot=overshoot,
        overshoot_percent=100.0 * overshoot / abs(change),
        peak_time=peak_time,
        band=band,
    )


@dataclass(frozen=True)
class SteadyOscillation:
    """A steady oscillation found in a simulated response.

    Attributes
    ----------
    period, frequency : float
        Period and angular frequency ``2 pi / period`` (rad per time unit).
    amplitude : float
        ``max |e|`` over one period: the peak at the element input (the convention of
        :class:`nlservo.Oscillation`).
    swing : float
        Half the peak-to-peak swing of ``e`` (equal to ``amplitude`` for a symmetric cycle).
    dc_input : float
        Mean of ``e`` over one period.
    switching_times : ndarray
        Switching instants within one period, from the period's start.
    angles : ndarray
        The same as angles ``frequency * t`` (rad).
    kinds : tuple of str
        ``source->target`` of each switching.
    mode : str
        ``"normal"`` (the element visits both output signs) or ``"limping"`` (only one sign
        and zero, as in Ito 3.4).
    t_start : float
        Start of the period used.
    """

    period: float
    frequency: float
    amplitude: float
    swing: float
    dc_input: float
    switching_times: np.ndarray
    angles: np.ndarray
    kinds: tuple[str, ...]
    mode: str
    t_start: float


class _SwitchingResponse(ResponseLike, Protocol):
    """A response with switchings (:class:`nlservo.Response`)."""

    events: tuple
    segments: tuple

    def u_at(self, t): ...


def detect_oscillation(
    response: _SwitchingResponse, *, rtol: float = 1e-7, min_periods: int = 3
) -> SteadyOscillation:
    """Detect the steady periodic switching at the end of a simulated response.

    A period is accepted when the last ``min_periods`` intervals between equal switchings
    agree to ``rtol`` and so do the states at those switchings.

    Parameters
    ----------
    response : Response
        A simulated response of a switching loop, long enough to reach its steady cycle.
    rtol : float
        Relative agreement required of the last periods and states (> 0).
    min_periods : int
        How many equal periods must close the response (>= 2).

    Returns
    -------
    SteadyOscillation
        Period, frequency, amplitude (peak ``|e|``), swing, mean of ``e`` and the switching
        instants of one period.

    Raises
    ------
    ValueError
        If there is no steady periodic switching (the loop settled, is still in its
        transient, or is not periodic): never a number for an oscillation that is not there.

    References
    ----------
    Ito 1965, Section 3.6 (the measured oscillation frequency).

    Examples
    --------
    On-off with hysteresis around K/(1+sT) at r = 0 (Ito 3.2): delta/hK = tanh(pi/(2 lambda)).

    >>> import control, math
    >>> from nlservo import Relay, simulate
    >>> resp = simulate(control.tf([1], [1, 1]), Relay(1.0, hysteresis=0.5), r=0.0, t_end=40)
    >>> osc = resp.oscillation()
    >>> round(osc.frequency, 9) == round(math.pi / (2 * math.atanh(0.5)), 9)
    True
    """
    if rtol <= 0 or min_periods < 2:
        raise ValueError("rtol must be > 0 and min_periods >= 2")
    events = response.events
    if len(events) < 2 * min_periods:
        raise ValueError(
            f"no steady oscillation: only {len(events)} switchings by t_end = {response.t_end}"
        )
    # The same switching, cycle after cycle: branches named by family, since a held output's
    # branch (backlash) carries its value in its name, which converges only with the cycle.
    family = getattr(response.element, "branch_family", lambda b: b)

    def key_of(ev):
        return (family(ev.source), family(ev.target))

    key = key_of(events[-1])
    same = [ev for ev in events if key_of(ev) == key]
    if len(same) < min_periods + 1:
        raise ValueError("no steady oscillation: too few repetitions of the last switching")
    times = np.array([ev.time for ev in same[-(min_periods + 1) :]])
    periods = np.diff(times)
    p = float(periods[-1])
    xs = np.array([ev.x for ev in same[-(min_periods + 1) :]])
    xscale = max(1.0, float(np.max(np.abs(xs))))
    if (
        np.max(np.abs(periods - p)) > rtol * p
        or np.max(np.abs(np.diff(xs, axis=0))) > rtol * xscale
    ):
        raise ValueError(
            "no steady oscillation: the switching intervals or states have not converged "
            f"(periods {periods.tolist()}); the loop may still be in its transient: "
            "increase t_end"
        )
    if response.t_end - times[-1] > 2 * p:
        raise ValueError("no steady oscillation: the switching stopped before t_end")
    t0, t1 = float(times[-2]), float(times[-1])
    window = [ev for ev in events if t0 <= ev.time < t1]
    sw = np.array([ev.time - t0 for ev in window])
    tt = np.linspace(t0, t1, 4001)
    e = np.asarray(response.e_at(tt))
    u = np.asarray(response.u_at(tt))
    # Include the exact values at the switching instants and at the turning points of e.
    turns = response.extrema(after=t0, before=t1)
    e_ext = np.concatenate([e, np.atleast_1d(response.e_at(turns)) if turns.size else []])
    has_pos, has_neg = bool(np.any(u > 0)), bool(np.any(u < 0))
    mode = "normal" if (has_pos and has_neg) else "limping"
    w = 2 * math.pi / p
    return SteadyOscillation(
        period=p,
        frequency=w,
        amplitude=float(np.max(np.abs(e_ext))),
        swing=0.5 * float(np.max(e_ext) - np.min(e_ext)),
        dc_input=float(np.trapezoid(e, tt) / p),
        switching_times=sw,
        angles=w * sw,
        kinds=tuple(f"{ev.source}->{ev.target}" for ev in window),
        mode=mode,
        t_start=t0,
    )


class ResponseBase:
    """Base of the response classes: the figures of merit through the response protocol.

    A subclass provides ``t_end``, ``e_at``, ``edot_at``, ``final_error``, ``crossings`` and
    ``crossings_of_rate`` (or overrides :meth:`extrema`); it then has :meth:`metrics` and
    :meth:`extrema` and satisfies :class:`ResponseLike`.
    """

    def extrema(self, after: float = 0.0, before: float | None = None) -> np.ndarray:
        """Increasing times in ``(after, before]`` where ``e`` turns (``de/dt`` changes sign)."""
        return self.crossings_of_rate(0.0, after=after, before=before)  # type: ignore[attr-defined]

    def metrics(self, band: float = 0.05) -> StepMetrics:
        """Hopkins' step-response figures of merit; see :func:`nlservo.step_metrics`.

        ``band`` is the settling band in absolute units of ``e`` (> 0). Returns a
        :class:`nlservo.StepMetrics`; raises ``ValueError`` for a response without a step
        or one that does not settle.
        """
        return step_metrics(self, band=band)  # type: ignore[arg-type]
