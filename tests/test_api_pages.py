"""The API reference pages (book/api/*.md) document exactly each package's public names."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

API = Path(__file__).resolve().parents[1] / "book" / "api"


def _generator():
    spec = importlib.util.spec_from_file_location("api_generate", API / "generate.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


GEN = _generator()


@pytest.mark.parametrize("page", sorted(GEN.PAGES))
def test_page_documents_exactly_the_public_names(page):
    text = (API / f"{page}.md").read_text()
    documented = re.findall(r"^\.\. auto(?:function|class|data):: (\w+)$", text, flags=re.M)
    expected = GEN.public_names(GEN.PAGES[page][1])
    assert sorted(documented) == sorted(expected), (
        f"book/api/{page}.md is stale: run `.venv/bin/python book/api/generate.py`"
    )


def test_every_page_is_in_the_toc_and_the_index():
    toc = (API.parent / "_toc.yml").read_text()
    index = (API / "index.md").read_text()
    for page in GEN.PAGES:
        assert f"file: api/{page}\n" in toc
        assert f"<{page}>" in index


def test_engine_page_leaves_the_subpackages_names_to_their_pages():
    engine = set(GEN.public_names("nlservo"))
    assert "simulate" in engine and "keq" in engine
    assert "hopkins_plant" not in engine and "OpAmp" not in engine and "html_table" not in engine
