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
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__: list[str] = []

# --- one block per module; each block extends __all__ ------------------------------------
# type aliases
from ._types import Plant  # noqa: E402

__all__ += ["Plant"]
# elements
from ._elements import (  # noqa: E402
    Branch,
    Element,
    HysteresisLimiter,
    Linear,
    Relay,
    Saturation,
    Transition,
)

__all__ += ["Branch", "Element", "HysteresisLimiter", "Linear", "Relay", "Saturation", "Transition"]
# elements a user draws: any piecewise-linear characteristic, a hysteresis of two, backlash
from ._backlash import Backlash  # noqa: E402
from ._piecewise import Hysteresis, PiecewiseLinear, traced_describing_function  # noqa: E402

__all__ += ["Backlash", "Hysteresis", "PiecewiseLinear", "traced_describing_function"]
# simulate
from ._simulate import (  # noqa: E402
    ChatteringError,
    DivergenceError,
    Event,
    Response,
    Segment,
    SwitchLimitError,
    simulate,
)

__all__ += [
    "ChatteringError",
    "DivergenceError",
    "Event",
    "Response",
    "Segment",
    "SwitchLimitError",
    "simulate",
]
# metrics
from ._dropout_design import dropout_for_overshoot  # noqa: E402
from ._metrics import (  # noqa: E402
    ResponseBase,
    SteadyOscillation,
    StepMetrics,
    detect_oscillation,
    step_metrics,
)
from ._response import ResponseLike  # noqa: E402

__all__ += [
    "ResponseBase",
    "ResponseLike",
    "SteadyOscillation",
    "StepMetrics",
    "detect_oscillation",
    "dropout_for_overshoot",
    "step_metrics",
]
# optimal
from ._optimal import (  # noqa: E402
    SwitchingCurve,
    TimeOptimalResult,
    switching_curve,
    time_optimal,
    time_optimal_feedback,
)
from ._quasi_optimal import (  # noqa: E402
    ChainedResponse,
    DecelerationTrajectory,
    DropoutScan,
    EquivalentSecondOrder,
    OneReversal,
    approximate_deceleration,
    best_dropout,
    curve_distance,
    dropout_scan,
    equivalent_damping,
    one_reversal,
    phase_curve,
    velocity_limit,
)

__all__ += [
    "SwitchingCurve",
    "TimeOptimalResult",
    "switching_curve",
    "time_optimal",
    "time_optimal_feedback",
    "ChainedResponse",
    "DecelerationTrajectory",
    "DropoutScan",
    "EquivalentSecondOrder",
    "OneReversal",
    "approximate_deceleration",
    "best_dropout",
    "curve_distance",
    "dropout_scan",
    "equivalent_damping",
    "one_reversal",
    "phase_curve",
    "velocity_limit",
]
# phaseplane
from ._phaseplane import PhasePlane, phase_plane, reciprocal_velocity, traversal_time  # noqa: E402

__all__ += ["PhasePlane", "phase_plane", "reciprocal_velocity", "traversal_time"]
# Pell's construction (general second-order phase plane)
from ._pell import (  # noqa: E402
    PellTrajectory,
    mean_velocity_times,
    pell_center,
    pell_step,
    pell_trajectory,
)

__all__ += ["PellTrajectory", "mean_velocity_times", "pell_center", "pell_step", "pell_trajectory"]
# The reproductions and the circuit models are subpackages (their names are not flat here).
from . import hardware, hopkins, ito, report  # noqa: E402

__all__ += ["hardware", "hopkins", "ito", "report"]
# random_input
from ._keq import (  # noqa: E402
    EQ30,
    KeqTerms,
    branch_probability,
    held_fraction,
    keq,
    keq_terms,
)
from ._keq_monte_carlo import KeqEstimate, keq_monte_carlo  # noqa: E402
from ._output_density import HistogramCheck, OutputDensity, output_density  # noqa: E402
from ._random_loop import (  # noqa: E402
    RandomLoopResult,
    SampledLoop,
    loop_difference,
    simulate_random_loop,
    simulate_sampled_loop,
)
from ._random_process import GaussianSpectrum  # noqa: E402
from ._spectral import brown_nilsson_i3  # noqa: E402

__all__ += [
    "EQ30",
    "GaussianSpectrum",
    "HistogramCheck",
    "KeqEstimate",
    "KeqTerms",
    "OutputDensity",
    "RandomLoopResult",
    "SampledLoop",
    "branch_probability",
    "brown_nilsson_i3",
    "held_fraction",
    "keq",
    "keq_monte_carlo",
    "keq_terms",
    "loop_difference",
    "output_density",
    "simulate_random_loop",
    "simulate_sampled_loop",
]
# locus
from ._locus import (  # noqa: E402
    critical_function,
    dead_zone_relations,
    ito_plant,
    modified_frequency_response,
    output_fourier_coefficients,
    relay_first_order,
    relay_first_order_frequency,
    saturation_relations,
    two_switching_relations,
)
from ._locus_series import (  # noqa: E402
    COSINE_SUMS,
    SINE_SUMS,
    ito_cosine_sum,
    ito_series_sum,
    ito_sine_sum,
)
from ._oscillation import (  # noqa: E402
    ModeBoundaries,
    Oscillation,
    Waveform,
    cycle_multipliers,
    dead_zone_mode_boundaries,
    oscillation,
    oscillation_sweep,
    oscillations,
)

__all__ += [
    "critical_function",
    "dead_zone_relations",
    "ito_plant",
    "modified_frequency_response",
    "output_fourier_coefficients",
    "relay_first_order",
    "relay_first_order_frequency",
    "saturation_relations",
    "two_switching_relations",
    "COSINE_SUMS",
    "SINE_SUMS",
    "ito_cosine_sum",
    "ito_series_sum",
    "ito_sine_sum",
    "ModeBoundaries",
    "Oscillation",
    "Waveform",
    "cycle_multipliers",
    "dead_zone_mode_boundaries",
    "oscillation",
    "oscillation_sweep",
    "oscillations",
]
# data
from . import data  # noqa: E402

__all__ += ["data"]
