"""Monte-Carlo K_eq: the vectorised stateful element against a plain Python loop, side by side.

Workload: one realisation of the first-order Gaussian process of Hopkins' Eq. 30 (sigma 0.5,
AR(1) sampling at dt = 0.005) passed through each element of Section V and Ito's relays, once
by the element's vectorised ``output`` (forward-filled switching events) and once by the
reference loop ``Element._state_sequence_loop``. Both must give the same branch sequence; the
table gives samples per second and their ratio, and the K_eq each run estimates.
"""

from __future__ import annotations

import math

import numpy as np
from _timing import best_of  # noqa: E402

from nlservo import (
    EQ30,
    GaussianSpectrum,
    Hysteresis,
    HysteresisLimiter,
    PiecewiseLinear,
    Relay,
    Saturation,
)

N_VECTOR = 2_000_000
N_LOOP = 200_000


def main() -> None:
    sp = GaussianSpectrum("first_order", EQ30.bandwidth, 0.5)
    e = sp.sample(N_VECTOR, 0.005, seed=2024)
    elements = [
        ("HysteresisLimiter(0.5, 0.12)", HysteresisLimiter(0.5, 0.12)),
        ("Saturation(0.5)", Saturation(0.5)),
        ("Relay(1, hysteresis=0.2)", Relay(1.0, hysteresis=0.2)),
        ("Relay(1, 0.1, deadzone=0.3)", Relay(1.0, hysteresis=0.1, deadzone=0.3)),
        (
            "Hysteresis (sloped Schmitt)",
            Hysteresis(
                PiecewiseLinear([0.0], [-1.0], outer_slopes=(0.2, 0.2)),
                PiecewiseLinear([0.0], [1.0], outer_slopes=(0.2, 0.2)),
                rise=0.3,
                fall=-0.1,
            ),
        ),
    ]
    head = (
        f"{'element':30s} {'vectorised [samples/s]':>23s} {'loop [samples/s]':>17s} "
        f"{'ratio':>7s} {'same':>5s} {'K_eq (vec)':>10s} {'K_eq (loop)':>11s}"
    )
    print(head)
    print("-" * len(head))
    for name, el in elements:
        names = list(el.branches)
        code0 = names.index(el.initial_branch(float(e[0])))
        gains = np.array([el.branches[n].gain for n in names])
        offs = np.array([el.branches[n].offset for n in names])
        tv, cv = best_of(lambda el=el, code0=code0: el._state_sequence(e, code0))
        sub = e[:N_LOOP]
        tl, cl = best_of(lambda el=el, code0=code0, sub=sub: el._state_sequence_loop(sub, code0), 1)
        same = bool(np.array_equal(cv[:N_LOOP], cl))
        kv = math.sqrt(np.mean((gains[cv] * e + offs[cv]) ** 2)) / sp.sigma
        kl = math.sqrt(np.mean((gains[cl] * sub + offs[cl]) ** 2)) / sp.sigma
        rv, rl = N_VECTOR / tv, N_LOOP / tl
        print(
            f"{name:30s} {rv:23.3e} {rl:17.3e} {rv / rl:7.0f} {str(same):>5s} {kv:10.4f} {kl:11.4f}"
        )
    print(
        f"\nvectorised on {N_VECTOR:.0e} samples, loop on the first {N_LOOP:.0e}; best of 3 "
        "(loop: 1). 'same' compares the branch sequences on the common samples; each K_eq is "
        "the estimate from its own run's samples."
    )


if __name__ == "__main__":
    main()
