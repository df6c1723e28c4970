"""numpydoc, with its docstring template compiled once per build instead of once per object.

numpydoc 1.11's ``docscrape_sphinx.get_doc_object`` builds a new jinja environment and compiles
``numpydoc_docstring.rst`` for every object it documents: about 1,250 compilations for the API
pages, a tenth of the book build. ``numpydoc.numpydoc.setup`` takes the ``get_doc_object`` to use
(its ``get_doc_object_`` argument); this extension passes one that reuses the compiled template.
The rendered docstrings are the same: only the template's compilation is shared.

List ``numpydoc_cached`` in the book's extensions instead of ``numpydoc``.
"""

from __future__ import annotations

import os

from jinja2 import FileSystemLoader
from jinja2.sandbox import SandboxedEnvironment
from numpydoc import docscrape, docscrape_sphinx, numpydoc
from sphinx.jinja2glue import BuiltinTemplateLoader

_TEMPLATE_DIRS = [os.path.join(os.path.dirname(docscrape_sphinx.__file__), "templates")]
_compiled: dict[int, tuple[object, object]] = {}  # id(builder) -> (builder, template)


def _template(builder):
    hit = _compiled.get(id(builder))
    if hit is not None and hit[0] is builder:
        return hit[1]
    if builder is not None:  # the builder's template path first, as numpydoc does
        loader = BuiltinTemplateLoader()
        loader.init(builder, dirs=_TEMPLATE_DIRS)
    else:
        loader = FileSystemLoader(_TEMPLATE_DIRS)
    template = SandboxedEnvironment(loader=loader).get_template("numpydoc_docstring.rst")
    _compiled[id(builder)] = (builder, template)
    return template


def get_doc_object(obj, what=None, doc=None, config=None, builder=None):
    """``numpydoc.docscrape_sphinx.get_doc_object`` with the compiled template reused."""
    config = {} if config is None else config
    config["template"] = _template(builder)
    return docscrape.get_doc_object(
        obj,
        what=what,
        doc=doc,
        config=config,
        class_doc=docscrape_sphinx.SphinxClassDoc,
        func_doc=docscrape_sphinx.SphinxFunctionDoc,
        obj_doc=docscrape_sphinx.SphinxObjDoc,
    )


def setup(app):
    return numpydoc.setup(app, get_doc_object_=get_doc_object)
