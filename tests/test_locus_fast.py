"""The batched fast paths of the locus functions against one-at-a-time and independent paths."""

import control
import numpy as np

import nlservo as nl
from nlservo import _locus

G2 = control.tf([-1.0, 1.0], [1.0, 2.0, 1.0])  # Ito's (1 - sT)/(1 + sT)^2: closed forms


def test_dead_zone_relations_batched_scan_equals_one_pair_at_a_time(monkeypatch):
    # the scan of Im A for many pairs at once (closed forms, in blocks) must give each pair
    # exactly what a call with that pair alone gives; blocks of 4 make 7 pairs span two blocks
    monkeypatch.setattr(_locus, "_SCAN_BLOCK", 4)
    rng = np.random.default_rng(7)
    b1 = rng.uniform(0.15, 1.5, 7)
    b2 = np.minimum(rng.uniform(0.15, 1.5, 7), np.pi - b1 - 0.05)
    lam, d, r = nl.dead_zone_relations(G2, b1, b2)
    for i in range(7):
        one = [float(v) for v in nl.dead_zone_relations(G2, b1[i], b2[i])]
        assert [lam[i], d[i], r[i]] == one, i
    # the shape of the angles is kept (a 2-d array of them)
    lam2, _, _ = nl.dead_zone_relations(G2, b1[:6].reshape(2, 3), b2[:6].reshape(2, 3))
    assert lam2.shape == (2, 3) and np.array_equal(lam2.ravel(), lam[:6])


def test_dead_zone_relations_closed_forms_against_matrix_exponentials():
    # an independent evaluation of the kernels (periodic response by matrix exponentials)
    bs = np.linspace(0.2, 1.5, 3)
    closed = nl.dead_zone_relations(G2, bs, 0.8 * bs)
    expm = nl.dead_zone_relations(G2, bs, 0.8 * bs, method="expm")
    for a, b in zip(closed, expm, strict=True):
        assert np.max(np.abs(a - b)) < 1e-9
