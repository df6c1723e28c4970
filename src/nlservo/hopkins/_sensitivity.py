"""Sensitivity of Hopkins' results to the analog computer's imperfections.

Each imperfection is applied alone, at a realistic size, to the loops the theses recorded:

* Hopkins' step responses (Tables 10-12: zeta 0.8, 1.0, 0.5; e0 1.0, 0.8, 0.6; linear,
  uncompensated and compensated), metrics by the engine's :func:`nlservo.step_metrics`, and
  ``e(T)/e0`` at the printed ``T`` of Tables 1-9;
* Ito's four relay oscillations (3.2-3.5), frequency by the engine's oscillation detector.

How each imperfection enters (the brief of the chapter):

* finite gain of the summers/inverters: a static loop-gain factor ``prod A0 / (A0 + N)``;
* integrator leak (finite d.c. gain): :func:`~nlservo.hardware.computer_plant` with ``bandwidth=False``;
* amplifier bandwidth: the amplifiers' closed-loop poles lumped into one lag of time constant
  ``sum N_k / omega_t`` (problem time: divided by the time scale);
* soft corners: Hopkins' biased-diode feedback limiter (:class:`~nlservo.hardware.FeedbackLimiter`, his
  Fig. 5); Ito's diode limiter (:class:`~nlservo.hardware.DiodeLimiter`), the Schmitt trigger's dynamics
  (Fig. 11, the circuit Ito built on the panel) and the two zener on-off elements of
  Fig. 15 (:class:`~nlservo.hardware.OnOffDeadZone`) in place of the ideal element, by
  :func:`~nlservo.hardware.simulate_circuit` (the non-piecewise-linear route);
* hysteresis drift: for Hopkins, the late dropout of a positive-feedback switching element
  (:meth:`~nlservo.hardware.RegenerativeComparator.switching_delay` at his computer's error rate), and
  separately the dropout moved by Ito's 10 % (a borrowed size, labelled so); for Ito's
  relays, the positive-feedback circuit of Fig. 10 itself in the loop (its width grows with
  the input slope);
* zener mismatch (Ito 3.4): the two on-off elements' levels 5 % apart;
* amplifier offset: the input-referred drift after a day, as a shifted reference.
"""

from __future__ import annotations

import control
import numpy as np

from .._elements import HysteresisLimiter, Linear, Saturation
from .._validate import positive
from ..data import load_table, quoted
from ..hardware._amp import OpAmp, computer_plant
from ..hardware._diode import FeedbackLimiter
from ..hardware._imperfections import _k2w, _metric_dict, _step
from ..hardware._loop import LatchedCurve, StaticCurve, simulate_circuit
from ..hardware._relay import RegenerativeComparator

__all__ = ["HOPKINS_IMPERFECTIONS", "hopkins_sensitivity"]

HOPKINS_IMPERFECTIONS = (
    "finite gain",
    "integrator leak",
    "soft corners",
    "hysteresis drift",
    "dropout +10 % (borrowed)",
    "amplifier offset",
)


def _hopkins_tables() -> dict[tuple[float, float], dict[str, np.ndarray]]:
    """Printed ``T`` of Tables 1-9 per ``(zeta, e0)`` and system."""

    out: dict[tuple[float, float], dict[str, np.ndarray]] = {}
    for n in range(1, 10):
        t = load_table("hopkins1964", n)
        p = t.meta["parameters"]
        names = np.array(t.printed("system"))
        Ts = np.asarray(t.column("T"), dtype=float)
        out[(float(p["zeta"]), float(p["e0"]))] = {s: Ts[names == s] for s in dict.fromkeys(names)}
    return out


def hopkins_sensitivity(
    *,
    amp: OpAmp | None = None,
    volts_per_unit: float = 50.0,
    hours: float = 24.0,
    t_end: float = 40.0,
    time_scale: float = 1.0,
) -> list[dict]:
    """Hopkins' 27 step responses, ideal and with each imperfection alone.

    The imperfections (:data:`HOPKINS_IMPERFECTIONS`):

    * ``"finite gain"``: the error summer's static gain ``A0 / (A0 + 2)``;
    * ``"integrator leak"``: :func:`~nlservo.hardware.computer_plant` without bandwidth;
    * ``"soft corners"``: the biased-diode feedback limiter of Hopkins' Fig. 5
      (:class:`~nlservo.hardware.FeedbackLimiter`, silicon diodes, ideal amplifier so that only the corner acts),
      alone (uncompensated) or driven by the compensator (:class:`~nlservo.hardware.LatchedCurve`);
    * ``"hysteresis drift"``: the compensator's switching element modelled as Ito's
      positive-feedback circuit (:class:`~nlservo.hardware.RegenerativeComparator`, Fig. 10, on the same
      amplifier; Hopkins' own Fig. 5 is lost), thresholds at the dropout and the saturation
      level. Its finite switching speed makes it drop out late, by
      :meth:`~nlservo.hardware.RegenerativeComparator.switching_delay` at the error rate of the ideal response
      at dropout: the dropout point moves by ``|e'| delay / time_scale`` (field
      ``dropout_shift``);
    * ``"dropout +10 % (borrowed)"``: the dropout point moved by Ito's measured 10 % drift of
      *his* circuit at 200 c/s, a borrowed size, not a model of Hopkins' slow computer;
    * ``"amplifier offset"``: a day's drift referred to the input, as a shifted step.

    Parameters
    ----------
    amp : OpAmp, optional
        Amplifier (default: the K2-W of Table 1 at its minimum gain, the worst case).
    volts_per_unit : float
        Machine volts per error unit (> 0): 50 V puts e0 = 1 at 50 V and the saturation
        level 0.5 at 25 V (assumption; Hopkins gives no scaling).
    hours : float
        Time since balancing for the offset drift (Table 1's rate).
    t_end : float
        Simulation length (problem time units, > 0).
    time_scale : float
        Computer seconds per problem time unit (> 0). Default 1: the analog recordings'
        timing marks at 0.5-second intervals (captions of Figs. 18-26) are read as 0.5
        normalised units, i.e. the computer ran in normalised time (assumption).

    Returns
    -------
    list of dict
        One row per (zeta, e0, system, imperfection) with the five metrics and ``e_table``,
        the array ``e(T)/e0`` at the printed ``T`` of that system's column in Tables 1-9; the
        imperfection ``"ideal"`` is the reference. Rows where an imperfection does not apply
        (soft corners of the linear system, the compensator's rows without compensator) are
        omitted.

    Raises
    ------
    ValueError
        If ``volts_per_unit``, ``t_end`` or ``time_scale`` is not positive.

    References
    ----------
    Hopkins 1964, Tables 1-12, Figs. 5-7; Ito 1965, Table 1 and Section 2.3.2.
    """

    volts_per_unit = positive("volts_per_unit", volts_per_unit)
    t_end = positive("t_end", t_end)
    time_scale = positive("time_scale", time_scale)
    amp = _k2w() if amp is None else amp
    level = quoted("h64.saturation_level")
    drops = {
        0.8: quoted("h64.dropout_zeta08"),
        1.0: quoted("h64.dropout_zeta10"),
        0.5: quoted("h64.dropout_zeta05"),
    }
    drift = quoted("i65.hysteresis_drift")
    offset = amp.offset_after(hours) / volts_per_unit
    gain_factor = amp.dc_gain / (amp.dc_gain + 2.0)  # the error summer (inverter, N = 2)
    soft_curve = StaticCurve(
        FeedbackLimiter(level * volts_per_unit, slope=1.0),
        x_range=3.0,
        scale_in=volts_per_unit,
        scale_out=volts_per_unit,
    )
    tables = _hopkins_tables()
    rows = []
    for zeta, dropout in drops.items():
        G = control.tf([1.0], [1.0, 2.0 * zeta, 0.0])
        G_leak = computer_plant(G, amp, bandwidth=False)
        comp = RegenerativeComparator.positive_feedback(
            volts_per_unit, 0.5 * (level - dropout) * volts_per_unit, amp
        )
        for e0 in (1.0, 0.8, 0.6):
            systems = {
                "linear": Linear(),
                "uncompensated": Saturation(level),
                "compensated": HysteresisLimiter(level, dropout),
            }
            for name, el in systems.items():
                base = dict(zeta=zeta, e0=e0, system=name)
                T = tables.get((zeta, e0), {}).get(name, np.zeros(0))
                runs = {
                    "ideal": _step(G, el, e0, t_end),
                    "finite gain": _step(G * gain_factor, el, e0, t_end),
                    "integrator leak": _step(G_leak, el, e0, t_end),
                    "amplifier offset": _step(G, el, e0 + offset, t_end),
                }
                extra: dict[str, dict] = {}
                if name == "uncompensated":
                    runs["soft corners"] = simulate_circuit(G, soft_curve, r=e0, t_end=t_end)
                if name == "compensated":
                    runs["soft corners"] = simulate_circuit(
                        G, LatchedCurve(soft_curve, level, dropout), r=e0, t_end=t_end
                    )
                    ideal = runs["ideal"]
                    t_drop = ideal.crossings(dropout, direction=-1)
                    edot = abs(float(ideal.edot_at(float(t_drop[0]))))
                    delay = comp.switching_delay(edot * volts_per_unit / time_scale)
                    shift = edot * delay / time_scale
                    runs["hysteresis drift"] = _step(
                        G, HysteresisLimiter(level, dropout - shift), e0, t_end
                    )
                    extra["hysteresis drift"] = {"dropout_shift": shift}
                    runs["dropout +10 % (borrowed)"] = _step(
                        G, HysteresisLimiter(level, dropout * (1.0 + drift)), e0, t_end
                    )
                for imp, resp in runs.items():
                    e_tab = np.array([float(resp.e_at(float(tk))) for tk in T]) / e0
                    rows.append(
                        {
                            **base,
                            "imperfection": imp,
                            **_metric_dict(resp.metrics()),
                            "e_table": e_tab,
                            **extra.get(imp, {}),
                        }
                    )
    return rows
