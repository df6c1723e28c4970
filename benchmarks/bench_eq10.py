"""Hopkins' Eq. 10 (settling time as the area under 1/e') and the phase curve e'(e).

Workload: the areas of Hopkins' Figs. 29 and 31 (zeta = 1 and 0.5, steps 1.0 and 0.8, the
saturated servo, the compensated one with the thesis' dropout and the time-optimal one,
from the step down to the band 0.05), and the phase curve e'(e) of the third-order plant of
Eq. 11 on 301 errors (Fig. 32), for the compensated servo and the time-optimal control.
Methods, side by side in one run:

* ``gauss-legendre``: ``nlservo.traversal_time`` (Gauss-Legendre on the smooth pieces, the
  nodes' times by vectorised Newton steps);
* ``adaptive``: ``nlservo.traversal_time(..., method="adaptive")`` (``scipy.integrate.quad``
  with Brent's method at every node: the obvious alternative);
* for the phase curve, ``nlservo.phase_curve`` (vectorised) against Brent's method point by
  point on the exact response.

The error column is the largest deviation from the crossing times of the band (the exact
answer for the areas) or from the vectorised curve.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # 3x3 matrices: BLAS threads only add overhead

import control  # noqa: E402
import numpy as np  # noqa: E402
from _timing import best_of  # noqa: E402
from scipy.optimize import brentq  # noqa: E402

from nlservo import (  # noqa: E402
    HysteresisLimiter,
    Saturation,
    phase_curve,
    simulate,
    time_optimal,
    traversal_time,
)

BAND, LEVEL = 0.05, 0.5
DROPOUT = {1.0: 0.11, 0.5: 0.06}


def systems() -> list:
    out = []
    for zeta, d in DROPOUT.items():
        plant = control.tf([1], [1, 2 * zeta, 0])
        for e0 in (1.0, 0.8):
            out += [
                simulate(plant, Saturation(LEVEL), r=e0, t_end=25.0),
                simulate(plant, HysteresisLimiter(LEVEL, d), r=e0, t_end=25.0),
                time_optimal(plant, LEVEL, e0),
            ]
    return out


def brent_curve(resp, e: np.ndarray) -> np.ndarray:
    t_b = float(resp.crossings_of_rate(0.0, after=1e-12)[0])
    out = np.empty(e.size)
    for i, v in enumerate(e):
        g0, g1 = float(resp.e_at(0.0)) - v, float(resp.e_at(t_b)) - v
        if g0 * g1 >= 0:
            t = 0.0 if abs(g0) <= abs(g1) else t_b
        else:
            t = brentq(lambda t, v=v: float(resp.e_at(t)) - v, 0.0, t_b, xtol=1e-15)
        out[i] = float(resp.edot_at(t))
    return out


def main() -> dict:
    resps = systems()
    cross = np.array([float(r.crossings(BAND, -1)[0]) for r in resps])
    e0 = [float(r.e_at(0.0)) for r in resps]
    head = f"{'workload':28s} {'method':15s} {'time [s]':>10s} {'ratio':>8s} {'max error':>10s}"
    print(head)
    print("-" * len(head))
    t_gl, a_gl = best_of(
        lambda: [traversal_time(r, e, BAND) for r, e in zip(resps, e0, strict=True)]
    )
    t_ad, a_ad = best_of(
        lambda: [
            traversal_time(r, e, BAND, method="adaptive") for r, e in zip(resps, e0, strict=True)
        ],
        1,
    )
    for name, t, a in (("gauss-legendre", t_gl, a_gl), ("adaptive", t_ad, a_ad)):
        err = float(np.max(np.abs(np.array(a) - cross)))
        print(f"{'Eq. 10, 12 areas':28s} {name:15s} {t:10.4f} {t / t_gl:8.1f} {err:10.1e}")
    plant3 = control.tf([0.56], [1, 3.3, 2.52, 0])
    e = np.linspace(0.0, 0.2, 301)
    ratios = []
    for name, resp3 in (
        ("phase curve, simulate", simulate(plant3, HysteresisLimiter(LEVEL, 0.125), r=1.0)),
        ("phase curve, time-optimal", time_optimal(plant3, LEVEL, 1.0)),
    ):
        t_vec, c_vec = best_of(lambda resp3=resp3: phase_curve(resp3, e))
        t_br, c_br = best_of(lambda resp3=resp3: brent_curve(resp3, e), 1)
        dev = float(np.max(np.abs(c_vec - c_br)))
        print(f"{name:28s} {'vectorised':15s} {t_vec:10.4f} {1.0:8.1f} {0.0:10.1e}")
        print(f"{name:28s} {'brent per point':15s} {t_br:10.4f} {t_br / t_vec:8.1f} {dev:10.1e}")
        ratios.append(t_br / t_vec)
    print("\nratio = time / time of the library's method.")
    return {
        "eq10 adaptive/gauss-legendre": t_ad / t_gl,
        "phase curve brent/vectorised": t_br / t_vec,
    }


if __name__ == "__main__":
    main()
