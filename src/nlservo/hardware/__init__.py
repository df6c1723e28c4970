"""Behavioural models of the analog-computer circuits (Ito 1965 Part I; Hopkins 1964 Figs. 5-8).

What belongs here: a model of a circuit on the patch panel -- operational amplifiers, diodes,
limiters, comparators, noise generators, magnitude scaling, and the non-piecewise-linear loop
simulator that runs them -- usable on any loop. The theses' studies built on them (the
sensitivity of Hopkins' and Ito's results to these imperfections) are reproductions and live
in :mod:`nlservo.hopkins` and :mod:`nlservo.ito`.

* ``_amp``: :class:`OpAmp` (K2-W, K2-XA, USA-3), :class:`Summer`, :class:`Integrator` (the
  leaky integrator), :func:`computer_plant`, :func:`rescale_time`;
* ``_diode``: :class:`Diode`, :class:`DiodeLimiter` (Fig. 7), :class:`DeadZoneLimiter`
  (Fig. 8), :class:`FeedbackLimiter` (Hopkins Fig. 5, Ito Fig. 14);
* ``_relay``: :class:`RegenerativeComparator` (Figs. 10-11), :class:`OnOffDeadZone`
  (Fig. 15), :class:`DeadZoneBacklash` (Fig. 16), :class:`DiodeBacklash` (Fig. 17),
  :func:`ideal_backlash`, :class:`VariableGainAmplifier` (Fig. 20);
* ``_noise``: :class:`NoiseGenerator`, :class:`NarrowBandpass`, :func:`line_spectrum`
  (Ito 2.5);
* ``_scaling``: :func:`scale_patch`, :class:`ScaledPatch`;
* ``_loop``: :func:`simulate_circuit` and its elements (the non-piecewise-linear route);
* ``_imperfections``: :func:`lumped_lag`, :func:`max_shifts`.
"""

from __future__ import annotations

from ._amp import Integrator, OpAmp, Summer, computer_plant, rescale_time
from ._diode import DeadZoneLimiter, Diode, DiodeLimiter, FeedbackLimiter
from ._imperfections import lumped_lag, max_shifts
from ._loop import (
    CircuitOscillation,
    CircuitResponse,
    ComparatorElement,
    LatchedCurve,
    StaticCurve,
    simulate_circuit,
)
from ._noise import NarrowBandpass, NoiseGenerator, line_spectrum
from ._relay import (
    DeadZoneBacklash,
    DiodeBacklash,
    OnOffDeadZone,
    RegenerativeComparator,
    VariableGainAmplifier,
    ideal_backlash,
)
from ._scaling import ScaledPatch, scale_patch

__all__ = [
    "OpAmp",
    "Summer",
    "Integrator",
    "computer_plant",
    "rescale_time",
    "Diode",
    "DiodeLimiter",
    "DeadZoneLimiter",
    "FeedbackLimiter",
    "RegenerativeComparator",
    "OnOffDeadZone",
    "DeadZoneBacklash",
    "DiodeBacklash",
    "ideal_backlash",
    "VariableGainAmplifier",
    "NoiseGenerator",
    "NarrowBandpass",
    "line_spectrum",
    "ScaledPatch",
    "scale_patch",
    "StaticCurve",
    "LatchedCurve",
    "ComparatorElement",
    "CircuitResponse",
    "CircuitOscillation",
    "simulate_circuit",
    "lumped_lag",
    "max_shifts",
]
