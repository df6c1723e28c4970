# nlservo: two commands for a newcomer, `make book` and `make test`.
# Everything runs inside the project's own virtual environment (.venv), created on demand
# from the pinned set in constraints.txt, so a fresh machine needs nothing else.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# Headless plotting for scripts, benchmarks and tests. The notebooks' kernels get the inline
# backend instead (tools/execute_book.py sets it, and so does NB_ENV below), so figures show.
export MPLBACKEND := Agg
export PYTHONHASHSEED := 0
# Small dense matrices: multithreaded BLAS only adds contention on the 2-core machines.
export OPENBLAS_NUM_THREADS := 1
export OMP_NUM_THREADS := 1

BUILD  := book/_build
# What every notebook kernel sees, also when the book build itself executes one.
NB_ENV := MPLBACKEND=module://matplotlib_inline.backend_inline NLSERVO_CLAIMS_DIR=$(CURDIR)/$(BUILD)/claims

.PHONY: help install book test check-book lint bench clean

help:
	@echo "make book        execute the notebooks (cached) and build the HTML book into book/_build/html"
	@echo "make test        unit, property and doctests, the browser check's self-test, every notebook executed"
	@echo "make check-book  open every page of the built book in headless Chromium and check it"
	@echo "make install | lint | bench | clean"

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e ".[test,book]"
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $(STAMP)

install: $(STAMP)

# Notebooks first: tools/execute_book.py executes each notebook whose code, src/, data/ or
# constraints.txt changed (two at a time, the claims page after the chapters) into
# book/_build/.jupyter_cache, then the build reads that cache (execute_notebooks: cache).
# The HTML and doctrees are rebuilt from scratch each time, so every warning is reported.
# -W: warnings are errors; -n: nitpicky cross-references; --keep-going: report them all.
book: $(STAMP)
	$(BIN)/python tools/execute_book.py
	$(BIN)/python tools/execute_book.py --write-config $(BUILD)/_config.yml >/dev/null
	rm -rf $(BUILD)/html $(BUILD)/.doctrees $(BUILD)/jupyter_execute
	$(NB_ENV) $(BIN)/jupyter-book build book --config $(BUILD)/_config.yml --warningiserror --nitpick --keep-going

# Unit, property and doctests on two workers; tests/test_notebooks.py executes every notebook
# (into the same cache, so a following `make book` executes nothing). It is collected first
# (tests/conftest.py) and --no-loadscope-reorder keeps it first: one worker starts the notebooks
# (two kernels) at once while the other runs the rest. --dist loadgroup hands out the other
# tests one at a time (a file's tests can go to both workers, so the two finish together); only
# the xdist_group files (the notebooks, the browser check's planted site) stay on one worker.
test: $(STAMP)
	$(BIN)/python -m pytest -p no:cacheprovider -n 2 --dist loadgroup --no-loadscope-reorder

# Needs a built book (make book) and Debian's chromium (apt-get install -y chromium).
check-book: $(STAMP)
	$(BIN)/python tools/check_book.py

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks book tools
	$(BIN)/ruff format --check src tests benchmarks tools

bench: $(STAMP)
	$(BIN)/python benchmarks/run_all.py

clean:
	rm -rf book/_build .pytest_cache .hypothesis build src/*.egg-info
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
