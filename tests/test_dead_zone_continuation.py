"""The continuation in r of the dead-zone relay's four-switching cycles: giving up early on a
branch that ends (a fold, or a period growing without bound) short of the requested r gives the
same outcome as the plain step halving, on every candidate branch."""

import control
import numpy as np
import pytest

from nlservo import Relay, _oscillation
from nlservo._lti import as_state_space
from nlservo._oscillation import _continue_in_r, _Cycle

G_NMP = control.tf([-1.0, 1.0], [1.0, 2.0, 1.0])
G_NMP3 = control.tf([-0.5, 1.0], [1.0, 3.0, 3.0, 1.0])

# dead zones and biases around both kinds of branch end of G_NMP: the narrow-pulse branch's
# period diverging at r = delta (delta = 0.2), folds at r ~ 0.078 and ~ 0.170 (delta = 0.3),
# targets short of and beyond the ends, and a negative r (the narrow-pulse branch at
# delta = 0.2 and r = 0.3: test_early_end_fires); on G_NMP3, a step that fails
# on a branch that goes on (the halving then reaches r: the early end must not fire there)
CASES = [
    (G_NMP, 0.2, 0.199),
    (G_NMP, 0.2, -0.45),
    (G_NMP, 0.3, 0.075),
    (G_NMP, 0.3, 0.3),
    (G_NMP3, 0.05, 0.6),
]


@pytest.mark.parametrize(("plant", "deadzone", "r"), CASES)
def test_early_end_matches_halving(monkeypatch, plant, deadzone, r):
    """Every branch the locus continues: the same verdict (None or a cycle) with and without
    the early end; a cycle is the same cycle; the early end never costs more Newton solves."""
    calls = {"n": 0}
    solve = _Cycle.solve

    def counting_solve(self, *a, **k):
        calls["n"] += 1
        return solve(self, *a, **k)

    monkeypatch.setattr(_Cycle, "solve", counting_solve)
    outcomes = []

    def both(ss, element, branches, cyc, x0, taus, r_target, detect_end=True):
        res = {}
        for flag in (False, True):
            calls["n"] = 0
            res[flag] = (
                _continue_in_r(ss, element, branches, cyc, x0, taus, r_target, flag),
                calls["n"],
            )
        outcomes.append(res)
        return res[True][0]

    monkeypatch.setattr(_oscillation, "_continue_in_r", both)
    _oscillation.oscillations(plant, Relay(1.0, deadzone=deadzone), r=r)
    assert outcomes, "no four-switching candidate was continued"
    for res in outcomes:
        (old, n_old), (new, n_new) = res[False], res[True]
        assert (old is None) == (new is None)
        assert n_new <= n_old
        if old is not None:
            assert new[0].r == old[0].r == r
            np.testing.assert_allclose(new[1], old[1], rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(new[2], old[2], rtol=1e-12)


def test_early_end_fires(monkeypatch):
    """The early end does fire on a branch that ends (the narrow-pulse branch at delta = 0.2
    ends at r = 0.2), and the halving reaches the same verdict with many more solves."""
    el = Relay(1.0, deadzone=0.2)
    ss = as_state_space(G_NMP)
    branches = ["plus", "off", "minus", "off"]
    # the narrow-pulse symmetric cycle at r = 0, from rounded intervals
    cyc = _Cycle(ss, el, 0.0, branches)
    taus = np.array([1.011515, 2.798694, 1.011515, 2.798694])
    x0, taus = cyc.solve(cyc.periodic_guess(taus), taus)
    assert cyc.validate(x0, taus)  # the lower branch: a periodic solution, not a motion
    calls = {"n": 0}
    solve = _Cycle.solve

    def counting_solve(self, *a, **k):
        calls["n"] += 1
        return solve(self, *a, **k)

    monkeypatch.setattr(_Cycle, "solve", counting_solve)
    counts = {}
    for flag in (False, True):
        calls["n"] = 0
        assert _continue_in_r(ss, el, branches, cyc, x0, taus, 0.3, flag) is None
        counts[flag] = calls["n"]
    assert counts[True] < counts[False] / 2
