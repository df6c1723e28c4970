"""The smooth-element route: SmallRadau (the library's) against scipy's Radau, in one run.

The workload: Ito's 3.3 loop (K(1-s)/(1+s)^2) closed by the Schmitt trigger of Fig. 11 as a
circuit (``ComparatorElement``, a stiff 3-state loop), integrated by ``simulate_circuit`` with
Radau at rtol 1e-7 for 20 time units, and the Fig. 10 comparator's drift at 200 c/s (two
1-state Radau solves at rtol 1e-9). The alternative is the same ``solve_ivp`` calls with
scipy's ``Radau`` class itself. SmallRadau runs scipy's algorithm in Python floats, so the
two agree to rounding, not bit for bit: the benchmark checks the agreement (the loop's plant
states within 1e-6, the drift within 1e-7 relative). LapackRadau, scipy's Radau with direct
LAPACK calls, is timed too and must equal scipy's bit for bit.
"""

from __future__ import annotations

import sys
import warnings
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
    _loop,
    _relay,
    simulate_circuit,
)
from nlservo.hardware._radau import LapackRadau, SmallRadau  # noqa: E402


def _with(method, fn):
    saved = _relay.SmallRadau, _loop.SmallRadau
    _relay.SmallRadau = _loop.SmallRadau = method  # the library's own solves, with either class
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # scipy's classes ignore list_fun (and say so)
            return fn()
    finally:
        _relay.SmallRadau, _loop.SmallRadau = saved


def _loop_states():
    comp = RegenerativeComparator.schmitt(10.0, 1.0)
    plant = control.tf([-1.0, 1.0], [1.0, 2.0, 1.0])
    el = ComparatorElement(comp, 10.0, 1e-3)
    resp = simulate_circuit(plant, el, r=0.0, t_end=20.0, method="Radau", rtol=1e-7, atol=1e-9)
    t = np.linspace(10.0, 20.0, 2001)
    return resp.states_at(t)[:2]  # the plant's states


def _drift():
    pf = RegenerativeComparator.positive_feedback(10.0, 5.0, OpAmp.from_table1("K2-W"))
    return np.array([pf.drift(200.0, 1.0, 5.0)])


def main() -> dict:
    out = {}
    for name, fn, atol, rtol in (
        ("comparator loop", _loop_states, 1e-6, 0.0),
        ("comparator drift", _drift, 0.0, 1e-7),
    ):
        times, vals = {}, {}
        for label, cls in (("small", SmallRadau), ("lapack", LapackRadau), ("scipy", Radau)):
            times[label], vals[label] = best_of(lambda cls=cls, fn=fn: _with(cls, fn), repeat=2)
        if not np.array_equal(vals["lapack"], vals["scipy"]):
            raise AssertionError(f"{name}: LapackRadau differs from scipy's Radau")
        dev = float(np.max(np.abs(vals["small"] - vals["scipy"])))
        scale = float(np.max(np.abs(vals["scipy"])))
        if dev > atol + rtol * scale:
            raise AssertionError(f"{name}: SmallRadau deviates by {dev:.3g} from scipy's Radau")
        ratio = times["scipy"] / times["small"]
        print(
            f"{name:18s} SmallRadau {times['small']:7.3f} s   LapackRadau {times['lapack']:7.3f} s"
            f"   scipy Radau {times['scipy']:7.3f} s   ratio {ratio:5.2f}   largest deviation "
            f"{dev:.2g}"
        )
        out[f"{name} speed-up"] = ratio
    return out


if __name__ == "__main__":
    main()
