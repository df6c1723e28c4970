"""Write the API reference pages (book/api/*.md) from the packages' ``__all__``.

Run ``.venv/bin/python book/api/generate.py`` after adding or moving a public name;
``tests/test_api_pages.py`` fails when a page and its ``__all__`` disagree. Each page groups the
names by the private module that defines them (that module's docstring gives the heading) and
documents them with Sphinx autodoc (numpydoc sections through napoleon).
"""

from __future__ import annotations

import inspect
import sys
import types
from pathlib import Path

import nlservo

HERE = Path(__file__).resolve().parent

#: page -> (title, module, introduction)
PAGES = {
    "engine": (
        "Engine: nlservo",
        "nlservo",
        "The general engine, flat in `nlservo`: elements and describing functions, the exact "
        "simulator and its metrics, phase plane, time-optimal control, loci and "
        "`oscillation`, K_eq for general elements, random processes and the design routines "
        "that take any plant.",
    ),
    "hopkins": (
        "Hopkins 1964: nlservo.hopkins",
        "nlservo.hopkins",
        "The reproduction of Hopkins (1964): everything that takes his normalised servo, "
        "one of his tables or one of his constructions.",
    ),
    "ito": (
        "Ito 1965: nlservo.ito",
        "nlservo.ito",
        "The reproduction of Ito (1965): everything that takes one of his cases or tables.",
    ),
    "hardware": (
        "Analog hardware: nlservo.hardware",
        "nlservo.hardware",
        "Behavioural models of the analog-computer circuits both theses were built on.",
    ),
    "report": (
        "Reporting: nlservo.report",
        "nlservo.report",
        "The one table renderer, the verdict scale and the claims registry the chapters use.",
    ),
    "data": (
        "Data: nlservo.data",
        "nlservo.data",
        "The loader for `data/`: the theses' tables as printed, quoted numbers, errata.",
    ),
}


def public_names(modname: str) -> list[str]:
    """The names a page documents: the module's ``__all__`` (the engine page: without the
    subpackages' names that ``nlservo`` still re-exports flat)."""
    mod = sys.modules.get(modname) or __import__(modname, fromlist=["_"])
    names = [n for n in mod.__all__ if not isinstance(getattr(mod, n), types.ModuleType)]
    if modname == "nlservo":
        others = set()
        for sub in ("nlservo.hopkins", "nlservo.ito", "nlservo.hardware", "nlservo.report"):
            s = __import__(sub, fromlist=["_"])
            others |= {n for n in s.__all__ if getattr(s, n) is getattr(nlservo, n, None)}
        names = [n for n in names if n not in others]
    return names


def _directive(obj: object) -> str:
    if inspect.isclass(obj):
        return "autoclass"
    if callable(obj):
        return "autofunction"
    return "autodata"


def _heading(modname: str) -> str:
    if modname == "constants":
        return "Constants"
    doc = inspect.getdoc(sys.modules[modname]) or modname
    return doc.strip().splitlines()[0].rstrip(".")


def page(name: str) -> str:
    title, modname, intro = PAGES[name]
    mod = __import__(modname, fromlist=["_"])
    groups: dict[str, list[str]] = {}
    for n in public_names(modname):
        obj = getattr(mod, n)
        home = getattr(obj, "__module__", None) if not _directive(obj) == "autodata" else None
        if home is None or not home.startswith("nlservo"):
            home = "constants"
        groups.setdefault(home, []).append(n)
    out = [f"# {title}", "", intro, ""]
    # The module's index entry links to #module-<name>; the theme drops that id (it merges into
    # the page's section), so the page carries the anchor itself.
    out += [
        f'<span id="module-{modname}"></span>',
        "",
        "```{eval-rst}",
        f".. module:: {modname}",
        "",
        ".. autosummary::",
        "",
    ]
    out += [f"   {n}" for g in groups.values() for n in g]
    out += ["```", ""]
    for home, names in groups.items():
        out += [f"## {_heading(home)}", "", "```{eval-rst}", f".. currentmodule:: {modname}", ""]
        for n in names:
            d = _directive(getattr(mod, n))
            out.append(f".. {d}:: {n}")
            if d == "autoclass":
                out.append("   :members:")
            if d == "autodata":
                out.append("   :annotation:")
            out.append("")
        out += ["```", ""]
    return "\n".join(out).rstrip() + "\n"


def index() -> str:
    lines = [
        "# API reference",
        "",
        "Generated from the docstrings. Where a name belongs follows one rule: does it take any "
        "plant or element (the engine, flat in `nlservo`), or Hopkins' zeta, a thesis table or "
        "a thesis case (the reproductions, `nlservo.hopkins` and `nlservo.ito`)? Circuit "
        "models are in `nlservo.hardware`.",
        "",
    ]
    for name, (title, _, intro) in PAGES.items():
        lines.append(f"- {{doc}}`{title} <{name}>`: {intro}")
    return "\n".join(lines) + "\n"


def main() -> None:
    (HERE / "index.md").write_text(index())
    for name in PAGES:
        (HERE / f"{name}.md").write_text(page(name))


if __name__ == "__main__":
    main()
