"""The smooth-element route: SmallRadau and SmallDOP853 (the library's) against scipy's classes.

The workload: Ito's 3.3 loop (K(1-s)/(1+s)^2) closed by the Schmitt trigger of Fig. 11 as a
circuit (``ComparatorElement``, a stiff 3-state loop), integrated by ``simulate_circuit`` with
Radau at rtol 1e-7 for 20 time units, and the Fig. 10 comparator's drift at 200 c/s (two
1-state Radau solves at rtol 1e-9). The alternative is the same ``solve_ivp`` calls with
scipy's ``Radau`` class itself. SmallRadau runs scipy's algorithm in Python floats, so the
two agree to rounding, not bit for bit: the benchmark checks the agreement (the loop's plant
states within 1e-6, the drift within 1e-7 relative). The non-stiff route: Ito's 3.4 loop
with the two on-off elements of Fig. 15 tabulated as a steep curve, ``simulate_circuit`` with
DOP853 at rtol 1e-10 for 60 time units and its oscillation, SmallDOP853 against scipy's
``DOP853`` (frequency and amplitude within 1e-7 relative).
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import control
import numpy as np
from scipy.integrate import DOP853, Radau

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import best_of  # noqa: E402

from nlservo.hardware import (  # noqa: E402
    ComparatorElement,
    OnOffDeadZone,
    OpAmp,
    RegenerativeComparator,
    StaticCurve,
    _loop,
    _relay,
    simulate_circuit,
)
from nlservo.hardware._dop853 import SmallDOP853  # noqa: E402
from nlservo.hardware._radau import SmallRadau  # noqa: E402


def _with(name, method, fn):
    """``fn()`` with the library's ``name`` solves ("Radau" or "DOP853") run by ``method``."""
    saved = _relay.SmallRadau, dict(_loop._SMALL)
    if name == "Radau":
        _relay.SmallRadau = method
    _loop._SMALL[name] = method
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # scipy's classes ignore list_fun (and say so)
            return fn()
    finally:
        _relay.SmallRadau = saved[0]
        _loop._SMALL.update(saved[1])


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


def _deadzone_oscillation():
    # Ito 3.4: K(1-s)/(1+s)^2 with the two on-off elements of Fig. 15 (the steep PCHIP
    # table of ito_sensitivity), 60 time units
    d = 0.1
    g = np.geomspace(1e-9, 0.05, 300)
    knots = np.concatenate([c + sg * g for c in (-d, d) for sg in (-1.0, 1.0)] + [[-d, d]])
    curve = StaticCurve(
        OnOffDeadZone(10.0, 10.0 * d, OpAmp.from_table1("K2-W", gain="min")),
        x_range=6.0,
        scale_in=10.0,
        scale_out=10.0,
        knots=knots,
        monotone=True,
    )
    plant = control.tf([-1.0, 1.0], [1.0, 2.0, 1.0])
    osc = simulate_circuit(plant, curve, r=0.0, t_end=60.0, x0=[0.0, 0.5]).oscillation()
    return np.array([osc.frequency, osc.amplitude])


def main() -> dict:
    out = {}
    t_small, v_small = best_of(lambda: _with("DOP853", SmallDOP853, _deadzone_oscillation), 2)
    t_scipy, v_scipy = best_of(lambda: _with("DOP853", DOP853, _deadzone_oscillation), 2)
    dev = float(np.max(np.abs(v_small / v_scipy - 1.0)))
    if dev > 1e-7:
        raise AssertionError(f"dead-zone loop: SmallDOP853 deviates by {dev:.3g} (relative)")
    ratio = t_scipy / t_small
    print(
        f"{'dead-zone loop':18s} SmallDOP853 {t_small:7.3f} s   scipy DOP853 {t_scipy:7.3f} s"
        f"   ratio {ratio:5.2f}   largest relative deviation {dev:.2g}"
    )
    out["dead-zone loop (DOP853) speed-up"] = ratio
    for name, fn, atol, rtol in (
        ("comparator loop", _loop_states, 1e-6, 0.0),
        ("comparator drift", _drift, 0.0, 1e-7),
    ):
        times, vals = {}, {}
        for label, cls in (("small", SmallRadau), ("scipy", Radau)):
            times[label], vals[label] = best_of(
                lambda cls=cls, fn=fn: _with("Radau", cls, fn), repeat=2
            )
        dev = float(np.max(np.abs(vals["small"] - vals["scipy"])))
        scale = float(np.max(np.abs(vals["scipy"])))
        if dev > atol + rtol * scale:
            raise AssertionError(f"{name}: SmallRadau deviates by {dev:.3g} from scipy's Radau")
        ratio = times["scipy"] / times["small"]
        print(
            f"{name:18s} SmallRadau {times['small']:7.3f} s   scipy Radau {times['scipy']:7.3f} s"
            f"   ratio {ratio:5.2f}   largest deviation "
            f"{dev:.2g}"
        )
        out[f"{name} speed-up"] = ratio
    return out


if __name__ == "__main__":
    main()
