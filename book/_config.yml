# Jupyter Book 1 (Sphinx + MyST-NB). Everything here works offline.
title: "nlservo: two 1960s nonlinear-servo theses, re-derived"
author: "the nlservo developers"
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns: [_build, "**.ipynb_checkpoints", ".hypothesis"]

execute:
  # A direct `jupyter-book build` re-executes every notebook (force). `make book` builds with
  # `execute_notebooks: cache` instead (tools/execute_book.py writes that variant of this file):
  # tools/execute_book.py first executes every notebook once, two at a time, into
  # _build/.jupyter_cache, keyed on each notebook's code and wiped whenever src/, data/ or
  # constraints.txt change, so the build reads outputs that are never stale.
  execute_notebooks: force
  timeout: 600
  allow_errors: false
  stderr_output: error
  exclude_patterns: []

bibtex_bibfiles:
  - references.bib

parse:
  myst_enable_extensions: [amsmath, dollarmath, colon_fence, deflist, substitution]

html:
  # book/_static/*.css (nlservo.css: tables, wide content, math) is registered automatically.
  favicon: "_static/favicon.svg"
  use_issues_button: false
  use_repository_button: false
  use_edit_page_button: false
  use_multitoc_numbering: true
  extra_footer: "Built offline from the theses' tables in data/ and the nlservo library."

launch_buttons:
  notebook_interface: classic
  binderhub_url: ""
  jupyterhub_url: ""
  thebe: false
  colab_url: ""

latex:
  latex_documents:
    targetname: nlservo.tex


sphinx:
  extra_extensions:
    - sphinx-mathjax-offline
    - sphinx.ext.autodoc
    - sphinx.ext.autosummary
    - numpydoc_cached
  # numpydoc with its docstring template compiled once per build (book/_ext/numpydoc_cached.py).
  # tools/execute_book.py --write-config makes this path absolute for the generated config.
  local_extensions:
    numpydoc_cached: _ext
  config:
    # Jupyter Book's default extensions without sphinx_thebe (thebe is off; its script declared
    # THEBE_JS_URL twice, a console error on every page). This list replaces the defaults, so an
    # extension added under extra_extensions must be added here too.
    extensions:
      - sphinx_togglebutton
      - sphinx_copybutton
      - myst_nb
      - jupyter_book
      - sphinx_comments
      - sphinx_external_toc
      - sphinx.ext.intersphinx
      - sphinx_design
      - sphinx_book_theme
      - sphinx-mathjax-offline
      - sphinxcontrib.bibtex
      - sphinx.ext.autodoc
      - sphinx.ext.autosummary
      - numpydoc_cached
    # The theme's colour mode on a first visit (unset, its script logs "invalid theme mode").
    html_context:
      default_mode: light
    nb_execution_raise_on_error: true
    nb_execution_show_tb: true
    nb_execution_timeout: 600
    nb_merge_streams: true
    # Markdown that a code cell emits is parsed as MyST (math, roles), not plain CommonMark.
    nb_render_markdown_format: myst
    numfig: true
    # API reference (book/api/, written by book/api/generate.py): autodoc + numpydoc, offline.
    autosummary_generate: false
    autodoc_typehints: none
    autodoc_member_order: bysource
    numpydoc_show_class_members: false
    numpydoc_class_members_toctree: false
    numpydoc_attributes_as_param_list: false
    numpydoc_xref_param_type: false
    # Types of other libraries (numpy, scipy, python-control): no inventories offline.
    nitpick_ignore_regex:
      - ["py:.*", "(numpy|np|scipy|control|matplotlib)\\..*"]
      # a choice of literal values ({"a", "b"}) and "mapping of str to float" are not classes
      - ["py:class", "[\"{'].*|.*[\"}']"]
      - ["py:class", ".* to .*"]
      - ["py:class", "(array_like|ndarray|MaskedArray|callable|optional|sequence|mapping|iterable|scalar|array|Generator|TransferFunction|StateSpace|LTI)"]
    html_show_copyright: false
    intersphinx_mapping: {}
    mathjax3_config: {}
    suppress_warnings: ["mystnb.unknown_mime_type"]
    html_theme_options:
      navigation_with_keys: false
      # .ipynb / source / print-to-PDF links: files of the book itself, so they work offline.
      use_download_button: true
      use_fullscreen_button: false
      launch_buttons: {}
