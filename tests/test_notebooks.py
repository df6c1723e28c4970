"""Every notebook of the book executes: no cell error, nothing written to stderr.

The notebooks are executed once, two at a time, by tools/execute_book.py into the jupyter-cache
that `make book` then reads, so CI executes each notebook exactly once. A notebook whose code,
and src/, data/ and constraints.txt, are unchanged since its last successful run is not executed
again (its cached outputs are checked instead). Each notebook ends with cells that assert its
comparisons, so a failing comparison fails its test here.

Deselect with ``-m "not notebooks"``; for one notebook while writing it, ``pytest --nbval-lax
book/<name>.ipynb`` still works.
"""

import importlib.util
import os
import sys
from pathlib import Path

import pytest

TOOL = Path(__file__).resolve().parents[1] / "tools" / "execute_book.py"
spec = importlib.util.spec_from_file_location("execute_book", TOOL)
execute_book = importlib.util.module_from_spec(spec)
sys.modules["execute_book"] = execute_book
spec.loader.exec_module(execute_book)

NOTEBOOKS = [p.stem for p in execute_book.toc_notebooks()]
# One worker runs them all (the module fixture executes the whole book once): `make test`
# distributes tests one by one (--dist loadgroup) except these groups.
pytestmark = [pytest.mark.notebooks, pytest.mark.xdist_group("notebooks")]


@pytest.fixture(scope="module")
def executed():
    workers = int(os.environ.get("NLSERVO_NOTEBOOK_WORKERS", "2"))
    return execute_book.execute(workers=workers, log=lambda s: print(s, flush=True))


def test_the_book_has_notebooks():
    assert len(NOTEBOOKS) >= 8, NOTEBOOKS


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_executes(executed, name):
    result = executed[name]
    if not result.ok:
        pytest.fail(execute_book.report({name: result}), pytrace=False)
