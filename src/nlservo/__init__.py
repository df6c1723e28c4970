"""nlservo: exact computations for saturating and relay feedback loops.

The library behind the executable book that re-derives

* M. H. Hopkins Jr., *Compensation of a control system with saturation by means of a
  hysteresis element*, Ph.D. dissertation, Iowa State University, 1964, and
* A. Ito, *Some aspects on non-linear control systems*, M.Eng. thesis, McMaster University,
  1965.

The general engine -- anything that works for any plant or element -- lives in small private
modules (``_elements``, ``_simulate``, ...) re-exported here; ``__all__`` lists its public
names. The reproductions are subpackages, :mod:`nlservo.hopkins` and :mod:`nlservo.ito` (what
takes Hopkins' zeta, a thesis table or a thesis case), beside :mod:`nlservo.hardware` (the
analog-computer circuit models) and :mod:`nlservo.report` (tables, verdicts, claims). Thesis
code imports the engine; the engine never imports a subpackage.

Importing :mod:`nlservo` is cheap: a name is imported from its module on first use (PEP 562),
so ``from nlservo import data`` or ``import nlservo.report`` does not load python-control,
scipy.signal and matplotlib, which the engine needs. ``__all__`` lists every public name;
:data:`_EXPORTS` says where each lives.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

#: Every public name and the module it is imported from (relative to this package); a
#: subpackage maps to its own name. Grouped by module, in the order of the API reference.
_EXPORTS: dict[str, str] = {
    # type aliases
    "Plant": "._types",
    # elements
    "Branch": "._elements",
    "Element": "._elements",
    "HysteresisLimiter": "._elements",
    "Linear": "._elements",
    "Relay": "._elements",
    "Saturation": "._elements",
    "Transition": "._elements",
    # elements a user draws: any piecewise-linear characteristic, a hysteresis of two, backlash
    "Backlash": "._backlash",
    "Hysteresis": "._piecewise",
    "PiecewiseLinear": "._piecewise",
    "traced_describing_function": "._piecewise",
    # simulate
    "ChatteringError": "._simulate",
    "DivergenceError": "._simulate",
    "Event": "._simulate",
    "Response": "._simulate",
    "Segment": "._simulate",
    "SwitchLimitError": "._simulate",
    "simulate": "._simulate",
    # metrics
    "ResponseBase": "._metrics",
    "ResponseLike": "._response",
    "SteadyOscillation": "._metrics",
    "StepMetrics": "._metrics",
    "detect_oscillation": "._metrics",
    "dropout_for_overshoot": "._dropout_design",
    "step_metrics": "._metrics",
    # optimal
    "SwitchingCurve": "._optimal",
    "TimeOptimalResult": "._optimal",
    "switching_curve": "._optimal",
    "time_optimal": "._optimal",
    "time_optimal_feedback": "._optimal",
    "ChainedResponse": "._quasi_optimal",
    "DecelerationTrajectory": "._quasi_optimal",
    "DropoutScan": "._quasi_optimal",
    "EquivalentSecondOrder": "._quasi_optimal",
    "OneReversal": "._quasi_optimal",
    "approximate_deceleration": "._quasi_optimal",
    "best_dropout": "._quasi_optimal",
    "curve_distance": "._quasi_optimal",
    "dropout_scan": "._quasi_optimal",
    "equivalent_damping": "._quasi_optimal",
    "one_reversal": "._quasi_optimal",
    "phase_curve": "._quasi_optimal",
    "velocity_limit": "._quasi_optimal",
    # phaseplane
    "PhasePlane": "._phaseplane",
    "phase_plane": "._phaseplane",
    "reciprocal_velocity": "._phaseplane",
    "traversal_time": "._phaseplane",
    # Pell's construction (general second-order phase plane)
    "PellTrajectory": "._pell",
    "mean_velocity_times": "._pell",
    "pell_center": "._pell",
    "pell_step": "._pell",
    "pell_trajectory": "._pell",
    # The reproductions and the circuit models are subpackages (their names are not flat here).
    "hardware": "hardware",  # a subpackage
    "hopkins": "hopkins",  # a subpackage
    "ito": "ito",  # a subpackage
    "report": "report",  # a subpackage
    # random_input
    "EQ30": "._keq",
    "GaussianSpectrum": "._random_process",
    "HistogramCheck": "._output_density",
    "KeqEstimate": "._keq_monte_carlo",
    "KeqTerms": "._keq",
    "OutputDensity": "._output_density",
    "RandomLoopResult": "._random_loop",
    "SampledLoop": "._random_loop",
    "branch_probability": "._keq",
    "brown_nilsson_i3": "._spectral",
    "held_fraction": "._keq",
    "keq": "._keq",
    "keq_monte_carlo": "._keq_monte_carlo",
    "keq_terms": "._keq",
    "loop_difference": "._random_loop",
    "output_density": "._output_density",
    "simulate_random_loop": "._random_loop",
    "simulate_sampled_loop": "._random_loop",
    # locus
    "critical_function": "._locus",
    "dead_zone_relations": "._locus",
    "ito_plant": "._locus",
    "modified_frequency_response": "._locus",
    "output_fourier_coefficients": "._locus",
    "relay_first_order": "._locus",
    "relay_first_order_frequency": "._locus",
    "saturation_relations": "._locus",
    "two_switching_relations": "._locus",
    "COSINE_SUMS": "._locus_series",
    "SINE_SUMS": "._locus_series",
    "ito_cosine_sum": "._locus_series",
    "ito_series_sum": "._locus_series",
    "ito_sine_sum": "._locus_series",
    "ModeBoundaries": "._oscillation",
    "Oscillation": "._oscillation",
    "Waveform": "._oscillation",
    "cycle_multipliers": "._oscillation",
    "dead_zone_mode_boundaries": "._oscillation",
    "oscillation": "._oscillation",
    "oscillation_sweep": "._oscillation",
    "oscillations": "._oscillation",
    # data
    "data": "data",  # a subpackage
}

__all__: list[str] = list(_EXPORTS)


def __getattr__(name: str) -> Any:
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    if module == name:  # a subpackage
        value = importlib.import_module(f".{name}", __name__)
    else:
        value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value  # later lookups are plain attribute reads
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
