"""The random-input loop of Fig. 41: both limiters stepped together against two separate runs.

Hopkins' chapter V (book/hopkins5_random_inputs) compares the compensated and the plain
limiter on the same input paths. ``simulate_random_loop(plant, (HL, SAT), ...)`` steps both in
one loop (one input generation, the elementwise work on stacked arrays); the obvious
alternative is one call per element with the same seed. Both must give the same results bit
for bit; the ratio is the time saved. The run is the chapter's (200 realisations, dt 0.005,
halving) over a shorter stretch.

The chapter's sweep over seven damping ratios is one call with a list of plants (the runs
stepped together, each with its own seed and burn-in); the alternative is one call per plant.
Both must again agree bit for bit.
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

    zetas = (0.1, 0.3, 0.5, 0.8, 1.0, 1.3, 2.0)
    plants = [control.tf([1], [1, 2 * z, 0]) for z in zetas]
    burn = [5.0 if z < 1.5 else 8.0 for z in zetas]
    seeds = [41 + i for i in range(len(zetas))]
    kw = {k: v for k, v in KW.items() if k not in ("burn_in", "seed")}
    t_each, each = best_of(
        lambda: [
            nl.simulate_random_loop(p, (hl, sat), burn_in=b, seed=s, **kw)
            for p, b, s in zip(plants, burn, seeds, strict=True)
        ]
    )
    t_sweep, sweep = best_of(
        lambda: nl.simulate_random_loop(plants, (hl, sat), burn_in=burn, seed=seeds, **kw)
    )
    same_sweep = all(
        a.sigma_e == b.sigma_e
        and (a.chain_mean_square == b.chain_mean_square).all()
        and (a.chain_mean_square_coarse == b.chain_mean_square_coarse).all()
        and a.band_fraction == b.band_fraction
        for ra, rb in zip(each, sweep, strict=True)
        for a, b in zip(ra, rb, strict=True)
    )
    print(f"\n{'sweep of 7 plants, (HL, SAT)':34s} {'time [s]':>9s}")
    print(f"{'one call per plant':34s} {t_each:9.3f}")
    print(f"{'one call, plants stepped together':34s} {t_sweep:9.3f}")
    print(
        f"\nratio per plant / sweep {t_each / t_sweep:.2f}; results identical bit for bit: "
        f"{same_sweep}"
    )
    if not same_sweep:
        raise AssertionError("the sweep differs from the calls per plant")
    return {"separate/paired": t_sep / t_pair, "per plant/sweep": t_each / t_sweep}


if __name__ == "__main__":
    main()
