"""The package's import graph: no cycle, and the engine never imports a thesis package.

The graph has one node per module of ``src/nlservo`` (a package is its ``__init__``) and an
edge for every import, at module level or inside a function (a cycle closed by a function-local
import is still a cycle). Importing ``a.b.c`` also runs the ``__init__`` of ``a.b``: an edge to
each package on the way that is not an ancestor of the importer. Run as a script to print the
graph's cycles and the engine's upward imports.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "nlservo"
#: Subpackages of reproductions and circuit models; the engine (every other module) and
#: ``nlservo.report`` must not import them.
THESIS_PACKAGES = ("nlservo.hopkins", "nlservo.ito", "nlservo.hardware")


def _module_name(path: Path) -> str:
    parts = ("nlservo",) + path.relative_to(SRC).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """``{module: {modules it imports}}`` over ``src/nlservo`` (only nlservo's own modules).

    Parsed once per process (the tests below share it); each call returns its own copy.
    """
    return {m: set(ts) for m, ts in _parsed_import_graph().items()}


@functools.cache
def _parsed_import_graph() -> dict[str, set[str]]:
    files = {_module_name(p): p for p in SRC.rglob("*.py")}
    graph: dict[str, set[str]] = {m: set() for m in files}
    for mod, path in files.items():
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")
                    base = base[: len(base) - (node.level - 1)]
                    base_name = ".".join(base + ([node.module] if node.module else []))
                else:
                    base_name = node.module or ""
                targets = [base_name]
                # ``from pkg import sub`` imports the submodule ``pkg.sub``
                targets += [f"{base_name}.{a.name}" for a in node.names]
            targets += _lazy_exports(node, package)
            for t in targets:
                if t not in files:
                    continue
                # the target and every package on its way that is not the importer's ancestor
                parts = t.split(".")
                for k in range(2, len(parts) + 1):
                    step = ".".join(parts[:k])
                    if step in files and not mod.startswith(step + ".") and step != mod:
                        graph[mod].add(step)
    return graph


def _lazy_exports(node: ast.AST, package: str) -> list[str]:
    """The modules a package's lazy ``_EXPORTS = {name: ".module"}`` table imports on first
    use (the root ``nlservo/__init__``, PEP 562): edges like those of its import statements."""
    if isinstance(node, ast.AnnAssign):
        targets = [node.target]
    elif isinstance(node, ast.Assign):
        targets = node.targets
    else:
        return []
    if "_EXPORTS" not in [getattr(t, "id", None) for t in targets]:
        return []
    # ".module" is a module of the package; a bare name is a subpackage
    return [f"{package}.{m.lstrip('.')}" for m in ast.literal_eval(node.value).values()]


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _is_thesis(mod: str) -> bool:
    return any(mod == p or mod.startswith(p + ".") for p in THESIS_PACKAGES)


def upward_imports(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    """Engine (or report) modules that import a thesis or hardware package.

    The root ``nlservo/__init__`` is exempt: it re-exports the subpackages.
    """
    return sorted(
        (m, t)
        for m, ts in graph.items()
        if m != "nlservo" and not _is_thesis(m)
        for t in ts
        if _is_thesis(t)
    )


def test_the_graph_sees_the_package():
    g = import_graph()
    assert "nlservo._simulate" in g["nlservo._metrics"] or "nlservo._simulate" in g
    assert "nlservo._elements" in g["nlservo.hopkins._servo"]
    assert "nlservo.hopkins" in g["nlservo"]
    assert "nlservo._simulate" in g["nlservo"]  # through the lazy _EXPORTS table


def test_cycle_detection_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_import_graph_has_no_cycle():
    assert cycles(import_graph()) == []


def test_the_engine_never_imports_a_thesis_package():
    assert upward_imports(import_graph()) == []


if __name__ == "__main__":
    g = import_graph()
    print("cycles:", *cycles(g), sep="\n  ")
    print("upward imports:", *upward_imports(g), sep="\n  ")
