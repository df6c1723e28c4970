"""Badly scaled plants: the exact simulator against solve_ivp with events, in one run.

Issue 14, item 3. The workload: a relay with hysteresis around a plant of order 12 whose poles
are spread over six decades (1e-2 to 1e4 rad/s, two per decade, DC gain 10), from a small
kick, run for 1,000 switchings; the plant given as python-control builds it from a transfer
function (the companion form, entries up to ~1e25) and as a cascade of first-order sections
(a well-scaled realisation). Target: under 2 s for the 1,000 switchings. Also the two cases
the issue reports: Pade(0.5, 7)/(s + 1) with a relay (a MemoryError asking for 109 GiB on
the old code) and poles at 1, 10, 100, 1000 (114 s for one time unit).

The alternative is scipy's solve_ivp with terminal switching events, restarted on each
branch, with the stiff solver Radau (rtol 1e-8, atol 1e-12; an explicit method does not
finish on these plants). It is timed on the first 100 switchings and the ratio is per
switching. Accuracy: the switching instants of the two agree to the solver's tolerance.
"""

from __future__ import annotations

import sys
from pathlib import Path

import control
import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import best_of  # noqa: E402

from nlservo import Relay, simulate  # noqa: E402
from nlservo._lti import as_state_space  # noqa: E402

POLES = np.logspace(-2, 4, 12)
GAIN = 10.0
RELAY = Relay(1.0, hysteresis=0.5)


def spread_tf():
    G = control.tf([GAIN], [1.0])
    for p in POLES:
        G = G * control.tf([1.0], [1.0 / p, 1.0])
    return G


def spread_cascade():
    """The same plant as a cascade of first-order lags x_i' = p_i (x_(i-1) - x_i)."""
    n = POLES.size
    A = np.zeros((n, n))
    for i, p in enumerate(POLES):
        A[i, i] = -p
        if i:
            A[i, i - 1] = p
    B = np.zeros((n, 1))
    B[0, 0] = GAIN * POLES[0]
    C = np.zeros((1, n))
    C[0, -1] = 1.0
    return control.ss(A, B, C, 0.0)


def ivp_switchings(plant, element, x0, n_switch, rtol=1e-8, atol=1e-12):
    """Times of the first ``n_switch`` switchings by solve_ivp (Radau) with events."""
    ss = as_state_space(plant)
    A, B, C = ss.A, ss.B, ss.C
    x, t0 = np.asarray(x0, float), 0.0
    branch = element.initial_branch(float(-C @ x))
    times = []
    while len(times) < n_switch:
        br = element.branches[branch]
        (tr,) = element.transitions(branch)

        def f(t, x, br=br):
            e = -C @ x
            return A @ x + B * (br.gain * e + br.offset)

        def ev(t, x, tr=tr):
            return tr.direction * (-C @ x - tr.threshold)

        ev.terminal, ev.direction = True, 1
        sol = solve_ivp(f, (t0, t0 + 1e6), x, method="Radau", events=ev, rtol=rtol, atol=atol)
        t0, x = float(sol.t_events[0][0]), sol.y_events[0][0]
        times.append(t0)
        branch = tr.target
    return np.array(times)


def run(name, plant, n_switch=1000, n_ivp=100, repeat=1):
    ss = as_state_space(plant)
    x0 = np.zeros(ss.order)
    k = int(np.argmax(np.abs(ss.C)))
    x0[k] = 1e-3 / float(ss.C[k])  # a small kick: e(0) = -1e-3
    # the exact run: long enough for n_switch switchings, stopped there by max_switches
    probe = simulate(plant, RELAY, r=0.0, t_end=2000.0, x0=x0)
    period = 2 * np.median(np.diff([ev.time for ev in probe.events][-10:]))
    t_end = probe.events[0].time + 0.5 * period * (n_switch + 0.5)

    def exact():
        return simulate(plant, RELAY, r=0.0, t_end=t_end, x0=x0, max_switches=10 * n_switch)

    t_exact, resp = best_of(exact, repeat)
    ours = np.array([ev.time for ev in resp.events])
    t_ivp, ref = best_of(lambda: ivp_switchings(plant, RELAY, x0, n_ivp), 1)
    dev = float(np.max(np.abs(ours[:n_ivp] - ref)))
    per_ours, per_ivp = t_exact / len(ours), t_ivp / n_ivp
    print(
        f"{name:<28} {len(ours):>6} switchings in {t_exact:7.3f} s "
        f"({1e3 * per_ours:6.3f} ms each); solve_ivp Radau {1e3 * per_ivp:8.2f} ms each; "
        f"ratio {per_ivp / per_ours:7.1f}x; max |dt_switch| over {n_ivp}: {dev:.1e}"
    )
    return t_exact, len(ours), per_ivp / per_ours


def issue_cases():
    s = control.tf("s")
    pade = control.tf(*control.pade(0.5, 7)) / (s + 1)
    t, resp = best_of(lambda: simulate(pade, Relay(1.0, 0.1), r=1.0, t_end=20.0), 1)
    print(f"{'Pade(0.5, 7)/(s + 1), relay':<28} {len(resp.events):>6} switchings in {t:7.3f} s")
    four = control.tf([2e4], [1.0]) / ((s + 1) * (s + 10) * (s + 100) * (s + 1000))
    t, resp = best_of(lambda: simulate(four, Relay(1.0, 0.01), r=1.0, t_end=1.0), 1)
    print(f"{'poles 1..1000, t_end = 1':<28} {len(resp.events):>6} switchings in {t:7.3f} s")


def main() -> dict:
    """Print the table; return the headline figures for benchmarks/run_all.py."""
    print(__doc__.splitlines()[0])
    print(f"order {POLES.size}, poles {POLES[0]:g} .. {POLES[-1]:g} rad/s, relay {RELAY}")
    t_c, n_c, x_c = run("cascade (well scaled)", spread_cascade())
    t_t, n_t, x_t = run("transfer function (companion)", spread_tf())
    issue_cases()
    return {
        f"cascade s for {n_c} switchings": t_c,
        "cascade x(Radau) per switching": x_c,
        f"companion s for {n_t} switchings": t_t,
        "companion x(Radau) per switching": x_t,
    }


if __name__ == "__main__":
    main()
