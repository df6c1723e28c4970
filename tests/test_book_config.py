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
