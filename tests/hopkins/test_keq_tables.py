"""Hopkins' Tables 13-21 (K_eq, Section V) cell by cell: the known slips and their effect."""

import pytest

from nlservo import HysteresisLimiter, Saturation, keq
from nlservo.hopkins import check_keq_tables

S1, S2 = 0.12, 0.5  # dropout and saturation level of Section V
HL = HysteresisLimiter(S2, S1)
SAT = Saturation(S2)


def test_table_check_finds_the_known_slips():
    chk = check_keq_tables(HL)
    slips = {(c.table, c.sigma, c.column) for c in chk.slips() if c.table != 21}
    for key in [
        (13, 1.5, "Z"),  # 0.4695 for 0.3695
        (13, 1.5, "X"),  # 0.4867 for 0.4681
        (19, 0.75, "half_sigma_z_over_sigma_sq"),  # 0.1371 for 0.1471
        (17, 1.0, "keq"),  # sqrt(0.201016) = 0.448, printed 0.450
        (14, 0.25, "R"),
    ]:
        assert key in slips
    # Table 16's Z = 0.3085 at sigma = 1 is right although Table 13 prints 0.3058
    assert chk.cell(16, 1.0, "Z").status == "agrees"
    # the effect of the addition slip on the uncompensated K_eq: 0.542 -> 0.523
    eff = chk.keq_effect(chk.cell(19, 0.75, "half_sigma_z_over_sigma_sq"))
    assert eff["uncompensated"] == pytest.approx(-0.0188, abs=2e-4)
    # with every slip repaired the thesis' own arithmetic reproduces the exact K_eq
    for s, (unc, comp) in chk.repaired_keq().items():
        if s > 0:
            # (0.72 at sigma = 0.5 is printed with two decimals: half a unit is 0.005)
            tol_u = 0.005 if s == 0.5 else 0.0015
            assert abs(comp - keq(HL, s)) < 0.0015
            assert abs(unc - keq(SAT, s)) < tol_u
    with pytest.raises(ValueError, match="element"):
        check_keq_tables(SAT)
