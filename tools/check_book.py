"""Open every page of the built book in headless Chromium, as a reader would, and judge it.

``make check-book`` runs this on ``book/_build/html``. The pages are served on a loopback port
picked here (a ``http.server`` in a thread, stopped at the end); Debian's ``chromium`` is driven
through playwright by ``executable_path`` (no browser download). Every page is loaded at 1280 px
and at 390 px (a phone). A page fails on

* raw TeX in rendered prose (``$``, ``\\frac``, ``\\zeta``, ``^{``... outside MathJax's output),
* a MathJax error node,
* pipe-table text (``| a | b |`` or ``|---|`` in prose),
* a broken image,
* a chapter page without figures, or a figure without a caption,
* a console error or an uncaught exception,
* a request to any host but the book's own (it is blocked, and reported),
* a local resource that does not load (HTTP status >= 400),
* a page that scrolls sideways (at either width),
* a broken internal link or anchor,
* visible code taller than 20 % of a chapter page at 1280 px.

It also reports, without failing, visible code lines wider than their cell and figures whose alt
text is a file name. Exit status: 0 if every page passes, 1 if any fails, 2 if it cannot run.
"""

from __future__ import annotations

import argparse
import functools
import html.parser
import http.server
import json
import os
import re
import shutil
import sys
import threading
import time
import urllib.parse
from dataclasses import asdict, dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HTML = ROOT / "book" / "_build" / "html"

# The chapters: one per thesis section. Each must show figures; the code budget applies to them.
CHAPTERS = (
    "hopkins2a_phase_plane",
    "hopkins2b_analog_study",
    "hopkins3_quasi_optimal",
    "hopkins4_third_order",
    "hopkins5_random_inputs",
    "ito1_hardware",
    "ito2_locus",
    "ito2_dead_zone",
    "ito2_saturation",
    "beyond_backlash",
)
# Every other page of the book (front and back matter, tables, the verdicts page).
OTHER_PAGES = (
    "intro",
    "notation",
    "claims",
    "data_tables",
    "errata",
    "glossary",
    "references",
)
# Folders of other pages (the API reference).
OTHER_FOLDERS = ("api/",)
# Pages Sphinx generates; checked for errors, requests, links and width, not for content.
GENERATED = ("genindex", "search", "py-modindex")

VIEWPORTS = {"1280": (1280, 900), "390": (390, 844)}
CODE_BUDGET = 0.20  # visible code / page height at 1280 px, chapter pages
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-default-apps",
    "--disable-extensions",
]
INSTALL_HINT = (
    "Chromium is needed for `make check-book`. Install Debian's package (as root):\n"
    "    apt-get update && apt-get install -y chromium\n"
    "or point NLSERVO_CHROMIUM at a Chromium/Chrome executable."
)

# Text nodes of the article outside MathJax output, code, and scripts: what a reader reads as prose.
# Returns them with the tag of their parent, for the report.
_PROSE_JS = r"""
() => {
  const root = document.querySelector('article.bd-article') || document.querySelector('main')
    || document.body;
  const skip = 'mjx-container, mjx-assistive-mml, script, style, noscript, code, pre, kbd, samp, '
    + 'textarea, .highlight, .cell_input, .MathJax, svg';
  const out = [];
  const walker = document.createTreeWalker(root, NodeFilter.SHOW_TEXT);
  let node;
  while ((node = walker.nextNode())) {
    const el = node.parentElement;
    if (!el || el.closest(skip)) continue;
    const t = node.textContent;
    if (t.trim()) out.push(t);
  }
  // Block-level text, so a pipe table split over text nodes is seen as lines.
  const blocks = [];
  for (const el of root.querySelectorAll('p, li, td, th, dd, dt, figcaption, caption, h1, h2, h3, h4, h5, h6, div.output.text_markdown')) {
    if (el.closest(skip)) continue;
    blocks.push(el.innerText);
  }
  return {nodes: out, blocks: blocks};
}
"""

# The page is ready: every image loaded (none lazily) and MathJax's first typeset finished.
_READY_JS = r"""
async () => {
  await Promise.all([...document.images].map(i => {
    i.loading = 'eager';
    return i.complete ? null : new Promise(r => { i.onload = i.onerror = r; setTimeout(r, 10000); });
  }));
  if (document.querySelector('script[src*="mathjax" i], script[src*="tex-" i]')) {
    for (let t = 0; t < 300 && !(window.MathJax && MathJax.startup && MathJax.startup.promise); t++)
      await new Promise(r => setTimeout(r, 100));
    if (window.MathJax && MathJax.startup && MathJax.startup.promise) await MathJax.startup.promise;
  }
}
"""

_PAGE_JS = r"""
async (opts) => {
  // after a resize: let layout (and MathJax's reflow) settle for two frames
  await new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)));
  const doc = document.documentElement;
  const article = document.querySelector('article.bd-article') || document.querySelector('main')
    || document.body;
  const res = {};
  // MathJax errors
  res.mathErrors = [...document.querySelectorAll('mjx-merror, [data-mjx-error], .MathJax_Error')]
    .map(e => (e.getAttribute('data-mjx-error') || e.textContent || '').slice(0, 120));
  // images
  const imgs = [...document.images];
  res.brokenImages = imgs.filter(i => !(i.complete && i.naturalWidth > 0))
    .map(i => i.getAttribute('src'));
  // plots: images in cell outputs or figures of the article
  const plots = [...article.querySelectorAll('.cell_output img, figure img, div.figure img')];
  res.figures = plots.length;
  res.uncaptioned = plots.filter(i => {
    const f = i.closest('figure, div.figure');
    const cap = f && f.querySelector('figcaption, p.caption');
    return !(cap && cap.textContent.trim());
  }).map(i => i.getAttribute('alt') || i.getAttribute('src'));
  res.fileAlt = plots.filter(i => /\.(png|svg|jpe?g)$|^_?build|^\.\.\//i.test(i.getAttribute('alt') || ''))
    .map(i => i.getAttribute('alt'));
  // sideways scrolling of the page itself, and what sticks out
  const vw = doc.clientWidth;
  res.scrollWidth = Math.max(doc.scrollWidth, document.body ? document.body.scrollWidth : 0);
  res.clientWidth = vw;
  res.wide = [];
  if (res.scrollWidth > vw + 1) {
    // inside a box that scrolls or clips, or in a fixed drawer: does not widen the page
    const scrolls = el => {
      if (getComputedStyle(el).position === 'fixed') return true;
      for (let a = el.parentElement; a && a !== document.body; a = a.parentElement) {
        const cs = getComputedStyle(a);
        const ox = cs.overflowX;
        if (ox === 'auto' || ox === 'scroll' || ox === 'hidden' || ox === 'clip') return true;
        if (cs.position === 'fixed') return true;
      }
      return false;
    };
    for (const el of document.body.querySelectorAll('*')) {
      const r = el.getBoundingClientRect();
      if (r.width === 0 || r.right <= vw + 1 || scrolls(el)) continue;
      // report the outermost culprit only
      const p = el.parentElement;
      if (p && p.getBoundingClientRect().right > vw + 1 && !scrolls(p) && p !== document.body) continue;
      const name = el.tagName.toLowerCase() + (el.id ? '#' + el.id : '')
        + (el.className && typeof el.className === 'string' ? '.' + el.className.trim().split(/\s+/).join('.') : '');
      res.wide.push(`${name} (right edge ${Math.round(r.right)} px): ${(el.innerText || '').replace(/\s+/g, ' ').trim().slice(0, 60)}`);
      if (res.wide.length >= 5) break;
    }
  }
  // visible code: code-cell sources that are shown (not behind a closed toggle)
  let code = 0, wideLines = 0, wideCells = 0;
  const canvas = document.createElement('canvas').getContext('2d');
  for (const c of article.querySelectorAll('.cell_input')) {
    const r = c.getBoundingClientRect();
    if (r.height <= 0 || c.closest('details:not([open])')) continue;
    code += r.height;
    const pre = c.querySelector('pre');
    if (!pre) continue;
    const cs = getComputedStyle(pre);
    canvas.font = `${cs.fontWeight} ${cs.fontSize} ${cs.fontFamily}`;
    const avail = pre.clientWidth - parseFloat(cs.paddingLeft) - parseFloat(cs.paddingRight);
    let n = 0;
    for (const line of pre.textContent.replace(/\n$/, '').split('\n')) {
      if (canvas.measureText(line.replace(/\t/g, '    ')).width > avail + 1) n++;
    }
    if (n) { wideLines += n; wideCells++; }
  }
  res.pageHeight = Math.max(doc.scrollHeight, 1);
  res.codeFraction = code / res.pageHeight;
  res.wideCodeLines = wideLines;
  res.wideCodeCells = wideCells;
  // links, for the internal link and anchor check
  res.links = [...document.querySelectorAll('a[href]')].map(a => a.href);
  res.prose = opts.prose ? (PROSE)() : null;
  return res;
}
""".replace("(PROSE)", "(" + _PROSE_JS.strip() + ")")

# Raw TeX outside MathJax: a dollar sign, a TeX command, a TeX group after ^ or _, \( \[.
_TEX = re.compile(r"\$|\\(?:[A-Za-z]{2,}|[()\[\]{},;!])|[\^_]\{")
_REFRESH = re.compile(r'<meta http-equiv="refresh" content="\d+;\s*url=([^"]+)"', re.I)
# Pipe-table text: a separator row (|---|---| or |—|—|), or a line that is a row of 3+ cells.
_PIPE = re.compile(r"\|\s*:?[-—–]{1,}:?\s*\|\s*:?[-—–]{1,}:?\s*\||^\s*\|(?:[^|\n]*\|){3,}\s*$")


@dataclass
class PageReport:
    name: str
    kind: str  # "chapter", "page" or "generated"
    failures: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    code_fraction: float = 0.0
    figures: int = 0
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.failures


class _Ids(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.ids: set[str] = set()

    def handle_starttag(self, tag, attrs):
        for k, v in attrs:
            if k == "id" or (k == "name" and tag == "a"):
                self.ids.add(v or "")


@functools.cache
def _ids_of(path: Path) -> frozenset[str]:
    p = _Ids()
    p.feed(path.read_text(encoding="utf-8", errors="replace"))
    return frozenset(p.ids)


def find_chromium() -> str | None:
    for cand in (
        os.environ.get("NLSERVO_CHROMIUM"),
        "chromium",
        "chromium-browser",
        "google-chrome",
    ):
        if not cand:
            continue
        path = shutil.which(cand) or (cand if Path(cand).is_file() else None)
        if path:
            return path
    return None


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):  # the report says what matters
        pass


class Server:
    """The book's HTML on 127.0.0.1, on a free port, in a daemon thread."""

    def __init__(self, root: Path):
        handler = functools.partial(_Quiet, directory=str(root))
        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
        self.port = self.httpd.server_address[1]
        self.origin = f"http://127.0.0.1:{self.port}"
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.httpd.shutdown()
        self.httpd.server_close()
        self.thread.join(timeout=5)


def pages_of(root: Path) -> list[Path]:
    """Every HTML page of the built book (not the theme's or Sphinx's static files)."""
    out = []
    for p in sorted(root.rglob("*.html")):
        rel = p.relative_to(root)
        if rel.parts[0] in (
            "_static",
            "_sources",
            "_images",
            "_downloads",
            "_sphinx_design_static",
        ):
            continue
        out.append(p)
    return out


def classify(name: str, chapters, others) -> str:
    if name in chapters:
        return "chapter"
    if name in others or name.startswith(OTHER_FOLDERS):
        return "page"
    if name in GENERATED:
        return "generated"
    return "unclassified"


def _snippets(texts: list[str], rx: re.Pattern, limit: int = 4) -> tuple[int, list[str]]:
    """Number of matches, and up to ``limit`` quotes (one per text, around its first match)."""
    hits, shown = 0, []
    for t in texts:
        found = list(rx.finditer(t))
        if not found:
            continue
        hits += len(found)
        if len(shown) < limit:
            m = found[0]
            a, b = max(0, m.start() - 25), min(len(t), m.end() + 45)
            shown.append(" ".join(t[a:b].split()))
    return hits, shown


def _check_links(page_url: str, links: list[str], origin: str, root: Path) -> list[str]:
    bad = []
    for href in dict.fromkeys(links):
        u = urllib.parse.urlsplit(href)
        if u.scheme not in ("http", "https") or f"{u.scheme}://{u.netloc}" != origin:
            continue
        path = urllib.parse.unquote(u.path).lstrip("/")
        target = root / path
        if target.is_dir():
            target = target / "index.html"
        if not target.is_file():
            bad.append(f"{href.replace(origin, '')} (no such file)")
            continue
        frag = urllib.parse.unquote(u.fragment)
        if frag and target.suffix == ".html" and frag not in _ids_of(target):
            bad.append(f"{href.replace(origin, '')} (no anchor #{frag})")
    return bad


def check_site(
    root: Path = HTML,
    *,
    chapters=CHAPTERS,
    others=OTHER_PAGES,
    only: list[str] | None = None,
    screenshots: Path | None = None,
    log=print,
) -> list[PageReport]:
    """Check every page under ``root``; returns one :class:`PageReport` per page."""
    from playwright.sync_api import sync_playwright

    chromium = find_chromium()
    if chromium is None:
        raise RuntimeError(INSTALL_HINT)
    pages = pages_of(root)
    if only:
        pages = [p for p in pages if p.relative_to(root).with_suffix("").as_posix() in only]
    reports: list[PageReport] = []
    with Server(root) as server, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS, headless=True)
        # Every page starts with empty storage, as on a reader's first visit.
        w, h = VIEWPORTS["1280"]
        context = browser.new_context(viewport={"width": w, "height": h})
        context.add_init_script(
            "try { localStorage.clear(); sessionStorage.clear(); } catch (e) {}"
        )
        tab = None
        try:
            for path in pages:
                name = path.relative_to(root).with_suffix("").as_posix()
                t0 = time.perf_counter()
                redirect = _REFRESH.search(path.read_text(errors="replace")[:2000])
                if redirect:  # Sphinx's index.html: only its target has to exist
                    rep = PageReport(name, "redirect")
                    target = (path.parent / redirect.group(1).split("#")[0]).resolve()
                    if not target.is_file():
                        rep.failures.append(f"redirects to a missing page: {redirect.group(1)}")
                    reports.append(rep)
                    log(format_report(rep))
                    continue
                rep = PageReport(name, classify(name, chapters, others))
                if rep.kind == "unclassified":
                    rep.failures.append(
                        "page is neither a chapter nor another known page: list it in "
                        "CHAPTERS or OTHER_PAGES of tools/check_book.py"
                    )
                url = f"{server.origin}/{path.relative_to(root).as_posix()}"
                shot = screenshots / name.replace("/", "_") if screenshots else None
                tab = tab or _Tab(context, server.origin)
                if not _check_page(tab, url, rep, server, root, shot):
                    tab.page.close()
                    tab = None
                rep.seconds = time.perf_counter() - t0
                reports.append(rep)
                log(format_report(rep))
        finally:
            browser.close()
    return reports


class _Tab:
    """One browser tab that loads page after page (a new tab per page costs ~0.5 s).

    What a page does is recorded per page: :meth:`load` empties the records first. Requests that
    leave the book are recorded and blocked (the regex is matched by the driver itself, so only
    they reach Python): nothing is fetched from outside.
    """

    def __init__(self, context, origin: str):
        self.outside: list[str] = []
        self.console: list[str] = []
        self.broken: list[str] = []
        self.page = page = context.new_page()
        page.route(re.compile(rf"^(?!{re.escape(origin)}/|data:|blob:|about:)"), self._block)
        page.on("console", lambda m: m.type == "error" and self.console.append(m.text))
        page.on("pageerror", lambda e: self.console.append(f"uncaught: {e}"))
        page.on(
            "response",
            lambda r: (
                r.status >= 400
                and r.url.startswith(origin)
                and self.broken.append(f"{r.status} {r.url.replace(origin, '')}")
            ),
        )

    def _block(self, r) -> None:
        self.outside.append(r.request.url)
        r.abort()

    def load(self, url: str, size: tuple[int, int]) -> None:
        """Open ``url`` in a window of ``size`` (a fresh first view: set before loading)."""
        self.page.goto("about:blank")  # the previous page's late events stay with it
        self.outside.clear(), self.console.clear(), self.broken.clear()
        w, h = size
        if self.page.viewport_size != {"width": w, "height": h}:
            self.page.set_viewport_size({"width": w, "height": h})
        self.page.goto(url, wait_until="load", timeout=60_000)


def _check_page(tab: _Tab, url, rep: PageReport, server, root, shot=None) -> bool:
    """Load ``url`` at 1280 px, check it, then narrow the window to 390 px and check again.

    Returns False when the page did not load (the tab is then not reused).
    """
    page = tab.page
    results = {}
    try:
        tab.load(url, VIEWPORTS["1280"])
        page.evaluate(_READY_JS)  # images loaded, MathJax done
        for label, (w, h) in VIEWPORTS.items():
            if page.viewport_size != {"width": w, "height": h}:
                page.set_viewport_size({"width": w, "height": h})
            results[label] = page.evaluate(_PAGE_JS, {"prose": label == "1280"})
            if shot is not None:
                path = shot.with_name(f"{shot.name}-{label}.png")
                path.parent.mkdir(parents=True, exist_ok=True)
                tall = min(page.evaluate("document.documentElement.scrollHeight"), 8000)
                page.screenshot(
                    path=str(path),
                    clip={"x": 0, "y": 0, "width": w, "height": tall},
                    full_page=True,
                )
    except Exception as e:  # a page that does not load or times out
        rep.failures.append(f"page did not load: {e}")
        return False
    outside, console, broken = tab.outside, tab.console, tab.broken

    f = rep.failures
    if outside:
        f.append(
            f"{len(outside)} request(s) to other hosts (blocked): "
            + ", ".join(sorted(set(outside))[:4])
        )
    if console:
        f.append(f"{len(console)} console error(s): " + " | ".join(console[:4]))
    if broken:
        f.append("resource(s) that did not load: " + ", ".join(sorted(set(broken))[:6]))
    for label, res in results.items():
        if res["scrollWidth"] > res["clientWidth"] + 1:
            f.append(
                f"[{label} px] the page scrolls sideways ({res['scrollWidth']} px wide in a "
                f"{res['clientWidth']} px window): " + "; ".join(res["wide"][:3])
            )
    # Content checks, at 1280 px.
    res = results["1280"]
    if res["brokenImages"]:
        f.append(
            f"{len(res['brokenImages'])} broken image(s): "
            + ", ".join(map(str, res["brokenImages"][:4]))
        )
    if res["mathErrors"]:
        f.append(f"{len(res['mathErrors'])} MathJax error(s): " + " | ".join(res["mathErrors"][:3]))
    if rep.kind != "generated":
        prose = res["prose"]
        n, shown = _snippets(prose["nodes"], _TEX)
        if n:
            f.append(f"raw TeX in prose ({n}): " + " | ".join(f"«{s}»" for s in shown))
        lines = [ln for b in prose["blocks"] for ln in b.splitlines()]
        n, shown = _snippets(lines, _PIPE)
        if n:
            f.append(f"pipe-table text ({n}): " + " | ".join(f"«{s}»" for s in shown))
    rep.figures = res["figures"]
    if rep.kind == "chapter" and res["figures"] == 0:
        f.append("a chapter page without figures")
    if res["uncaptioned"]:
        f.append(
            f"{len(res['uncaptioned'])} figure(s) without caption: "
            + ", ".join(map(str, res["uncaptioned"][:4]))
        )
    bad_links = _check_links(url, res["links"], server.origin, root)
    if bad_links:
        f.append(f"{len(bad_links)} broken internal link(s): " + ", ".join(bad_links[:5]))
    rep.code_fraction = res["codeFraction"]
    if rep.kind == "chapter" and res["codeFraction"] > CODE_BUDGET:
        f.append(
            f"visible code is {res['codeFraction']:.0%} of the page height at 1280 px "
            f"(budget {CODE_BUDGET:.0%})"
        )
    if res["wideCodeLines"]:
        rep.notes.append(
            f"{res['wideCodeLines']} visible code line(s) wider than their cell at 1280 px, "
            f"in {res['wideCodeCells']} cell(s)"
        )
    if res["fileAlt"]:
        rep.notes.append(f"{len(res['fileAlt'])} figure(s) whose alt text is a file name")
    return True


def format_report(rep: PageReport) -> str:
    head = f"{'PASS' if rep.ok else 'FAIL'}  {rep.name:24s} {rep.kind:9s}"
    if rep.kind in ("chapter", "page"):
        head += f" code {rep.code_fraction:4.0%}  figures {rep.figures:2d}"
    if rep.seconds:
        head += f"  ({rep.seconds:.1f} s)"
    lines = [head]
    lines += [f"      x {m}" for m in rep.failures]
    lines += [f"      . {m}" for m in rep.notes]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "html", nargs="?", type=Path, default=HTML, help="the built book (default %(default)s)"
    )
    ap.add_argument(
        "--page", action="append", help="check only this page (repeatable), e.g. ito2_locus"
    )
    ap.add_argument("--json", type=Path, help="also write the reports as JSON here")
    ap.add_argument(
        "--screenshots", type=Path, metavar="DIR", help="save each page's top 8000 px as PNG here"
    )
    args = ap.parse_args(argv)
    if not (args.html / "index.html").is_file():
        print(f"check_book: no built book at {args.html} (run `make book` first)", file=sys.stderr)
        return 2
    try:
        import playwright  # noqa: F401
    except ImportError:
        print(
            "check_book: the python package playwright is missing: "
            "`.venv/bin/pip install -e '.[test]'` (or `make install`)",
            file=sys.stderr,
        )
        return 2
    if find_chromium() is None:
        print("check_book: " + INSTALL_HINT, file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    reports = check_site(
        args.html,
        only=args.page,
        screenshots=args.screenshots,
        log=functools.partial(print, flush=True),
    )
    if args.json:
        args.json.write_text(json.dumps([asdict(r) for r in reports], indent=1))
    bad = [r for r in reports if not r.ok]
    print(
        f"check_book: {len(reports)} pages, {len(reports) - len(bad)} pass, {len(bad)} fail "
        f"({time.perf_counter() - t0:.0f} s)"
        + (": " + ", ".join(r.name for r in bad) if bad else "")
    )
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
