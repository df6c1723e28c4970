"""Tests for nlservo.data and the transcribed tables in data/."""

from __future__ import annotations

import csv
import math
import re
import shutil
from pathlib import Path

import frictionless
import numpy as np
import pytest

from nlservo import data
from nlservo.data import half_unit  # half a unit of the last printed digit

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "data" / "datapackage.json"

# Rows per system as printed (uncompensated, compensated, linear), Hopkins Tables 1-9.
SERIES_COUNTS = {
    1: (14, 14, 12),
    2: (13, 12, 12),
    3: (12, 12, 12),
    4: (18, 17, 13),
    5: (14, 16, 13),
    6: (14, 14, 12),
    7: (13, 13, 11),
    8: (12, 12, 10),
    9: (13, 12, 10),
}
ROW_COUNTS = {
    **{n: sum(c) for n, c in SERIES_COUNTS.items()},
    10: 9,
    11: 9,
    12: 9,
    13: 7,
    14: 7,
    15: 7,
    16: 6,
    17: 7,
    18: 6,
    19: 6,
    20: 7,
    21: 30,
}
SYSTEMS = ("uncompensated", "compensated", "linear")

# The keys other chapters rely on, with the values the theses quote.
QUOTED = {
    "h64.zeta_fig3": 0.8,
    "h64.saturation_level": 0.5,
    "h64.e0_fig3": 1.0,
    "h64.overshoot_limit": 0.05,
    "h64.timing_mark_fig3": 0.4,
    "h64.timing_mark_analog": 0.5,
    "h64.a_to_overshoot_time": 3.8,
    "h64.scaling_e0": 0.8,
    "h64.scaling_dropout_e": -0.5,
    "h64.scaling_dropout_edot": 0.285,
    "h64.scaling_dropout_time": 1.6,
    "h64.scaling_traj3_time": 0.85,
    "h64.scaling_ratio": 0.659,
    "h64.scaling_time_shift": 0.75,
    "h64.dropout_zeta08": 0.14,
    "h64.dropout_zeta10": 0.055,
    "h64.dropout_zeta05": 0.215,
    "h64.settling_band": 0.05,
    "h64.third_order_gain": 0.56,
    "h64.third_order_pole1": 1.2,
    "h64.third_order_pole2": 2.1,
    "h64.third_order_dropout_low": 0.1,
    "h64.third_order_dropout_chosen": 0.125,
    "h64.third_order_dropout_high": 0.175,
    "h64.random_S1": 0.12,
    "h64.random_S2": 0.5,
    "h64.keq_operating": 0.6,
    "h64.zeta_least_error": 1.3,
    "h64.sigma_vertical": 0.707,
    "i65.hysteresis_drift": 0.10,
    "i65.drift_amplitude_low": 1.0,
    "i65.drift_amplitude_high": 5.0,
    "i65.saturation_error_max": 0.05,
    "i65.backlash_frequency_factor": 0.01,
    "i65.noise_rms_volts": 1.05,
    "i65.noise_low_hz": 16,
    "i65.noise_high_hz": 32000,
    "i65.hum_hz": 60,
    "i65.bandpass_center_hz": 80,
    "i65.usa3_gain": 1e8,
    "i65.usa3_gain_freq_hz": 0.01,
    "i65.usa3_unity_hz": 1e6,
    "i65.limiter_test_hz": 200,
    "i65.k2w_rise_time_s": 2e-6,
    "i65.vga_a_high_min": 1,
    "i65.vga_a_high_max": 10,
    "i65.vga_a_low_min": 0.1,
    "i65.vga_a_low_max": 1,
    "i65.amp6_gain_min": 0.1667,
    "i65.amp6_gain_max": 6,
    "i65.heater_volts": 6.3,
    "i65.output_limit_k2w_volts": 50,
    "i65.output_limit_k2xa_volts": 100,
}


def errata_cells() -> set[tuple[str, int, str]]:
    return {(r["table"], r["row"], r["column"]) for r in data.load_errata().rows()}


def h(n: int) -> data.Table:
    return data.load_table("hopkins1964", n)


# --------------------------------------------------------------------------- package
def test_frictionless_validates_package():
    report = frictionless.validate(str(PACKAGE))
    assert report.valid, report.flatten(["rowNumber", "fieldName", "type", "note"])


def test_every_resource_loads_and_has_documented_fields():
    pkg = data._package()
    for res in pkg["resources"]:
        t = data.load_resource(res["name"])
        assert t.columns == tuple(f["name"] for f in res["schema"]["fields"])
        for f in res["schema"]["fields"]:
            assert f.get("description"), (res["name"], f["name"])
        if "table_number" in res:
            for key in ("thesis", "caption", "parameters", "ocr_decisions", "source"):
                assert key in res, (res["name"], key)
            assert res["thesis"] in data.THESES
            assert res["ocr_decisions"], res["name"]


def test_list_tables():
    tabs = data.list_tables()
    assert tabs == [("hopkins1964", n) for n in range(1, 22)] + [("ito1965", 1), ("ito1965", 2)]


@pytest.mark.parametrize("n", sorted(ROW_COUNTS))
def test_row_counts(n):
    assert len(h(n)) == ROW_COUNTS[n]


def test_ito_row_counts():
    t1 = data.load_table("ito1965", 1)
    assert len(t1) == 16
    assert len(t1.where(amplifier="K2-W")) == len(t1.where(amplifier="K2-XA")) == 8
    assert len(data.load_table("ito1965", 2)) == 17


# --------------------------------------------------------------------------- Tables 1-9
@pytest.mark.parametrize("n", range(1, 10))
def test_series_counts_order_and_start(n):
    t = h(n)
    assert t.printed("system") == tuple(
        s for s, c in zip(SYSTEMS, SERIES_COUNTS[n], strict=True) for _ in range(c)
    )
    for s in SYSTEMS:
        sel = t.where(system=s)
        T = sel.column("T")
        assert np.all(np.diff(T) > 0), (n, s, T)
        assert T[0] == 0.0
        assert sel.column("e_over_e0")[0] == 1.0


_CAPTION = re.compile(
    r"damping ratio (?:of )?([\d.]+), initial error of ([\d.]+) and dropout point of ([\d.]+)"
)


@pytest.mark.parametrize("n", range(1, 10))
def test_parameters_match_captions(n):
    meta = h(n).meta
    m = _CAPTION.search(meta["caption"])
    assert m, meta["caption"]
    zeta, e0, dropout = (float(x) for x in m.groups())
    p = meta["parameters"]
    assert (p["zeta"], p["e0"], p["dropout"]) == (zeta, e0, dropout)
    # the zeta groups of the thesis: 0.8 -> 0.14, 1.0 -> 0.055, 0.5 -> 0.215
    expected = {0.8: data.quoted("h64.dropout_zeta08"), 1.0: 0.055, 0.5: 0.215}
    assert dropout == expected[zeta]


@pytest.mark.parametrize("n", range(13, 21))
def test_tables_13_20_columns_match_the_parameters_s1_s2(n):
    """sigma * (S/sigma) printed = S of the caption, within the printed rounding."""
    t = h(n)
    p = t.meta["parameters"]
    listed = errata_cells()
    checked = 0
    for col, S in (("s1_over_sigma", p.get("S1")), ("s2_over_sigma", p.get("S2"))):
        if col not in t.columns:
            continue
        assert S is not None, (n, col)
        for row, (sig, cell) in enumerate(zip(t.column("sigma"), t.printed(col), strict=True), 1):
            if not cell or (t.name, row, col) in listed:
                continue
            assert abs(sig * float(cell) - S) <= sig * half_unit(cell) + 1e-12, (n, row, col)
            checked += 1
    for col, S in (("s2_squared_T", p.get("S2")), ("s2_squared_R", p.get("S2"))):
        if col in t.columns:
            for cell in t.printed(col):
                assert not cell or abs(float(cell) - S**2) <= half_unit(cell), (n, col, cell)
                checked += bool(cell)
    assert checked > 0 or n in (17, 19, 20), n  # 17, 19, 20 carry no S column


@pytest.mark.parametrize(
    ("n", "zeta", "dropout"), [(10, 0.8, 0.14), (11, 1.0, 0.055), (12, 0.5, 0.215)]
)
def test_tables_10_12_parameters_and_columns(n, zeta, dropout):
    t = h(n)
    assert set(t.column("zeta")) == {zeta}
    assert t.meta["parameters"]["zeta"] == zeta
    assert t.meta["parameters"]["dropout"] == dropout
    assert t.printed("system") == ("linear", "uncompensated", "compensated") * 3
    assert list(t.column("e0")) == [1.0] * 3 + [0.8] * 3 + [0.6] * 3
    assert t.meta["caption_reconstructed"] is (n == 11)


@pytest.mark.parametrize("n", [10, 11, 12])
def test_overshoot_percent_consistent_or_listed_in_errata(n):
    t = h(n)
    listed = errata_cells()
    for row, r in zip(t.row_numbers, t.rows(), strict=True):
        ok = abs(100 * r["overshoot"] / r["e0"] - r["overshoot_percent"]) <= 0.05
        assert ok or (t.name, row, "overshoot_percent") in listed, (n, r)


# --------------------------------------------------------------------------- Tables 13-21
@pytest.mark.parametrize("n", [13, 14, 15, 17])
def test_sigma_zero_row_is_blank(n):
    t = h(n)
    first = t.rows()[0]
    assert first["sigma"] == 0.0
    empty = [c for c in t.columns[1:] if t.printed(c)[0] == ""]
    expected_filled = {"sigma_z_over_sigma_sq", "keq"} if n == 17 else set()
    assert set(t.columns[1:]) - set(empty) == expected_filled


def test_nan_only_where_printed_empty():
    for thesis, n in data.list_tables():
        t = data.load_table(thesis, n)
        for f in t.meta["schema"]["fields"]:
            if f["type"] == "number":
                col = t.column(f["name"])
                assert np.array_equal(
                    np.isnan(col), np.array([p == "" for p in t.printed(f["name"])])
                )


def test_table20_equals_keq_of_tables_17_and_19():
    t20 = h(20)
    for s, ku, kc in zip(
        t20.column("sigma"),
        t20.column("keq_uncompensated"),
        t20.column("keq_compensated"),
        strict=True,
    ):
        assert h(17).where(sigma=s).column("keq")[0] == kc
        t19 = h(19).where(sigma=s)
        if s == 0:
            assert len(t19) == 0 and ku == 1.0
        else:
            assert t19.column("keq")[0] == ku


@pytest.mark.parametrize(
    ("a", "b", "cols"),
    [
        (13, 14, [("W", "W"), ("s1_over_sigma", "s1_over_sigma")]),
        (13, 15, [("Y", "Y"), ("s2_over_sigma", "s2_over_sigma")]),
        (13, 16, [("X", "X"), ("Z", "Z")]),
        (14, 15, [("m", "m"), ("R", "R")]),
        (14, 16, [("T", "T"), ("R", "R")]),
        (14, 17, [("T_bracket", "T_bracket")]),
        (15, 17, [("R_bracket", "R_bracket")]),
        (
            16,
            17,
            [
                ("T_s2_over_sigma_sq_X", "T_s2_over_sigma_sq_X"),
                ("R_s2_over_sigma_sq_Z", "R_s2_over_sigma_sq_Z"),
            ],
        ),
        (13, 18, [("Y", "B")]),
    ],
)
def test_cross_table_copies_agree_or_are_listed(a, b, cols):
    """A value copied between Hopkins' tables agrees, or one copy is in errata.csv."""
    listed = errata_cells()
    ta, tb = h(a), h(b)
    for s in tb.column("sigma"):
        if s == 0:
            continue
        ra, rb = ta.where(sigma=s), tb.where(sigma=s)
        for ca, cb in cols:
            va, vb = ra.column(ca)[0], rb.column(cb)[0]
            # a copy printed with fewer digits agrees if it is the other one rounded
            pa, pb = ra.printed(ca)[0], rb.printed(cb)[0]
            half = max(0.5 * 10.0 ** -len(p.partition(".")[2]) for p in (pa, pb))
            if abs(va - vb) > half + 1e-12:
                assert (ta.name, ra.row_numbers[0], ca) in listed or (
                    tb.name,
                    rb.row_numbers[0],
                    cb,
                ) in listed, (a, b, s, ca, va, vb)


def test_table21_layout():
    t = h(21)
    zetas = t.column("zeta")
    assert list(dict.fromkeys(zetas)) == [0.1, 0.5, 1.0, 1.3, math.inf]
    assert list(t.column("keq")[:6]) == [1.0, 0.8, 0.6, 0.4, 0.2, 0.0]
    assert np.all(t.where(zeta=math.inf).column("sigma_e") == 0.707)


def test_table18_column_a_is_negative():
    assert np.all(h(18).column("A") < 0)


# --------------------------------------------------------------------------- quoted, errata
def test_every_quoted_key_present_with_its_value():
    q = data.load_quoted()
    for key, value in QUOTED.items():
        assert key in q, key
        assert q[key].value == pytest.approx(value, rel=1e-12), key
        assert q[key].quote and q[key].location
        assert q[key].thesis == ("hopkins1964" if key.startswith("h64.") else "ito1965")
    assert "1/6" in q["i65.amp6_gain_min"].quote


def test_errata_rows_name_existing_cells():
    e = data.load_errata()
    assert len(e) > 0
    names = {r["name"] for r in data._package()["resources"]}
    for r in e.rows():
        assert r["table"] in names, r
        t = data.load_resource(r["table"])
        assert r["column"] in t.columns, r
        assert 1 <= r["row"] <= len(t), r
        assert t.printed(r["column"])[r["row"] - 1] == r["printed"], r
        assert r["likely"] != r["printed"] and r["evidence"], r


def test_equation_errata_name_chapters_and_existing_tests():
    e = data.load_equation_errata()
    assert len(e) > 0
    chapters = {p.stem for p in (ROOT / "book").glob("*.ipynb")}
    toc = (ROOT / "book" / "_toc.yml").read_text()
    seen = set()
    for r in e.rows():
        assert (r["thesis"], r["location"]) not in seen, r
        seen.add((r["thesis"], r["location"]))
        assert r["found_in"] in chapters and r["found_in"] in toc, r
        assert r["likely"] != r["printed"] and r["evidence"].strip(), r
        path, _, name = r["checked_by"].partition("::")
        assert re.fullmatch(r"tests/(\w+/)?test_\w+\.py", path) and name, r
        assert re.search(rf"^def {re.escape(name)}\(", (ROOT / path).read_text(), re.M), r


def test_equation_errata_found_in_the_chapters_are_listed():
    locations = {(r["thesis"], r["location"]) for r in data.load_equation_errata().rows()}
    for key in [("ito1965", "Eq. 161"), ("ito1965", "Eq. 176"), ("ito1965", "Eq. 183"),
                ("hopkins1964", "Eq. 12")]:  # fmt: skip
        assert key in locations


def test_errata_mentioned_in_brief_are_listed():
    listed = errata_cells()
    for n, col, eq in [
        (6, "e_over_e0", {"system": "uncompensated", "T": 6.15}),
        (9, "e_over_e0", {"system": "compensated", "T": 1.2}),
        (7, "e_over_e0", {"system": "linear", "T": 1.2}),
        (14, "minus_s1_over_sigma_U", {"sigma": 1.25}),
        (19, "half_sigma_z_over_sigma_sq", {"sigma": 1.5}),
    ]:
        assert (f"hopkins1964-table{n:02d}", h(n).index(**eq), col) in listed


# --------------------------------------------------------------------------- API
def test_table_api():
    t = h(1)
    assert isinstance(t.meta["schema"], dict)
    comp = t.where(system="compensated")
    assert len(comp) == 14 and comp.row_numbers[0] == 15
    assert comp.printed("T")[-3:] == ("4.11", "4.5", "5.1")
    assert t.rows()[0] == {"system": "uncompensated", "T": 0.0, "e_over_e0": 1.0}
    assert t.to_markdown().splitlines()[0] == "| system | T | e_over_e0 |"
    assert "<caption>Table 1." in t._repr_html_()
    assert t.index(system="linear", T=4.6) == 40
    with pytest.raises(ValueError, match="matches 3 rows"):
        t.index(T=0)
    with pytest.raises(ValueError, match="is text"):
        t.column("system")
    with pytest.raises(ValueError, match="column must be one of"):
        t.printed("nope")


def test_bad_arguments_name_allowed_values():
    with pytest.raises(ValueError, match=r"thesis must be one of \['hopkins1964', 'ito1965'\]"):
        data.load_table("hopkins1963", 1)
    with pytest.raises(ValueError, match="number must be one of"):
        data.load_table("hopkins1964", 0)
    with pytest.raises(ValueError, match=r"number must be one of \[1, 2\]"):
        data.load_table("ito1965", 3)
    with pytest.raises(ValueError, match="number must be one of"):
        data.load_table("hopkins1964", 1.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="key must be one of"):
        data.load_quoted("h64.nope")
    with pytest.raises(ValueError, match="name must be one of"):
        data.load_resource("table99")


# --------------------------------------------------------------------------- corruption
@pytest.fixture
def data_copy(tmp_path, monkeypatch):
    dst = tmp_path / "data"
    shutil.copytree(ROOT / "data", dst)
    monkeypatch.setenv("NLSERVO_DATA", str(dst))
    return dst


def _validate_resource(root: Path, name: str):
    """frictionless on the one corrupted table of the package (the whole package's validity is
    test_frictionless_validates_package's; a table alone is a fifth of the CPU)."""
    return frictionless.validate(str(root / "datapackage.json"), resource_name=name)


def _rewrite(path: Path, edit) -> None:
    with open(path, encoding="utf-8", newline="") as fh:
        rows = list(csv.reader(fh))
    rows = edit(rows)
    with open(path, "w", encoding="utf-8", newline="") as fh:
        csv.writer(fh, lineterminator="\n").writerows(rows)


def test_env_override_is_used(data_copy):
    assert data.data_dir() == data_copy.resolve()
    assert len(h(1)) == ROW_COUNTS[1]


def test_env_override_missing_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("NLSERVO_DATA", str(tmp_path / "nowhere"))
    with pytest.raises(FileNotFoundError, match="NLSERVO_DATA"):
        data.load_table("hopkins1964", 1)


@pytest.mark.parametrize("bad", ["0.9x", "abc", "nan", "1,00"])
def test_non_numeric_cell_is_detected(data_copy, bad):
    path = data_copy / "hopkins1964" / "table05.csv"

    def edit(rows):
        rows[3][2] = bad  # data row 3, column e_over_e0
        return rows

    _rewrite(path, edit)
    with pytest.raises(ValueError, match=r"table05\.csv, row 3 \(line 4\), column 'e_over_e0'"):
        data.load_table("hopkins1964", 5)
    if bad != "nan":  # frictionless itself reads "nan" as a number; our loader does not
        report = _validate_resource(data_copy, "hopkins1964-table05")
        assert not report.valid
        assert "type-error" in [e[0] for e in report.flatten(["type"])]


def test_dropped_row_is_detected(data_copy):
    path = data_copy / "hopkins1964" / "table19.csv"
    _rewrite(path, lambda rows: rows[:3] + rows[4:])
    with pytest.raises(ValueError, match=r"table19\.csv: 5 data rows, .*stats\.rows says 6"):
        data.load_table("hopkins1964", 19)
    report = _validate_resource(data_copy, "hopkins1964-table19")
    assert not report.valid
    assert "row-count" in [e[0] for e in report.flatten(["type"])]


def test_missing_required_and_wrong_enum_detected(data_copy):
    path = data_copy / "hopkins1964" / "table02.csv"

    def edit(rows):
        rows[1][1] = ""
        return rows

    _rewrite(path, edit)
    with pytest.raises(ValueError, match="row 1 .* column 'T': empty cell in a required column"):
        data.load_table("hopkins1964", 2)

    def edit2(rows):
        rows[1][1] = "0"
        rows[1][0] = "optimal"
        return rows

    _rewrite(path, edit2)
    with pytest.raises(ValueError, match="'optimal' is not one of"):
        data.load_table("hopkins1964", 2)


def test_wrong_header_detected(data_copy):
    path = data_copy / "hopkins1964" / "table20.csv"

    def edit(rows):
        rows[0][1] = "keq_u"
        return rows

    _rewrite(path, edit)
    with pytest.raises(ValueError, match="header .* differs from schema"):
        data.load_table("hopkins1964", 20)
