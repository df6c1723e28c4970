"""The book's one table renderer."""

import pytest

from nlservo.report import html_table


def test_columns_order_escaping_and_caption():
    rows = [{"a": 1, "b": "<x>"}, {"a": 2.5, "b": "y & z"}]
    out = html_table(rows, ["b", "a"], caption="T < 1")
    assert out.startswith(
        '<div class="nls-table-wrap"><table class="nls-table"><caption>T &lt; 1</caption>'
        '<thead><tr><th>b</th><th class="num">a</th></tr></thead>'
    )
    assert '<tr><td>&lt;x&gt;</td><td class="num">1</td></tr>' in out
    assert '<tr><td>y &amp; z</td><td class="num">2.5</td></tr>' in out
    assert html_table(rows) == html_table(rows, ["a", "b"])


def test_numeric_strings_headers_and_wrap():
    rows = [{"s": ".0170", "p": "-0.5%", "t": "long text", "n": float("nan")}]
    out = html_table(rows, headers={"s": "S1/σ"}, wrap=["t"])
    assert '<th class="num">S1/σ</th>' in out
    assert '<td class="num">.0170</td>' in out and '<td class="num">-0.5%</td>' in out
    assert '<td class="wrap">long text</td>' in out
    assert '<td class="num"></td>' in out  # NaN shows empty, column still numeric
    with pytest.raises(ValueError, match="headers names columns not in the table"):
        html_table(rows, headers={"x": "X"})
    with pytest.raises(ValueError, match="wrap names columns"):
        html_table(rows, wrap=["x"])


def test_booleans_are_not_numbers():
    out = html_table([{"ok": True}])
    assert "<th>ok</th>" in out and "<td>True</td>" in out


def test_empty_and_missing_column():
    assert html_table([]) == (
        '<div class="nls-table-wrap"><table class="nls-table">'
        "<thead><tr></tr></thead><tbody></tbody></table></div>"
    )
    with pytest.raises(ValueError, match=r"rows\[1\] lacks the columns \['b'\]"):
        html_table([{"a": 1, "b": 2}, {"a": 3}])


def test_link_cells():
    from nlservo.report import Link

    out = html_table([{"where": Link("III <C>", "hopkins3#claim-4"), "doc": Link("x", "errata")}])
    assert '<td><a href="hopkins3.html#claim-4">III &lt;C&gt;</a></td>' in out
    assert '<a href="errata.html">x</a>' in out


def test_code_cells():
    from nlservo.report import Code

    out = html_table([{"f": Code("$$x < 1$$")}])
    assert "<td><code>$$x &lt; 1$$</code></td>" in out
