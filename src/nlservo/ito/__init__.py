"""Ito (1965) reproduced: his four relay oscillations and their sensitivity.

A. Ito, *Some aspects on non-linear control systems*, M.Eng. thesis, McMaster University, 1965.

What belongs here: anything that takes one of Ito's cases (3.2-3.5), his plant or his
printed tables. The locus method itself (Tsypkin's loci, ``oscillation``, the Appendix II
closed-form sums) works for any plant and element and is engine: :mod:`nlservo`.

* ``_sensitivity``: the four relay oscillations as Ito set them up (:func:`ito_cases`) and
  their sensitivity to the analog computer's imperfections (:func:`ito_sensitivity`).
"""

from __future__ import annotations

from ._sensitivity import (
    ITO_IMPERFECTIONS,
    ITO_LOOP_NOISE_GAINS,
    ItoCase,
    ito_cases,
    ito_sensitivity,
)

__all__ = [
    "ItoCase",
    "ito_cases",
    "ITO_IMPERFECTIONS",
    "ITO_LOOP_NOISE_GAINS",
    "ito_sensitivity",
]
