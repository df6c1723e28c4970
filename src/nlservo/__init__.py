"""nlservo: exact computations for saturating and relay feedback loops.

The library behind the executable book that re-derives

* M. H. Hopkins Jr., *Compensation of a control system with saturation by means of a
  hysteresis element*, Ph.D. dissertation, Iowa State University, 1964, and
* A. Ito, *Some aspects on non-linear control systems*, M.Eng. thesis, McMaster University,
  1965.

Each idea lives in a small private module (``_elements``, ``_simulate``, ...) and is
re-exported here; ``__all__`` lists the public names.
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
    "GapMap",
    "OneReversal",
    "SettlingGap",
    "approximate_deceleration",
    "best_dropout",
    "curve_distance",
    "dropout_scan",
    "equivalent_damping",
    "one_reversal",
    "optimality_gap_map",
    "phase_curve",
    "settling_gap",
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
# Thesis and hardware subpackages. Their names are also re-exported flat below, for the
# chapters that still import them from nlservo; they will be dropped from the flat namespace.
from . import hardware, hopkins, ito, report  # noqa: E402
from .hopkins import (  # noqa: E402
    CellComparison,
    DesignMap,
    Fig3Construction,
    MetricCell,
    MetricsComparison,
    PellConvergence,
    PhasePoint,
    ScalingConstruction,
    ServoAcceleration,
    ServoDesign,
    TableComparison,
    TimeLag,
    compare_metrics_table,
    compare_with_table,
    design_for_servo,
    design_map,
    fit_dropout,
    fit_time_lag,
    fit_time_scale,
    graphical_b_to_overshoot,
    graphical_bounds,
    graphical_error,
    hopkins_elements,
    hopkins_plant,
    hopkins_responses,
    linear_overshoot,
    pell_convergence,
    pell_response,
    pell_rule_rms,
    percent_consistency,
    phase_plane_construction,
    printed_crossing_time,
    reading_tolerance,
    scaling_construction,
    servo_acceleration,
)

__all__ += ["hardware", "hopkins", "ito", "report"]
# flat thesis names, kept while the chapters import them from nlservo
__all__ += [
    "CellComparison",
    "DesignMap",
    "Fig3Construction",
    "MetricCell",
    "MetricsComparison",
    "PhasePoint",
    "ScalingConstruction",
    "TableComparison",
    "compare_metrics_table",
    "compare_with_table",
    "design_map",
    "fit_dropout",
    "fit_time_scale",
    "graphical_bounds",
    "graphical_error",
    "hopkins_elements",
    "hopkins_plant",
    "hopkins_responses",
    "linear_overshoot",
    "percent_consistency",
    "phase_plane_construction",
    "printed_crossing_time",
    "scaling_construction",
    "ServoDesign",
    "TimeLag",
    "design_for_servo",
    "fit_time_lag",
    "graphical_b_to_overshoot",
    "pell_rule_rms",
    "reading_tolerance",
    "PellConvergence",
    "ServoAcceleration",
    "pell_convergence",
    "pell_response",
    "servo_acceleration",
]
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
from .hopkins import (  # noqa: E402
    CellCheck,
    GapMap,
    KeqTableCheck,
    OperatingPoint,
    SettlingComparison,
    SettlingGap,
    check_keq_tables,
    error_spectrum,
    least_error_operating_point,
    operating_point,
    optimality_gap_map,
    rms_error,
    settling_comparison,
    settling_gap,
    zeta_least_error,
)

__all__ += [
    "EQ30",
    "CellCheck",
    "GaussianSpectrum",
    "HistogramCheck",
    "KeqEstimate",
    "KeqTableCheck",
    "KeqTerms",
    "OperatingPoint",
    "OutputDensity",
    "RandomLoopResult",
    "SampledLoop",
    "SettlingComparison",
    "branch_probability",
    "brown_nilsson_i3",
    "check_keq_tables",
    "error_spectrum",
    "held_fraction",
    "keq",
    "keq_monte_carlo",
    "keq_terms",
    "least_error_operating_point",
    "loop_difference",
    "operating_point",
    "output_density",
    "rms_error",
    "settling_comparison",
    "simulate_random_loop",
    "simulate_sampled_loop",
    "zeta_least_error",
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
# hardware
from .hardware import (  # noqa: E402
    CircuitOscillation,
    CircuitResponse,
    ComparatorElement,
    DeadZoneBacklash,
    DeadZoneLimiter,
    Diode,
    DiodeBacklash,
    DiodeLimiter,
    FeedbackLimiter,
    Integrator,
    LatchedCurve,
    NarrowBandpass,
    NoiseGenerator,
    OnOffDeadZone,
    OpAmp,
    RegenerativeComparator,
    ScaledPatch,
    StaticCurve,
    Summer,
    VariableGainAmplifier,
    computer_plant,
    ideal_backlash,
    line_spectrum,
    lumped_lag,
    max_shifts,
    rescale_time,
    scale_patch,
    simulate_circuit,
)
from .hopkins import HOPKINS_IMPERFECTIONS, hopkins_sensitivity  # noqa: E402
from .ito import (  # noqa: E402
    ITO_IMPERFECTIONS,
    ITO_LOOP_NOISE_GAINS,
    ItoCase,
    ito_cases,
    ito_sensitivity,
)

__all__ += [
    "CircuitOscillation",
    "CircuitResponse",
    "ComparatorElement",
    "DeadZoneBacklash",
    "DeadZoneLimiter",
    "Diode",
    "DiodeBacklash",
    "DiodeLimiter",
    "FeedbackLimiter",
    "HOPKINS_IMPERFECTIONS",
    "ITO_IMPERFECTIONS",
    "ITO_LOOP_NOISE_GAINS",
    "Integrator",
    "ItoCase",
    "LatchedCurve",
    "NarrowBandpass",
    "NoiseGenerator",
    "OnOffDeadZone",
    "OpAmp",
    "RegenerativeComparator",
    "ScaledPatch",
    "StaticCurve",
    "Summer",
    "VariableGainAmplifier",
    "computer_plant",
    "hopkins_sensitivity",
    "ideal_backlash",
    "ito_cases",
    "ito_sensitivity",
    "line_spectrum",
    "lumped_lag",
    "max_shifts",
    "rescale_time",
    "scale_patch",
    "simulate_circuit",
]
# data
from . import data  # noqa: E402

__all__ += ["data"]
# book rendering
from .report import html_table  # noqa: E402

__all__ += ["html_table"]
