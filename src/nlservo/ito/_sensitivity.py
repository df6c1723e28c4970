"""Ito's four relay oscillations (3.2-3.5) and their sensitivity to the computer's imperfections.

:func:`ito_cases` gives the four loops Ito set up on the analog computer (plant, element, the
printed frequency); :func:`ito_sensitivity` applies each imperfection alone, at a realistic
size, and reports the shift of the oscillation (the study's method is described in
:mod:`nlservo.hopkins`' ``hopkins_sensitivity``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from .._elements import Relay, Saturation
from .._simulate import simulate
from .._validate import positive
from ..hardware._amp import OpAmp, computer_plant
from ..hardware._diode import DiodeLimiter
from ..hardware._imperfections import _k2w, lumped_lag
from ..hardware._loop import ComparatorElement, StaticCurve, simulate_circuit
from ..hardware._relay import OnOffDeadZone, RegenerativeComparator

__all__ = ["ITO_IMPERFECTIONS", "ITO_LOOP_NOISE_GAINS", "ItoCase", "ito_cases", "ito_sensitivity"]

ITO_IMPERFECTIONS = (
    "finite gain",
    "integrator leak",
    "bandwidth",
    "soft corners",
    "hysteresis drift",
    "zener mismatch",
    "amplifier offset",
)
#: Noise gains of the amplifiers in Ito's loop (Fig. 51: amps 1, 2, 3, 8, 4, 5, 6).
ITO_LOOP_NOISE_GAINS = (3.0, 2.0, 3.0, 2.0, 3.0, 2.0, 2.0)


@dataclass(frozen=True)
class ItoCase:
    """One of Ito's four relay oscillations, normalised (T = 1, h = 1).

    Attributes
    ----------
    name : str
        Section of the thesis.
    plant : control.TransferFunction
        ``K/(1+s)`` or ``K(1-s)/(1+s)^2``.
    kind : {"hysteresis", "deadzone", "saturation"}
        The element.
    delta : float
        Hysteresis half-width or dead-zone half-width (``delta/hK``), or the clipping level.
    x0 : tuple of float or None
        Initial excitation (Ito 3.4: a dead-zone loop needs one).
    """

    name: str
    plant: control.TransferFunction
    kind: str
    delta: float
    x0: tuple[float, ...] | None = None

    def element(self, delta: float | None = None):
        """The ideal element, optionally with another ``delta``."""

        d = self.delta if delta is None else delta
        if self.kind == "hysteresis":
            return Relay(1.0, hysteresis=d)
        if self.kind == "deadzone":
            return Relay(1.0, deadzone=d)
        return Saturation(d)


def _loop_half_width(resp, comp: RegenerativeComparator, volts_per_unit: float) -> float:
    """Half-width of the loop the relay draws in closed loop: ``e`` at the output's zero
    crossings (the vertical edges of Ito's oscilloscope picture), in problem units."""
    n = resp.A.shape[0]
    t0 = 0.5 * resp.t_end
    grid, states, _ = resp._grid_e(t0, resp.t_end)  # the samples oscillation() has read
    y = states[n]
    idx = np.nonzero(np.sign(y[:-1]) != np.sign(y[1:]))[0]
    es = []
    for k in idx[-4:]:
        # linear interpolation between grid points is ample for the width (1e-6 relative)
        w = y[k] / (y[k] - y[k + 1])
        tk = grid[k] + w * (grid[k + 1] - grid[k])
        es.append(abs(float(resp.e_at(tk))))
    return float(np.mean(es)) if es else float("nan")


def ito_cases() -> tuple[ItoCase, ...]:
    """Representative points of Ito's four cases (3.2-3.5), normalised.

    The thesis' own operating points are only on its lost graphs; these are mid-range values
    of its axes: ``delta/hK = 0.3`` (3.2), ``0.1`` (3.3 and 3.4), and ``K = 4`` (twice the
    critical gain 2) with clipping at 1 for the saturation (3.5).
    """
    lag = control.tf([1.0], [1.0, 1.0])
    nmp = control.tf([-1.0, 1.0], [1.0, 2.0, 1.0])
    return (
        ItoCase("3.2 hysteresis, K/(1+sT)", lag, "hysteresis", 0.3),
        ItoCase("3.3 hysteresis, K(1-sT)/(1+sT)^2", nmp, "hysteresis", 0.1),
        ItoCase("3.4 dead zone, K(1-sT)/(1+sT)^2", nmp, "deadzone", 0.1, (0.0, 0.5)),
        ItoCase("3.5 saturation, K(1-sT)/(1+sT)^2", 4.0 * nmp, "saturation", 1.0, (0.0, 0.5)),
    )


def ito_sensitivity(
    *,
    amp: OpAmp | None = None,
    time_scale: float = 1e-3,
    volts_per_unit: float = 10.0,
    hours: float = 24.0,
    t_end: float = 60.0,
    zener_mismatch: float = 0.05,
) -> list[dict]:
    """Oscillation frequency ``lambda = omega T`` of Ito's four cases with each imperfection.

    Parameters
    ----------
    amp : OpAmp, optional
        Amplifier (default K2-W of Table 1, minimum gain).
    time_scale : float
        Computer seconds per problem unit, i.e. the computer's ``T`` (default 1 ms,
        assumption: oscillations of a few tens of c/s, the range of Ito's Lissajous
        measurements and his 200 c/s element tests).
    volts_per_unit : float
        Machine volts per unit (default 10 V: the relay output h = 10 V, the scale of Ito's
        Fig. 13).
    hours : float
        Hours since balancing (offset drift).
    t_end : float
        Simulation length in units of T (> 0).
    zener_mismatch : float
        Relative level error of the second on-off element of the dead-zone case (Fig. 15),
        ``|zener_mismatch| < 1`` (default 5 %, the zener tolerance; assumption).

    Returns
    -------
    list of dict
        Rows ``{case, imperfection, frequency, amplitude, delta_effective}``. The soft corners
        are the diode limiter (3.5), the Schmitt trigger of Fig. 11 (3.2, 3.3) and the two
        on-off elements of Fig. 15 (3.4, :class:`~nlservo.hardware.OnOffDeadZone`); the hysteresis drift is the
        Fig. 10 circuit (3.2, 3.3); the zener mismatch applies to 3.4 only.

    Raises
    ------
    ValueError
        If ``time_scale``, ``volts_per_unit`` or ``t_end`` is not positive.

    References
    ----------
    Ito 1965, Sections 2.1, 2.3, 3.2-3.6, Fig. 51.
    """

    time_scale = positive("time_scale", time_scale)
    volts_per_unit = positive("volts_per_unit", volts_per_unit)
    t_end = positive("t_end", t_end)
    if not (abs(float(zener_mismatch)) < 1.0):
        raise ValueError(f"zener_mismatch must lie in (-1, 1), got {zener_mismatch!r}")
    amp = _k2w() if amp is None else amp
    # Fig. 51: amps 1 (summer), 2 (inverter), 3 (summer), 8, 4, 5 (lags), 6 (gain K)
    noise = ITO_LOOP_NOISE_GAINS
    gain_factor = float(np.prod([amp.dc_gain / (amp.dc_gain + n) for n in noise]))
    offset = amp.offset_after(hours) / volts_per_unit
    rows = []
    for case in ito_cases():
        el = case.element()
        G = case.plant

        def run(plant, element, r=0.0, case=case):
            x0 = None
            if case.x0 is not None:  # the excitation only starts the oscillation
                n = control.ss(plant).nstates
                x0 = list(case.x0[:n]) + [0.0] * max(0, n - len(case.x0))
            resp = simulate(plant, element, r=r, t_end=t_end, x0=x0)
            return resp.oscillation()

        ideal = run(G, el)
        rows.append(
            dict(
                case=case.name,
                imperfection="ideal",
                frequency=ideal.frequency,
                amplitude=ideal.amplitude,
                delta_effective=case.delta,
            )
        )

        def add(imp, osc, delta=case.delta, case=case):
            rows.append(
                dict(
                    case=case.name,
                    imperfection=imp,
                    frequency=float(osc.frequency),
                    amplitude=float(osc.amplitude),
                    delta_effective=float(delta),
                )
            )

        add("finite gain", run(G * gain_factor, el))
        add("integrator leak", run(computer_plant(G, amp, bandwidth=False), el))
        G_bw = lumped_lag(G, amp, noise, time_scale)
        if case.kind == "saturation":
            # The engine's event search loses this stiff saturating loop (the lag is ~150 times
            # faster than T); the smooth route integrates the same ideal saturation instead.
            sat = StaticCurve(lambda x, d=case.delta: np.clip(x, -d, d), x_range=20.0, n=40001)
            x0 = None if case.x0 is None else list(case.x0) + [0.0]
            add("bandwidth", simulate_circuit(G_bw, sat, r=0.0, t_end=t_end, x0=x0).oscillation())
        else:
            add("bandwidth", run(G_bw, el))
        add("amplifier offset", run(G, el, r=offset))
        if case.kind == "saturation":
            curve = StaticCurve(
                DiodeLimiter(case.delta * volts_per_unit),
                x_range=6.0,
                scale_in=volts_per_unit,
                scale_out=volts_per_unit,
            )
            resp = simulate_circuit(G, curve, r=0.0, t_end=t_end, x0=case.x0)
            add("soft corners", resp.oscillation())
        if case.kind == "deadzone":
            # Fig. 15: two pure on-off elements of Fig. 14 (zener-clamped K2 amplifiers, no
            # positive feedback, hence no hysteresis): the zener knees and the amplifiers'
            # finite gain are the soft corners; a 5 % zener mismatch leaves an output offset
            # inside the dead zone.
            d = case.delta
            g = np.geomspace(1e-9, 0.05, 300)
            knots = np.concatenate([c + sg * g for c in (-d, d) for sg in (-1.0, 1.0)] + [[-d, d]])
            for label, mis in (("soft corners", 0.0), ("zener mismatch", zener_mismatch)):
                curve = StaticCurve(
                    OnOffDeadZone(volts_per_unit, d * volts_per_unit, amp, mismatch=mis),
                    x_range=6.0,
                    scale_in=volts_per_unit,
                    scale_out=volts_per_unit,
                    knots=knots,
                    monotone=True,
                )
                resp = simulate_circuit(G, curve, r=0.0, t_end=t_end, x0=case.x0)
                add(label, resp.oscillation())
        if case.kind == "hysteresis":
            comps = (
                (
                    "soft corners",
                    RegenerativeComparator.schmitt(volts_per_unit, case.delta * volts_per_unit),
                ),
                (
                    "hysteresis drift",
                    RegenerativeComparator.positive_feedback(
                        volts_per_unit, case.delta * volts_per_unit, amp
                    ),
                ),
            )
            t_cmp = 14.0 * 2.0 * math.pi / ideal.frequency  # 14 periods: 7 kept
            for label, comp in comps:
                resp = simulate_circuit(
                    G,
                    ComparatorElement(comp, volts_per_unit, time_scale),
                    r=0.0,
                    t_end=t_cmp,
                    x0=case.x0,
                    method="Radau",
                    rtol=1e-7,
                    atol=1e-9,
                )
                osc = resp.oscillation(rtol=1e-5)
                d_eff = _loop_half_width(resp, comp, volts_per_unit)
                add(label, osc, delta=d_eff)
                # the theory evaluated at the width measured on the oscilloscope (Ito 3.6.2)
                rows[-1]["frequency_at_measured_delta"] = float(
                    run(G, case.element(d_eff)).frequency
                )
    return rows
