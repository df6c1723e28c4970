"""tools/execute_book.py: each notebook runs once, outputs are never stale, claims pages run last.

A tiny project (src/, data/, a two-page book) is generated in a temporary folder and the
executor is pointed at it; each check is a real kernel run.
"""

import importlib.util
import json
import sys
from pathlib import Path

import nbformat
import pytest

TOOL = Path(__file__).resolve().parents[1] / "tools" / "execute_book.py"


@pytest.fixture
def eb(tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location("execute_book_under_test", TOOL)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    root = tmp_path / "proj"
    book, build = root / "book", root / "book" / "_build"
    (root / "src").mkdir(parents=True)
    (root / "src" / "value.txt").write_text("1\n")
    (root / "data").mkdir()
    (root / "data" / "claims.csv").write_text("key,chapter\nc1,chapter\n")
    (root / "constraints.txt").write_text("")
    book.mkdir()
    (book / "_toc.yml").write_text(
        "format: jb-book\nroot: intro\nchapters:\n  - file: chapter\n  - file: claims\n"
    )
    (book / "intro.md").write_text("# Intro\n")
    chapter = nbformat.v4.new_notebook()
    chapter.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3",
        "language": "python",
    }
    chapter.cells = [
        nbformat.v4.new_code_cell(
            "import json, os, pathlib, time\n"
            "value = (pathlib.Path('..') / 'src' / 'value.txt').read_text().strip()\n"
            "d = pathlib.Path(os.environ['NLSERVO_CLAIMS_DIR'])\n"
            "(d / 'c1.json').write_text(json.dumps({'section': 'chapter#x', 'value': value}))\n"
            "print('ran', time.time())"
        )
    ]
    nbformat.write(chapter, book / "chapter.ipynb")
    claims = nbformat.v4.new_notebook()
    claims.metadata["kernelspec"] = chapter.metadata["kernelspec"]
    claims.cells = [
        nbformat.v4.new_code_cell(
            "import json, os, pathlib\n"
            "d = pathlib.Path(os.environ['NLSERVO_CLAIMS_DIR'])\n"
            "print(sorted(json.loads(p.read_text())['value'] for p in d.glob('*.json')))"
        )
    ]
    nbformat.write(claims, book / "claims.ipynb")
    for name, value in {
        "ROOT": root,
        "BOOK": book,
        "BUILD": build,
        "CACHE": build / ".jupyter_cache",
        "CLAIMS": build / "claims",
        "STATE": build / ".jupyter_cache" / "nlservo-state.json",
        "TIMES": build / "execution-times.json",
        "KERNEL_LOGS": build / "kernel-logs",
    }.items():
        monkeypatch.setattr(mod, name, value)
    mod.log = []
    return mod


def run(eb):
    return eb.execute(workers=2, log=eb.log.append)


def add_cell(eb, source):
    nb = eb._read(eb.BOOK / "chapter.ipynb")
    nb.cells.append(nbformat.v4.new_code_cell(source))
    nbformat.write(nb, eb.BOOK / "chapter.ipynb")


def claims_ran_after_the_chapter(log):
    return log.index("execute_book: executing claims") > max(
        i for i, m in enumerate(log) if m.startswith("execute_book: chapter ")
    )


def statuses(results):
    return {k: r.status for k, r in results.items()}


def outputs(eb, name):
    cache = eb._open_cache()
    rec = cache.match_cache_notebook(eb._read(eb.BOOK / f"{name}.ipynb"))
    nb = cache.get_cache_bundle(rec.pk).nb
    return "".join(o.get("text", "") for c in nb.cells for o in c.get("outputs", []))


# Each kernel start costs most of a second of CPU: the scenarios that share a set-up follow one
# another in one project (two tests, nine kernels) instead of each starting from scratch.
def test_runs_once_then_reuses_and_re_runs_on_a_source_or_code_change(eb):
    # (Only here does the chapter import matplotlib: each kernel start costs a second of CPU.)
    add_cell(eb, "import matplotlib\nprint(matplotlib.get_backend())")
    assert statuses(run(eb)) == {"chapter": "executed", "claims": "executed"}
    assert claims_ran_after_the_chapter(eb.log)
    assert "matplotlib_inline" in outputs(eb, "chapter")  # figures show in the kernels
    assert "['1']" in outputs(eb, "claims")
    # nothing changed: nothing runs
    assert statuses(run(eb)) == {"chapter": "cached", "claims": "cached"}
    # a change in src/ wipes the cache: the chapter runs, and the claims page after it
    (eb.ROOT / "src" / "value.txt").write_text("2\n")
    assert statuses(run(eb)) == {"chapter": "executed", "claims": "executed"}
    assert "['2']" in outputs(eb, "claims")
    assert any("src/, data/ or constraints.txt changed" in m for m in eb.log)
    # A code change re-runs that notebook and then the claims page. A dropped claim does not
    # linger: the chapter's old verdicts go before it runs again.
    (eb.CLAIMS / "stale.json").write_text(json.dumps({"section": "chapter#old", "value": "9"}))
    eb._save_state(inputs=eb.inputs_digest(), claims=eb.claims_digest())
    nb = eb._read(eb.BOOK / "chapter.ipynb")
    nb.cells[0].source = nb.cells[0].source.replace("value = (", "value = '3' or (")
    nb.cells = nb.cells[:1]  # (and the matplotlib cell goes: one import fewer)
    nbformat.write(nb, eb.BOOK / "chapter.ipynb")
    eb.log.clear()
    assert statuses(run(eb)) == {"chapter": "executed", "claims": "executed"}
    assert claims_ran_after_the_chapter(eb.log)
    assert not (eb.CLAIMS / "stale.json").exists()
    assert "['3']" in outputs(eb, "claims")  # the claims page saw the new verdict only


def test_a_failing_cell_or_stderr_output_fails_and_is_not_cached(eb):
    # The chapter alone: the claims page has no part in this (one kernel start fewer).
    (eb.BOOK / "_toc.yml").write_text(
        "format: jb-book\nroot: intro\nchapters:\n  - file: chapter\n"
    )
    (eb.BOOK / "claims.ipynb").unlink()
    add_cell(eb, "assert 1 == 2, 'the comparison fails'")
    results = run(eb)
    assert results["chapter"].status == "failed"
    assert "the comparison fails" in eb.report(results)
    assert statuses(run(eb))["chapter"] == "failed"  # executed again, not taken from the cache
    # output to stderr fails the notebook too (the failing cell replaced by one that writes there)
    nb = eb._read(eb.BOOK / "chapter.ipynb")
    nb.cells[-1].source = "import sys; print('careful', file=sys.stderr)"
    nbformat.write(nb, eb.BOOK / "chapter.ipynb")
    results = run(eb)
    assert results["chapter"].status == "failed"
    report = eb.report(results)
    assert "wrote to stderr" in report and "the comparison fails" not in report
