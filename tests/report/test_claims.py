"""The claims registry: every key is a row of data/claims.csv; results round-trip."""

import pytest

from nlservo import data
from nlservo.report import Verdict, compare, load_claim_results, record_claim


def test_record_and_load(tmp_path, monkeypatch):
    monkeypatch.setenv("NLSERVO_CLAIMS_DIR", str(tmp_path))
    r = record_claim("h64.IIA.dropout", compare(0.14, 0.1494, 0.01), section="x#y", note="n")
    assert (tmp_path / "h64.IIA.dropout.json").exists()
    back = load_claim_results()
    assert back == {"h64.IIA.dropout": r}
    assert back["h64.IIA.dropout"].verdict is Verdict.CONFIRMED
    assert r.thesis_value == "0.14" and r.recomputed == "0.1494" and r.tolerance == "0.01"


def test_without_directory_nothing_is_written(tmp_path, monkeypatch):
    monkeypatch.delenv("NLSERVO_CLAIMS_DIR", raising=False)
    monkeypatch.chdir(tmp_path)
    record_claim(
        "h64.IIA.dropout",
        Verdict.PARTLY,
        section="a#b",
        thesis_value="",
        recomputed="",
        tolerance="",
        deviation="",
    )
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match="directory must be given"):
        load_claim_results()


def test_rejects():
    with pytest.raises(ValueError, match="claim key of data/claims.csv"):
        record_claim("nope", Verdict.CONFIRMED, section="a#b")
    with pytest.raises(ValueError, match="section must name"):
        record_claim("h64.IIA.dropout", compare(1, 1, 1), section="")
    with pytest.raises(ValueError, match="must be given with a bare verdict"):
        record_claim("h64.IIA.dropout", Verdict.CONFIRMED, section="a#b")


def test_bad_file(tmp_path):
    (tmp_path / "x.json").write_text('{"key": "x"}')
    with pytest.raises(ValueError, match="is not a recorded claim"):
        load_claim_results(tmp_path)


def test_claims_csv_keys_name_their_thesis_and_an_existing_chapter():
    from pathlib import Path

    book = Path(data.data_dir()).parent / "book"
    for row in data.load_claims().rows():
        prefix = {"hopkins1964": "h64.", "ito1965": "i65."}[row["thesis"]]
        assert row["key"].startswith(prefix), row["key"]
        assert (book / f"{row['chapter']}.ipynb").exists(), row["chapter"]


def test_plain_quote_leaves_no_tex():
    from nlservo.report import plain_quote

    for row in data.load_claims().rows():
        if "$$" in row["quote"]:  # an equation: shown as code
            with pytest.raises(ValueError, match="display equation"):
                plain_quote(row["quote"])
            continue
        q = plain_quote(row["quote"])
        assert "$" not in q and "\\" not in q, row["key"]
    assert (
        plain_quote("If a value of $K_{eq} = 0.6$ (the value)")
        == "If a value of K_eq = 0.6 (the value)"
    )
