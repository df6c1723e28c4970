"""Execute the book's notebooks once, in parallel, into the jupyter-cache the book build reads.

``make test`` (through ``tests/test_notebooks.py``) and ``make book`` both call this, so in one
CI run every notebook is executed exactly once: the test run fills the cache, the book build
(MyST-NB with ``execute_notebooks: cache``) only reads it.

Outputs are never stale:

* jupyter-cache keys each executed notebook on its code cells (sources, cell metadata and the
  kernelspec), so an edited code cell re-executes its notebook;
* the whole cache is keyed on a digest of ``src/``, ``data/`` and ``constraints.txt``
  (:func:`inputs_digest`): when any of them changes, the cache and the claims folder are wiped
  and every notebook runs again;
* the pages that read what the chapters record (the claims page) run after every chapter and are
  re-executed whenever the recorded claims differ from those they were executed with.

Every kernel gets ``NLSERVO_CLAIMS_DIR=book/_build/claims`` (where ``nlservo.report.record_claim``
writes the chapters' verdicts) and the inline matplotlib backend, whatever ``MPLBACKEND`` the
calling process has. A notebook fails on a cell error and on any output to stderr (the book is
built with ``stderr_output: error``).

Usage::

    python tools/execute_book.py              # every notebook of book/_toc.yml, 2 at a time
    python tools/execute_book.py book/x.ipynb # just these (and the pages that must follow them)
    python tools/execute_book.py --force      # ignore the cache
"""

from __future__ import annotations

import argparse
import copy
import csv
import hashlib
import json
import os
import re
import shutil
import sys
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BOOK = ROOT / "book"
BUILD = BOOK / "_build"
CACHE = BUILD / ".jupyter_cache"  # where MyST-NB looks: <outdir>/../.jupyter_cache
CLAIMS = BUILD / "claims"
STATE = CACHE / "nlservo-state.json"
TIMES = BUILD / "execution-times.json"  # last run's seconds per notebook: longest first
KERNEL_LOGS = BUILD / "kernel-logs"  # each kernel's own stdout/stderr (not the cells' output)
INPUT_PATHS = ("src", "data", "constraints.txt")
# Pages that read what the chapters record execute after every other notebook: the claims page,
# any notebook whose code calls load_claim_results, and any with the metadata
# {"nlservo": {"execute": "last"}}.
LAST_PAGES = ("claims",)
# What a notebook reads beyond src/ and data/ (a change re-executes that notebook only).
EXTRA_INPUTS = {
    "errata": ("tests",),  # errata checks that each equation erratum's test exists
    "intro": ("book",),  # the landing page counts the words of every chapter (reading times)
}
CELL_TIMEOUT = 600  # seconds, as execute.timeout in book/_config.yml
INLINE_BACKEND = "module://matplotlib_inline.backend_inline"
ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


@dataclass
class Result:
    """What happened to one notebook."""

    name: str
    status: str  # "cached", "executed" or "failed"
    seconds: float = 0.0
    error: str = ""
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.status != "failed"


def toc_notebooks(book: Path | None = None) -> list[Path]:
    """The notebooks (``.ipynb``) of the book's table of contents, in order."""
    import yaml

    book = book or BOOK
    toc = yaml.safe_load((book / "_toc.yml").read_text())
    names: list[str] = []

    def walk(node):
        if isinstance(node, dict):
            for key in ("root", "file"):
                if isinstance(node.get(key), str):
                    names.append(node[key])
            for value in node.values():
                if isinstance(value, list | dict):
                    walk(value)
        elif isinstance(node, list):
            for item in node:
                walk(item)

    walk(toc)
    out = []
    for name in names:
        path = book / name
        path = path if path.suffix else path.with_suffix(".ipynb")
        if path.suffix == ".ipynb" and path.exists():
            out.append(path)
    return out


def inputs_digest(root: Path | None = None, paths=INPUT_PATHS) -> str:
    """SHA-256 over the files every notebook depends on: ``src/``, ``data/``, ``constraints.txt``."""
    root = root or ROOT
    h = hashlib.sha256()
    for top in paths:
        base = root / top
        files = [base] if base.is_file() else sorted(p for p in base.rglob("*") if p.is_file())
        for p in files:
            rel = p.relative_to(root).as_posix()
            if (
                "__pycache__" in rel
                or ".egg-info" in rel
                or p.suffix == ".pyc"
                or "/_build/" in rel  # the build's own outputs are no input
                or ".ipynb_checkpoints" in rel
            ):
                continue
            h.update(rel.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def claims_digest(claims: Path | None = None) -> str:
    """SHA-256 over the recorded claim verdicts (``<key>.json``)."""
    claims = claims or CLAIMS
    h = hashlib.sha256()
    for p in sorted(claims.glob("*.json")) if claims.is_dir() else []:
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def is_last_page(path: Path, nb=None) -> bool:
    """Whether the notebook reads the chapters' recorded claims (and so must run after them)."""
    if path.stem in LAST_PAGES:
        return True
    nb = nb if nb is not None else _read(path)
    meta = nb.metadata.get("nlservo", {})
    if isinstance(meta, dict) and meta.get("execute") == "last":
        return True
    return any(c.cell_type == "code" and "load_claim_results(" in c.source for c in nb.cells)


def extra_digest(name: str, root: Path | None = None) -> str:
    """Digest of what one notebook reads besides src/ and data/ (:data:`EXTRA_INPUTS`)."""
    paths = EXTRA_INPUTS.get(name, ())
    return inputs_digest(root, paths) if paths else ""


def kernel_env() -> dict[str, str]:
    """The environment of every kernel: the caller's, plus the claims folder and inline figures."""
    env = dict(os.environ)
    env["NLSERVO_CLAIMS_DIR"] = str(CLAIMS)
    env["MPLBACKEND"] = INLINE_BACKEND  # a Makefile's MPLBACKEND=Agg would hide every figure
    env.setdefault("PYTHONHASHSEED", "0")
    env["PYDEVD_DISABLE_FILE_VALIDATION"] = "1"  # debugpy's frozen-modules note on stderr
    return env


def _read(path: Path):
    import nbformat

    return nbformat.read(str(path), as_version=4)


def _open_cache():
    from jupyter_cache import get_cache

    CACHE.mkdir(parents=True, exist_ok=True)
    return get_cache(str(CACHE))


def _load_state() -> dict:
    try:
        return json.loads(STATE.read_text())
    except (OSError, ValueError):
        return {}


def _save_state(**state) -> None:
    STATE.write_text(json.dumps(state, indent=1))


def prepare_cache(log=print):
    """Open the cache, wiping it (and the claims) when its inputs or the claims have changed."""
    digest = inputs_digest()
    state = _load_state()
    reason = ""
    if CACHE.exists() and state.get("inputs") != digest:
        reason = "src/, data/ or constraints.txt changed" if state else "no input digest"
    elif CACHE.exists() and state.get("claims", claims_digest()) != claims_digest():
        reason = "book/_build/claims changed outside a notebook run"
    if reason:
        log(f"execute_book: {reason}: clearing the notebook cache and the claims")
        shutil.rmtree(CACHE, ignore_errors=True)
        shutil.rmtree(CLAIMS, ignore_errors=True)
    CLAIMS.mkdir(parents=True, exist_ok=True)
    cache = _open_cache()
    _save_state(inputs=digest, claims=claims_digest())
    return cache


def _chapter_of_claims() -> dict[str, str]:
    try:
        with open(ROOT / "data" / "claims.csv", newline="") as f:
            return {r["key"]: r.get("chapter", "") for r in csv.DictReader(f)}
    except OSError:
        return {}


def forget_claims_of(name: str) -> None:
    """Delete the verdicts a notebook recorded last time, so a dropped claim does not linger."""
    chapter = _chapter_of_claims()
    for p in CLAIMS.glob("*.json"):
        try:
            section = str(json.loads(p.read_text()).get("section", ""))
        except ValueError:
            section = ""
        if chapter.get(p.stem) == name or section.split("#")[0] == name:
            p.unlink(missing_ok=True)


def problems_in(nb) -> list[str]:
    """Cell errors and stderr output in an executed notebook (the book build rejects both)."""
    out = []
    n = 0
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        n += 1
        for o in cell.get("outputs", []):
            if o.get("output_type") == "error":
                tb = ANSI.sub("", "\n".join(o.get("traceback", [])))
                out.append(f"code cell {n}: {o.get('ename')}: {o.get('evalue')}\n{tb}")
            elif o.get("output_type") == "stream" and o.get("name") == "stderr":
                out.append(f"code cell {n} wrote to stderr:\n{o.get('text', '').rstrip()}")
    return out


def _execute_one(path: Path, env: dict[str, str]):
    """Run one notebook in a fresh kernel (cwd = its folder, as MyST-NB does)."""
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError

    source = _read(path)
    nb = copy.deepcopy(source)
    t0 = time.perf_counter()
    err = ""
    KERNEL_LOGS.mkdir(parents=True, exist_ok=True)
    klog = KERNEL_LOGS / f"{path.stem}.log"
    with open(klog, "wb") as kout:
        try:
            client = NotebookClient(
                nb,
                timeout=CELL_TIMEOUT,
                allow_errors=False,
                record_timing=False,  # timing metadata would change the cache key
                resources={"metadata": {"path": str(path.parent)}},
            )
            client.execute(env=env, stdout=kout, stderr=kout)
        except (CellExecutionError, CellTimeoutError) as e:
            err = ANSI.sub("", str(e))
        except Exception:  # the kernel died, or could not start
            tail = klog.read_text(errors="replace")[-3000:]
            err = traceback.format_exc() + f"\nkernel log ({klog}):\n{tail}"
    # Keep the hashed metadata exactly as in the source, so MyST-NB finds the record.
    if "kernelspec" in source.metadata:
        nb.metadata["kernelspec"] = source.metadata["kernelspec"]
    else:
        nb.metadata.pop("kernelspec", None)
    return nb, time.perf_counter() - t0, err, source


def execute(
    paths: list[Path] | None = None,
    *,
    workers: int = 2,
    force: bool = False,
    log=print,
) -> dict[str, Result]:
    """Bring the cache up to date for ``paths`` (default: every notebook of the book).

    Chapters run first, ``workers`` at a time, longest first (by the last run's times); the pages
    that read the chapters' claims run after them. Returns a :class:`Result` per notebook.
    """
    from jupyter_cache.base import CacheBundleIn

    everything = toc_notebooks()
    paths = [Path(p).resolve() for p in (paths or everything)]
    # A page that reads the claims must follow any chapter that is run.
    paths += [p for p in everything if is_last_page(p) and p not in paths]
    cache = prepare_cache(log)
    try:
        times = json.loads(TIMES.read_text())
    except (OSError, ValueError):
        times = {}

    results: dict[str, Result] = {}
    first, last = [], []
    for p in paths:
        nb = _read(p)
        try:
            record = None if force else cache.match_cache_notebook(nb)
        except KeyError:
            record = None
        if record is not None and record.data.get("extra", "") != extra_digest(p.stem):
            record = None
        if is_last_page(p, nb):
            last.append((p, record))
        elif record is not None:
            cached = cache.get_cache_bundle(record.pk).nb
            results[p.stem] = Result(p.stem, "cached", 0.0, problems=problems_in(cached))
        else:
            first.append(p)

    env = kernel_env()

    def run(batch: list[Path]) -> None:
        batch = sorted(batch, key=lambda p: -times.get(p.stem, p.stat().st_size / 1e4))
        for p in batch:
            forget_claims_of(p.stem)
        with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
            pending: dict[Future, Path] = {}
            queue = list(batch)
            while queue or pending:
                while queue and len(pending) < workers:
                    p = queue.pop(0)
                    log(f"execute_book: executing {p.stem}")
                    pending[pool.submit(_execute_one, p, env)] = p
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    p = pending.pop(fut)
                    nb, seconds, err, source = fut.result()
                    times[p.stem] = round(seconds, 1)
                    extra = {"extra": extra_digest(p.stem)}
                    if is_last_page(p):
                        extra["claims"] = claims_digest()
                    if err:
                        res = Result(p.stem, "failed", seconds, error=err)
                    else:
                        record = cache.cache_notebook_bundle(
                            CacheBundleIn(nb, str(p), data={"execution_seconds": seconds} | extra),
                            check_validity=False,
                            overwrite=True,
                        )
                        # The build looks the notebook up by its source: that must hit.
                        if cache.create_hashed_notebook(source)[1] != record.hashkey:
                            raise RuntimeError(f"{p.stem}: executed and source keys differ")
                        res = Result(p.stem, "executed", seconds, problems=problems_in(nb))
                        if res.problems:
                            res.status = "failed"
                    results[p.stem] = res
                    log(f"execute_book: {p.stem} {res.status} in {seconds:.1f} s")

    run(first)
    # The claims pages: re-run when the claims differ from those they last saw.
    current = claims_digest()
    stale = []
    for p, record in last:
        if record is not None and record.data.get("claims") == current:
            cached = cache.get_cache_bundle(record.pk).nb
            results[p.stem] = Result(p.stem, "cached", 0.0, problems=problems_in(cached))
        else:
            stale.append(p)
    run(stale)

    TIMES.write_text(json.dumps(times, indent=1, sort_keys=True))
    _save_state(inputs=inputs_digest(), claims=claims_digest())
    for r in results.values():
        if r.problems and r.status != "failed":
            r.status = "failed"
    return results


def write_build_config(out: Path, book: Path | None = None) -> Path:
    """Write ``book/_config.yml`` with ``execute_notebooks: cache`` (and this cache) to ``out``.

    ``make book`` passes it to ``jupyter-book build --config``: the build then reads the outputs
    :func:`execute` produced instead of executing anything itself. A notebook missing from the
    cache (it changed after :func:`execute` ran) is still executed by MyST-NB, never shown stale.
    """
    import yaml

    book = book or BOOK
    config = yaml.safe_load((book / "_config.yml").read_text())
    config.setdefault("execute", {})
    config["execute"]["execute_notebooks"] = "cache"
    config["execute"]["cache"] = str(CACHE)
    # Jupyter Book resolves local extensions' paths against the config file's folder.
    local = config.get("sphinx", {}).get("local_extensions") or {}
    for name, path in local.items():
        local[name] = str((book / path).resolve())
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(
        "# Generated by tools/execute_book.py from book/_config.yml: edit that file instead.\n"
        + yaml.safe_dump(config, sort_keys=False, allow_unicode=True)
    )
    return out


def report(results: dict[str, Result]) -> str:
    lines = []
    for r in results.values():
        lines.append(f"  {r.status:9s} {r.seconds:6.1f} s  {r.name}")
    for r in results.values():
        if not r.ok:
            lines.append(f"\n=== {r.name} FAILED ===")
            if r.error:
                lines.append(r.error.rstrip())
            lines.extend(r.problems)
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("notebooks", nargs="*", type=Path, help="default: every notebook of the book")
    ap.add_argument("-j", "--workers", type=int, default=2, help="notebooks at once (default 2)")
    ap.add_argument("--force", action="store_true", help="execute even if cached")
    ap.add_argument(
        "--write-config",
        type=Path,
        metavar="PATH",
        help="only write the book's config with execute_notebooks: cache to PATH",
    )
    args = ap.parse_args(argv)
    if args.write_config:
        print(write_build_config(args.write_config))
        return 0
    t0 = time.perf_counter()
    results = execute(args.notebooks or None, workers=args.workers, force=args.force)
    print(report(results))
    bad = [r.name for r in results.values() if not r.ok]
    n_run = sum(r.status != "cached" for r in results.values())
    print(
        f"execute_book: {len(results)} notebooks, {n_run} executed, {len(bad)} failed, "
        f"{time.perf_counter() - t0:.1f} s"
    )
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
