"""The browser check (tools/check_book.py) catches what it claims to catch.

A small site is generated with one planted regression per page; each must be reported, and the
clean pages must pass. Needs Debian's chromium and the playwright package (test extra).
"""

import importlib.util
import sys
from pathlib import Path

import pytest

# The planted site is checked once, in one browser, by one worker (the module fixture).
pytestmark = pytest.mark.xdist_group("check_book")

TOOL = Path(__file__).resolve().parents[1] / "tools" / "check_book.py"
spec = importlib.util.spec_from_file_location("check_book", TOOL)
check_book = importlib.util.module_from_spec(spec)
sys.modules["check_book"] = check_book
spec.loader.exec_module(check_book)

pytest.importorskip("playwright", reason="playwright (the test extra) is not installed")
if check_book.find_chromium() is None:
    pytest.skip(
        "chromium is not installed (apt-get install -y chromium): the browser check cannot run",
        allow_module_level=True,
    )

# 1x1 PNG
PNG = bytes.fromhex(
    "89504e470d0a1a0a0000000d4948445200000001000000010806000000"
    "1f15c4890000000d49444154789c6360000002000100e221bc330000000049454e44ae426082"
)


def page(body: str, head: str = "") -> str:
    return (
        '<!DOCTYPE html><html><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f'<link rel="icon" href="data:,">{head}</head>'
        f'<body><main><article class="bd-article">{body}</article></main></body></html>'
    )


FIGURE = (
    '<figure id="fig-1"><div class="cell_output"><img src="_images/plot.png" alt="a step response">'
    "</div><figcaption><p>Figure 1: the step response.</p></figcaption></figure>"
)

SITE = {
    # clean
    "index": page(
        '<h1 id="top">Book</h1><p>See <a href="chapter_ok.html#result">the result</a>.</p>'
    ),
    "chapter_ok": page(
        '<h1>A chapter</h1><p id="result">The overshoot is 0.05 for <code>dropout_for_overshoot</code>.</p>'
        + FIGURE
        + '<div class="cell"><div class="cell_input"><pre>d = dropout(plant)</pre></div></div>'
        + "<p>"
        + "Prose. " * 400
        + "</p>"
    ),
    # planted regressions, one per page
    "raw_tex": page(r"<p>The model $\ddot e + 2\zeta\dot e = -u$ holds; so does \frac{1}{2}.</p>"),
    "broken_image": page('<p>Below.</p><img src="_images/missing.png" alt="gone">'),
    "wide_body": page('<p>Fine.</p><div style="width: 900px">a very wide block</div>'),
    "console_error": page("<p>Hello.</p><script>console.error('boom from the page')</script>"),
    "external_request": page(
        '<p>Hello.</p><img src="http://198.51.100.7/tracker.png" alt="external">'
    ),
    "broken_anchor": page('<p><a href="index.html#no-such-section">a dead anchor</a></p>'),
    "broken_link": page('<p><a href="no_such_page.html">a dead link</a></p>'),
    "pipe_text": page("<p>| amplifier | A0 | gain |</p><p>|---|---|---|</p>"),
    "math_error": page(
        '<p>Math: <mjx-merror data-mjx-error="Missing close brace">x</mjx-merror></p>'
    ),
    "chapter_nofig": page("<h1>A chapter</h1><p>No figure here.</p>"),
    "chapter_nocaption": page(
        '<h1>A chapter</h1><div class="cell_output"><img src="_images/plot.png" alt="x"></div>'
    ),
    "chapter_code_wall": page(
        "<h1>A chapter</h1>"
        + FIGURE
        + '<div class="cell"><div class="cell_input"><pre>'
        + "x = 1\n" * 200
        + "</pre></div></div><p>Short.</p>"
    ),
}
# A page the check does not know (neither a chapter nor another page): reported as such. It is
# planted in the same site, so the one browser of the module fixture checks it too.
UNCLASSIFIED = {"mystery": page("<p>Hi.</p>")}
CHAPTERS = ("chapter_ok", "chapter_nofig", "chapter_nocaption", "chapter_code_wall")
EXPECTED = {
    "raw_tex": "raw TeX in prose",
    "broken_image": "broken image",
    "wide_body": "scrolls sideways",
    "console_error": "console error",
    "external_request": "request(s) to other hosts",
    "broken_anchor": "no anchor #no-such-section",
    "broken_link": "no such file",
    "pipe_text": "pipe-table text",
    "math_error": "MathJax error",
    "chapter_nofig": "without figures",
    "chapter_nocaption": "without caption",
    "chapter_code_wall": "visible code is",
}


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    root = tmp_path_factory.mktemp("site")
    (root / "_images").mkdir()
    (root / "_images" / "plot.png").write_bytes(PNG)
    for name, html in (SITE | UNCLASSIFIED).items():
        (root / f"{name}.html").write_text(html)
    others = tuple(n for n in SITE if n not in CHAPTERS)
    reps = check_book.check_site(root, chapters=CHAPTERS, others=others, log=lambda s: None)
    return {r.name: r for r in reps}


def test_every_page_is_checked(reports):
    assert set(reports) == set(SITE) | set(UNCLASSIFIED)


@pytest.mark.parametrize("name", ["index", "chapter_ok"])
def test_clean_pages_pass(reports, name):
    assert reports[name].ok, check_book.format_report(reports[name])


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_planted_regression_is_reported(reports, name):
    rep = reports[name]
    assert not rep.ok, f"{name}: nothing reported"
    text = "\n".join(rep.failures)
    assert EXPECTED[name] in text, check_book.format_report(rep)


def test_only_the_planted_problem_is_reported(reports):
    # A planted regression does not drag unrelated failures along (the checks are specific).
    # One tab loads page after page: a page's problems do not leak into the next (the pages
    # are checked in name order, so broken_link follows broken_image's three failures).
    single = ("raw_tex", "pipe_text", "broken_anchor", "broken_link", "chapter_nofig",
              "chapter_nocaption", "chapter_code_wall", "console_error", "math_error")  # fmt: skip
    for name in single:
        assert len(reports[name].failures) == 1, check_book.format_report(reports[name])


def test_wide_body_is_caught_on_a_phone_only(reports):
    text = "\n".join(reports["wide_body"].failures)
    assert "[390 px]" in text and "[1280 px]" not in text


def test_unclassified_page_fails(reports):
    assert reports["index"].ok, check_book.format_report(reports["index"])
    assert reports["mystery"].kind == "unclassified"
    assert "neither a chapter" in reports["mystery"].failures[0]
