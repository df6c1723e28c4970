"""Hopkins (1964) reproduced: the normalised servo, his constructions and his tables.

M. H. Hopkins Jr., *Compensation of a control system with saturation by means of a hysteresis
element*, Ph.D. dissertation, Iowa State University, 1964.

What belongs here: anything that takes Hopkins' normalised servo (his ``zeta`` with the
amplifier saturating at 0.5), one of his tables or one of his constructions. Code that works
for any plant or element belongs in the engine (:mod:`nlservo`), which this package imports
and which never imports it.

* ``_servo``: the normalised servo (Eqs. 5, 6): :func:`hopkins_plant`,
  :func:`hopkins_elements`, :func:`hopkins_responses`, :func:`linear_overshoot`;
* ``_fig3``: the phase-plane design of the dropout point (Fig. 3):
  :func:`phase_plane_construction`;
* ``_scaling``: the scaling construction: :func:`scaling_construction`;
* ``_error_tables``: Tables 1-9 against the exact responses: :func:`compare_with_table`,
  :func:`graphical_bounds`, :func:`fit_time_scale`, :func:`fit_time_lag`,
  :func:`fit_dropout`;
* ``_metrics_tables``: Tables 10-12 against the exact metrics:
  :func:`compare_metrics_table`, :func:`percent_consistency`, :func:`reading_tolerance`;
* ``_graphical`` and ``_pell_servo``: error models of his graphical work (Pell's
  construction on his servo): :func:`graphical_error`, :func:`graphical_b_to_overshoot`,
  :func:`pell_rule_rms`, :func:`pell_response`, :func:`pell_convergence`;
* ``_design_map``: the design over ``(zeta, e0)`` and for a real servo: :func:`design_map`,
  :func:`design_for_servo`;
* ``_eq35``: the quasi-linear loop of Fig. 41 with a random input (Eqs. 29-38):
  :func:`rms_error`, :func:`zeta_least_error`, :func:`operating_point`;
* ``_keq_tables``: Tables 13-21 (K_eq, Section V) cell by cell: :func:`check_keq_tables`;
* ``_optimality``: settling against the time-optimal servo (Section III):
  :func:`settling_gap`, :func:`optimality_gap_map`;
* ``_settling``: the step-response side of V.C: :func:`settling_comparison`;
* ``_sensitivity``: his results against the analog computer's imperfections:
  :func:`hopkins_sensitivity`.
"""

from __future__ import annotations

from ._design_map import DesignMap, ServoDesign, design_for_servo, design_map
from ._eq35 import (
    OperatingPoint,
    error_spectrum,
    least_error_operating_point,
    operating_point,
    rms_error,
    zeta_least_error,
)
from ._error_tables import (
    CellComparison,
    SeriesSummary,
    TableComparison,
    TimeLag,
    compare_with_table,
    fit_dropout,
    fit_time_lag,
    fit_time_scale,
    graphical_bounds,
    printed_crossing_time,
)
from ._fig3 import Fig3Construction, PhasePoint, phase_plane_construction
from ._graphical import graphical_b_to_overshoot, graphical_error, pell_rule_rms
from ._keq_tables import CellCheck, KeqTableCheck, check_keq_tables
from ._metrics_tables import (
    MetricCell,
    MetricsComparison,
    compare_metrics_table,
    percent_consistency,
    reading_tolerance,
)
from ._optimality import GapMap, SettlingGap, optimality_gap_map, settling_gap
from ._pell_servo import (
    PellConvergence,
    ServoAcceleration,
    pell_convergence,
    pell_response,
    servo_acceleration,
)
from ._scaling import ScalingConstruction, scaling_construction
from ._sensitivity import HOPKINS_IMPERFECTIONS, hopkins_sensitivity
from ._servo import hopkins_elements, hopkins_plant, hopkins_responses, linear_overshoot
from ._settling import SettlingComparison, settling_comparison

__all__ = [
    # the normalised servo
    "hopkins_plant",
    "hopkins_elements",
    "hopkins_responses",
    "linear_overshoot",
    # Fig. 3 and the scaling construction
    "PhasePoint",
    "Fig3Construction",
    "phase_plane_construction",
    "ScalingConstruction",
    "scaling_construction",
    # Tables 1-9
    "CellComparison",
    "SeriesSummary",
    "TableComparison",
    "compare_with_table",
    "graphical_bounds",
    "printed_crossing_time",
    "fit_time_scale",
    "TimeLag",
    "fit_time_lag",
    "fit_dropout",
    # Tables 10-12
    "MetricCell",
    "MetricsComparison",
    "compare_metrics_table",
    "percent_consistency",
    "reading_tolerance",
    # graphical error models
    "graphical_error",
    "graphical_b_to_overshoot",
    "pell_rule_rms",
    "ServoAcceleration",
    "servo_acceleration",
    "PellConvergence",
    "pell_convergence",
    "pell_response",
    # design map
    "DesignMap",
    "design_map",
    "ServoDesign",
    "design_for_servo",
    # the quasi-linear loop with a random input (V.C, Eqs. 29-38)
    "error_spectrum",
    "rms_error",
    "zeta_least_error",
    "OperatingPoint",
    "operating_point",
    "least_error_operating_point",
    # Tables 13-21
    "CellCheck",
    "KeqTableCheck",
    "check_keq_tables",
    # against the time-optimal servo (III)
    "SettlingGap",
    "settling_gap",
    "GapMap",
    "optimality_gap_map",
    # the step-response side of V.C
    "SettlingComparison",
    "settling_comparison",
    # sensitivity
    "HOPKINS_IMPERFECTIONS",
    "hopkins_sensitivity",
]
