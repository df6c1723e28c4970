"""Exact piecewise simulator against solve_ivp with events, measured side by side.

Part 1, the user's workload: the 27 Hopkins step responses (zeta 0.8/1.0/0.5, e0 1.0/0.8/0.6,
uncompensated / compensated / linear; t_end 20, band 0.05) simulated and measured, Hopkins'
step metrics with both settling readings (first entry into the band, and staying within it).
The exact method is ``simulate(...).metrics(0.05)``; the alternative integrates each branch
with solve_ivp (DOP853, rtol 1e-10, terminal switching events, dense output) and finds the
metric crossings and the peak by Brent's method on the dense output, bracketed by the
solver's own steps. Accuracy is measured against the same alternative at rtol 1e-13.

Part 2, the simulation alone: the same responses (t_end 10) and one relay limit cycle (Ito
3.3's on-off with hysteresis around K(1 - sT)/(1 + sT)^2), the error on a 1001-point grid.

Part 3, a steady oscillation: an on-off relay with hysteresis around 1/(s + 1)^3 (third order:
no closed form, the Taylor flow's turning-point search), simulated for 60 s and its cycle read
by ``oscillation()`` (period and peak |e|); the alternative reads the period from solve_ivp's
last two equal switchings and the peak from the turning points on its dense output (Brent's
method on de/dt, bracketed by its steps) within that period.
"""

from __future__ import annotations

import sys
from pathlib import Path

import control
import numpy as np
from scipy.optimize import brentq

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from _timing import best_of  # noqa: E402
from ivp_reference import simulate_ivp  # noqa: E402

from nlservo import HysteresisLimiter, Linear, Relay, Saturation, simulate  # noqa: E402

DROPOUT = {0.8: 0.14, 1.0: 0.055, 0.5: 0.215}
BAND = 0.05
METRICS = ("delay_time", "rise_time", "settling_time", "first_entry_time", "overshoot")


def hopkins_cases():
    for zeta, d in DROPOUT.items():
        plant = control.tf([1], [1, 2 * zeta, 0])
        for e0 in (1.0, 0.8, 0.6):
            for name, el in (
                ("uncompensated", Saturation(0.5)),
                ("compensated", HysteresisLimiter(0.5, d)),
                ("linear", Linear()),
            ):
                yield f"z={zeta} e0={e0} {name}", plant, el, e0


def cases():
    for label, plant, el, e0 in hopkins_cases():
        yield f"hopkins {label}", plant, el, e0, 10.0
    yield "relay limit cycle", control.tf([-2, 2], [1, 2, 1]), Relay(1.0, 0.2), 0.0, 40.0


# --- the alternative's metrics: crossings on solve_ivp's dense output ---------------------
class _IvpError:
    """``e`` and ``de/dt`` of a solve_ivp response, with crossings bracketed by its steps."""

    def __init__(self, ivp, plant, element, r):
        ss = control.ss(plant)
        self.A = np.asarray(ss.A, dtype=float)
        self.B = np.asarray(ss.B, dtype=float).reshape(-1)
        self.C = np.asarray(ss.C, dtype=float).reshape(-1)
        self.r, self.element, self.ivp = r, element, ivp
        self.steps = []  # (sol, branch, step times)
        for t0, t1, sol, branch in ivp.pieces:
            ts = np.asarray(sol.ts)
            ts = np.unique(np.clip(ts, t0, t1))
            self.steps.append((sol, branch, ts))

    def _rate(self, x, branch):
        br = self.element.branches[branch]
        u = br.gain * (self.r - x @ self.C) + br.offset
        return -((x @ self.A.T + np.multiply.outer(u, self.B)) @ self.C)

    def _roots(self, level, direction, rate):
        out = []
        for sol, branch, ts in self.steps:
            xs = sol(ts).T
            g = (self._rate(xs, branch) if rate else self.r - xs @ self.C) - level
            for k in np.nonzero(np.sign(g[:-1]) != np.sign(g[1:]))[0]:
                if g[k + 1] == 0.0 and k + 2 < g.size:
                    continue
                d = 1 if g[k + 1] > g[k] else -1
                if direction and d != direction:
                    continue

                def f(t, _sol=sol, _b=branch):
                    x = _sol(t)
                    v = self._rate(x[None, :], _b)[0] if rate else self.r - x @ self.C
                    return v - level

                out.append(brentq(f, ts[k], ts[k + 1], xtol=1e-14))
        merged = []
        for t in sorted(out):
            if not merged or t - merged[-1] > 1e-12 * max(1.0, t):
                merged.append(t)
        return np.array(merged)

    def e_at(self, t):
        return float(self.r - self.ivp.x_at(np.array([t]))[0] @ self.C)

    def metrics(self, band):
        last = self.steps[-1][1]
        br = self.element.branches[last]
        M = self.A - br.gain * np.outer(self.B, self.C)
        xe = np.linalg.solve(M, -self.B * (br.gain * self.r + br.offset))
        e_final = float(self.r - xe @ self.C)
        e0 = self.e_at(0.0)
        change = e0 - e_final
        sgn = 1.0 if change > 0 else -1.0
        first = {f: self._roots(e_final + f * change, -int(sgn), False)[0] for f in (0.5, 0.9, 0.1)}
        bounds = np.sort(
            np.concatenate([self._roots(e_final + s * band, 0, False) for s in (-1, 1)])
        )
        zero = self._roots(e_final, -int(sgn), False)
        overshoot = 0.0
        if zero.size:
            turns = self._roots(0.0, 0, True)
            turns = turns[turns > zero[0]]
            if turns.size:
                overshoot = max(0.0, -sgn * (self.e_at(turns[0]) - e_final))
        return {
            "delay_time": first[0.5],
            "rise_time": first[0.1] - first[0.9],
            "settling_time": float(bounds[-1]),
            "first_entry_time": float(bounds[0]),
            "overshoot": overshoot,
        }


def ivp_workload(plant, el, r, rtol, atol):
    ivp = simulate_ivp(plant, el, r=r, t_end=20.0, rtol=rtol, atol=atol)
    return _IvpError(ivp, plant, el, r).metrics(BAND)


def exact_workload(plant, el, r):
    return simulate(plant, el, r=r, t_end=20.0).metrics(BAND)


def _as_dict(m):
    return {k: getattr(m, k) for k in METRICS}


def workload() -> dict[str, float]:
    """Part 1: simulate-plus-metrics on the 27 Hopkins responses; returns the totals."""
    rows = []
    tot = np.zeros(5)
    for label, plant, el, r in hopkins_cases():
        t_ex, m_ex = best_of(lambda: exact_workload(plant, el, r))  # noqa: B023
        t_sim, resps = best_of(lambda: simulate(plant, el, r=r, t_end=20.0), repeat=3)  # noqa: B023
        # metrics of fresh responses (a response caches its closed forms)
        fresh = [simulate(plant, el, r=r, t_end=20.0) for _ in range(3)]
        t_met = min(best_of(lambda f=f: f.metrics(BAND), repeat=1)[0] for f in fresh)
        t_iv, m_iv = best_of(lambda: ivp_workload(plant, el, r, 1e-10, 1e-12))  # noqa: B023
        t_ivs, _ = best_of(
            lambda: simulate_ivp(plant, el, r=r, t_end=20.0, rtol=1e-10, atol=1e-12)  # noqa: B023
        )
        m_ref = ivp_workload(plant, el, r, 1e-13, 1e-15)
        ex, iv = _as_dict(m_ex), m_iv
        dev_ex = max(abs(ex[k] - m_ref[k]) for k in METRICS)
        dev_iv = max(abs(iv[k] - m_ref[k]) for k in METRICS)
        rows.append((label, t_sim, t_met, t_ex, t_ivs, t_iv, dev_ex, dev_iv))
        tot += (t_sim, t_met, t_ex, t_ivs, t_iv)
    print(
        f"{'case (t_end 20, band 0.05)':31s} {'simulate':>8s} {'metrics':>7s} {'exact':>7s} "
        f"{'ivp':>7s} {'ivp+m':>7s} {'x(ivp)':>6s} {'x(ivp+m)':>8s} {'dev exact':>9s} "
        f"{'dev ivp':>8s}"
    )
    for label, a, b, c, d, f, de, di in rows:
        print(
            f"{label:31s} {1e3 * a:8.3f} {1e3 * b:7.3f} {1e3 * c:7.3f} {1e3 * d:7.2f} "
            f"{1e3 * f:7.2f} {d / c:6.1f} {f / c:8.1f} {de:9.1e} {di:8.1e}"
        )
    a, b, c, d, f = tot
    dev_ex = max(row[6] for row in rows)
    dev_iv = max(row[7] for row in rows)
    print(
        f"{'total (ms); largest dev':31s} {1e3 * a:8.2f} {1e3 * b:7.2f} {1e3 * c:7.2f} "
        f"{1e3 * d:7.1f} {1e3 * f:7.1f} {d / c:6.1f} {f / c:8.1f} {dev_ex:9.1e} {dev_iv:8.1e}"
    )
    print(
        "times: best of 3, milliseconds per response. exact = simulate(...).metrics(0.05) "
        "(simulate and metrics also timed apart, metrics on fresh responses); ivp = "
        "solve_ivp(DOP853, rtol 1e-10, atol 1e-12, terminal switching events, dense output) "
        "alone; ivp+m = the same plus the metrics by Brent's method on its dense output; "
        "x(...) = that time / exact; dev = largest |metric - reference| over delay, rise, "
        "settling (stays within), first entry and overshoot; reference = ivp+m at rtol 1e-13"
    )
    print(
        f"=> simulate-plus-metrics: {d / c:.1f}x faster than solve_ivp's simulation alone, "
        f"{f / c:.1f}x faster than solve_ivp with the metrics; metrics() takes "
        f"{b / a:.2f} of simulate()'s time; largest metric deviation {dev_ex:.1e} "
        f"(solve_ivp rtol 1e-10: {dev_iv:.1e})"
    )
    return {
        "x(ivp)": d / c,
        "x(ivp+metrics)": f / c,
        "metrics/simulate": b / a,
        "dev exact": dev_ex,
        "dev ivp-10": dev_iv,
    }


def simulation_only() -> dict[str, float]:
    """Part 2: the dense 1001-point output alone, including a relay limit cycle."""
    rows = []
    tot = np.zeros(3)
    for label, plant, el, r, t_end in cases():
        grid = np.linspace(0, t_end, 1001)
        t_ex, ex = best_of(lambda: simulate(plant, el, r=r, t=grid, t_end=t_end))  # noqa: B023
        t_iv, iv = best_of(
            lambda: simulate_ivp(plant, el, r=r, t_end=t_end, rtol=1e-10, atol=1e-12)  # noqa: B023
        )
        t_tight, tight = best_of(
            lambda: simulate_ivp(plant, el, r=r, t_end=t_end, rtol=1e-13, atol=1e-15),  # noqa: B023
            repeat=1,
        )
        ref = tight.e_at(grid)
        rows.append(
            (
                label,
                t_ex,
                t_iv,
                t_tight,
                np.max(np.abs(ex.e - ref)),
                np.max(np.abs(iv.e_at(grid) - ref)),
            )
        )
        tot += (t_ex, t_iv, t_tight)
    a, b, c = tot
    dev_ex = max(row[4] for row in rows)
    dev_iv = max(row[5] for row in rows)
    print(
        f"simulation alone (28 responses, e on 1001 points): exact {1e3 * a:.1f} ms, "
        f"solve_ivp rtol 1e-10 {1e3 * b:.1f} ms ({b / a:.1f}x), rtol 1e-13 {1e3 * c:.1f} ms "
        f"({c / a:.1f}x); largest deviation from the rtol 1e-13 run: exact {dev_ex:.1e}, "
        f"rtol 1e-10 {dev_iv:.1e}"
    )
    return {"simulation alone x(ivp-10)": b / a, "x(ivp-13)": c / a}


def _ivp_oscillation(plant, el, x0, t_end, rtol, atol):
    """Period and peak |e| of the last cycle from solve_ivp with switching events."""
    ivp = simulate_ivp(plant, el, r=0.0, t_end=t_end, x0=x0, rtol=rtol, atol=atol)
    last = ivp.events[-1]
    same = [ev.time for ev in ivp.events if (ev.source, ev.target) == (last.source, last.target)]
    t0, t1 = same[-2], same[-1]
    err = _IvpError(ivp, plant, el, 0.0)
    err.steps = [st for st in err.steps if st[2][-1] >= t0 and st[2][0] <= t1]
    turns = err._roots(0.0, 0, True)
    turns = turns[(turns > t0) & (turns <= t1)]
    peak = max(abs(err.e_at(float(t))) for t in [t0, *turns.tolist()])
    return t1 - t0, peak


def oscillation_only() -> dict[str, float]:
    """Part 3: simulate and detect a steady oscillation of a third-order relay loop."""
    plant, el, x0, t_end = control.tf([1], [1, 3, 3, 1]), Relay(1.0, 0.2), [0.0, 0.0, 0.5], 60.0

    def exact():
        osc = simulate(plant, el, r=0.0, t_end=t_end, x0=x0).oscillation()
        return osc.period, osc.amplitude

    t_ex, ex = best_of(exact)
    t_iv, iv = best_of(lambda: _ivp_oscillation(plant, el, x0, t_end, 1e-10, 1e-12))
    ref = _ivp_oscillation(plant, el, x0, t_end, 1e-13, 1e-15)
    dev_ex = max(abs(a - b) for a, b in zip(ex, ref, strict=True))
    dev_iv = max(abs(a - b) for a, b in zip(iv, ref, strict=True))
    print(
        f"steady oscillation (relay, hysteresis 0.2, around 1/(s+1)^3, 60 s; period "
        f"{ex[0]:.12f}, peak |e| {ex[1]:.12f}): exact simulate + oscillation() "
        f"{1e3 * t_ex:.1f} ms, solve_ivp rtol 1e-10 + its period and peak {1e3 * t_iv:.1f} ms "
        f"({t_iv / t_ex:.1f}x); largest deviation from the rtol 1e-13 run: exact {dev_ex:.1e}, "
        f"rtol 1e-10 {dev_iv:.1e}"
    )
    return {"oscillation x(ivp-10)": t_iv / t_ex, "oscillation dev exact": dev_ex}


def main() -> dict[str, float]:
    out = workload()
    print()
    out |= simulation_only()
    print()
    return out | oscillation_only()


if __name__ == "__main__":
    main()
