"""The random-input loop of Fig. 41: both limiters stepped together against two separate runs.

Hopkins' chapter V (book/hopkins5_random_inputs) compares the compensated and the plain
limiter on the same input paths. ``simulate_random_loop(plant, (HL, SAT), ...)`` steps both in
one loop (one input generation, the elementwise work on stacked arrays); the obvious
alternative is one call per element with the same seed. Both must give the same results bit
for bit; the ratio is the time saved. The run is the chapter's (200 realisations, dt 0.005,
halving) over a shorter stretch.
"""

from __future__ import annotations

import control
from _timing import best_of

import nlservo as nl

KW = dict(dt=0.005, duration=20.0, burn_in=5.0, n_chains=200, seed=41)


def main() -> dict[str, float]:
    hl, sat = nl.HysteresisLimiter(0.5, 0.12), nl.Saturation(0.5)
    plant = control.tf([1], [1, 2 * 0.5, 0])
    t_sep, sep = best_of(
        lambda: (
            nl.simulate_random_loop(plant, hl, **KW),
            nl.simulate_random_loop(plant, sat, **KW),
        )
    )
    t_pair, pair = best_of(lambda: nl.simulate_random_loop(plant, (hl, sat), **KW))
    same = all(
        a.sigma_e == b.sigma_e
        and a.sigma_e_coarse == b.sigma_e_coarse
        and (a.chain_mean_square == b.chain_mean_square).all()
        and a.band_fraction == b.band_fraction
        for a, b in zip(sep, pair, strict=True)
    )
    steps = round((KW["duration"] + KW["burn_in"]) / KW["dt"])
    print(f"{'run':28s} {'time [s]':>9s} {'steps':>6s} {'chains':>6s}")
    print(f"{'two separate calls':28s} {t_sep:9.3f} {steps:6d} {KW['n_chains']:6d}")
    print(f"{'paired (HL, SAT) in one loop':28s} {t_pair:9.3f} {steps:6d} {KW['n_chains']:6d}")
    print(f"\nratio separate / paired {t_sep / t_pair:.2f}; results identical bit for bit: {same}")
    if not same:
        raise AssertionError("the paired run differs from the separate runs")
    return {"separate/paired": t_sep / t_pair}


if __name__ == "__main__":
    main()
