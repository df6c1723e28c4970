"""The smooth-element route: LapackRadau against scipy's Radau, in one run.

The workload: Ito's 3.3 loop (K(1-s)/(1+s)^2) closed by the Schmitt trigger of Fig. 11 as a
circuit (``ComparatorElement``, a stiff 3-state loop), integrated by ``simulate_circuit`` with
Radau at rtol 1e-7 for 20 time units, and the Fig. 10 comparator's drift at 200 c/s (two
1-state Radau solves at rtol 1e-9). The alternative is the same ``solve_ivp`` call with
scipy's ``Radau`` class itself. LapackRadau only sends the dense LU factorisations and solves
straight to LAPACK, so the two must agree bit for bit: the benchmark checks it.
"""

from __future__ import annotations

import sys
from pathlib import Path

import control
import numpy as np
from scipy.integrate import Radau

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import best_of  # noqa: E402

from nlservo.hardware import (  # noqa: E402
    ComparatorElement,
    OpAmp,
    RegenerativeComparator,
    _relay,  # noqa: E402
    simulate_circuit,
)
from nlservo.hardware._radau import LapackRadau  # noqa: E402


def _loop(method):
    comp = RegenerativeComparator.schmitt(10.0, 1.0)
    plant = control.tf([-1.0, 1.0], [1.0, 2.0, 1.0])
    el = ComparatorElement(comp, 10.0, 1e-3)
    resp = simulate_circuit(plant, el, r=0.0, t_end=20.0, method=method, rtol=1e-7, atol=1e-9)
    t = np.linspace(10.0, 20.0, 2001)
    return resp.states_at(t)


def _drift(method):
    pf = RegenerativeComparator.positive_feedback(10.0, 5.0, OpAmp.from_table1("K2-W"))
    saved = _relay.LapackRadau
    _relay.LapackRadau = method  # the comparator's own solve, with either class
    try:
        return pf.drift(200.0, 1.0, 5.0)
    finally:
        _relay.LapackRadau = saved


def main() -> dict:
    out = {}
    for name, fn in (("comparator loop", _loop), ("comparator drift", _drift)):
        t_lapack, y_lapack = best_of(lambda fn=fn: fn(LapackRadau), repeat=2)
        t_scipy, y_scipy = best_of(lambda fn=fn: fn(Radau), repeat=2)
        same = bool(np.array_equal(np.asarray(y_lapack), np.asarray(y_scipy)))
        if not same:
            raise AssertionError(f"{name}: LapackRadau differs from scipy's Radau")
        ratio = t_scipy / t_lapack
        print(
            f"{name:18s} LapackRadau {t_lapack:7.3f} s   scipy Radau {t_scipy:7.3f} s   "
            f"ratio {ratio:5.2f}   identical: {same}"
        )
        out[f"{name} speed-up"] = ratio
    return out


if __name__ == "__main__":
    main()
