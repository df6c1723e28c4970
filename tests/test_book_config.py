"""book/_config.yml stays consistent with what the build pipeline relies on."""

from pathlib import Path

import yaml

BOOK = Path(__file__).resolve().parents[1] / "book"
CONFIG = yaml.safe_load((BOOK / "_config.yml").read_text())
SPHINX = CONFIG["sphinx"]


def test_every_extra_extension_is_in_the_explicit_extension_list():
    # sphinx.config.extensions replaces Jupyter Book's defaults (to drop sphinx_thebe), so an
    # extension listed only under extra_extensions would silently not load.
    missing = set(SPHINX.get("extra_extensions", [])) - set(SPHINX["config"]["extensions"])
    assert not missing, f"add {sorted(missing)} to sphinx.config.extensions in book/_config.yml"


def test_thebe_is_not_loaded():
    assert "sphinx_thebe" not in SPHINX["config"]["extensions"]
    assert CONFIG["launch_buttons"]["thebe"] is False


def test_bibliography_extension_is_loaded_when_a_bibliography_is_configured():
    if CONFIG.get("bibtex_bibfiles"):
        assert "sphinxcontrib.bibtex" in SPHINX["config"]["extensions"]


def test_static_files_exist():
    favicon = CONFIG["html"]["favicon"]
    assert (BOOK / favicon).is_file(), favicon
    assert (BOOK / "_static" / "nlservo.css").is_file()


def test_theme_mode_is_set():
    assert SPHINX["config"]["html_context"]["default_mode"] in ("light", "dark", "auto")


def test_local_extensions_load_from_the_generated_config(tmp_path):
    # make book builds from a config written into book/_build/ (tools/execute_book.py
    # --write-config); Jupyter Book resolves local_extensions against that file's folder, so the
    # written paths must be absolute and name the extension's module.
    import importlib.util
    import sys

    spec = importlib.util.spec_from_file_location(
        "execute_book_cfg", BOOK.parent / "tools" / "execute_book.py"
    )
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    written = yaml.safe_load(mod.write_build_config(tmp_path / "_config.yml").read_text())
    local = written["sphinx"]["local_extensions"]
    assert local == {n: str((BOOK / p).resolve()) for n, p in SPHINX["local_extensions"].items()}
    for name, folder in local.items():
        assert (Path(folder) / f"{name}.py").is_file()
        assert name in SPHINX["config"]["extensions"]


def test_numpydoc_cached_renders_as_numpydoc():
    # The cached template gives the same reST as numpydoc's own get_doc_object.
    import sys

    from numpydoc import docscrape_sphinx

    import nlservo

    sys.path.insert(0, str(BOOK / "_ext"))
    try:
        import numpydoc_cached
    finally:
        sys.path.remove(str(BOOK / "_ext"))
    for obj in (nlservo.simulate, nlservo.Relay, nlservo.Saturation.describing_function):
        what = "class" if isinstance(obj, type) else "function"
        ours = str(numpydoc_cached.get_doc_object(obj, what, config={}))
        theirs = str(docscrape_sphinx.get_doc_object(obj, what, config={}))
        assert ours == theirs and len(ours) > 200
