# ddmrc: build the book and run the tests in a project-local virtual environment.
#
#   make venv    create .venv (python3.11) and install environment.txt + ddmrc (editable)
#   make book    execute every notebook and build the book into _build/html (warnings are errors)
#   make test    unit tests (tests/), nbval on every notebook (notebooks/*.ipynb), the full book
#                build (executes every notebook again, warnings are errors; writes the reproduction
#                records the generated status page shows) and the browser check of the built book
#   make book-check  a -W build of the book without executing notebooks (fast check of the prose)
#   make clean   remove build and test artefacts (keeps .venv and the simulation caches;
#                `make distclean` removes those too)

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help

PYTHON ?= python3.11
VENV   := .venv
BIN    := $(CURDIR)/$(VENV)/bin
# The stamp lives inside the venv, so deleting .venv also forgets that it was installed.
STAMP  := $(VENV)/.ddmrc-installed.stamp

# Every recipe sees the venv first on PATH, so `python`, `jupyter` and the Jupyter kernel named
# "python3" (the kernelspec our notebooks carry) all resolve to .venv/bin/python. Jupyter looks
# for kernelspecs in the environment before the user's ~/.local/share/jupyter.
export PATH := $(BIN):$(PATH)
export VIRTUAL_ENV := $(CURDIR)/$(VENV)
export JUPYTER_PREFER_ENV_PATH := 1
export PIP_DISABLE_PIP_VERSION_CHECK := 1
# Headless matplotlib for plain Python (unit tests, scripts). Notebook kernels must keep
# ipykernel's inline backend, otherwise figures are not captured into the book: ipykernel only
# installs it when MPLBACKEND is unset, so notebook commands run with MPLBACKEND removed.
export MPLBACKEND := Agg
NB_ENV := env -u MPLBACKEND

# Notebook cells may run Monte Carlo studies: allow 30 min per cell (the book uses the same limit).
NB_CELL_TIMEOUT := 1800

BOOK_TOC   ?= book/_toc.yml
BOOK_FLAGS := --path-output . --config book/_config.yml --toc $(BOOK_TOC) -W --keep-going --all

.PHONY: help venv book book-check test unit nbval lint doctest benchmarks clean distclean

help:
	@echo "make venv | book | book-check | browser | test | unit | nbval | lint | doctest | benchmarks | clean | distclean"

venv: $(STAMP)

$(STAMP): environment.txt pyproject.toml
	@if [ ! -x "$(BIN)/python" ]; then \
	    echo "Creating $(VENV) with $(PYTHON)"; \
	    $(PYTHON) -m venv $(VENV); \
	fi
	$(BIN)/python -m pip install -r environment.txt
	$(BIN)/python -m pip install -e .
	touch $@

# Build from the repository root so that toc paths need no "../". --all re-reads every page:
# with an incremental build, warnings of unchanged pages would not be re-emitted and -W would
# pass on a stale environment.
book: venv
	$(NB_ENV) $(BIN)/jupyter-book build . $(BOOK_FLAGS)

# Unit tests, notebooks, the book and the browser check always all run; `make test` fails if any
# fails. nbval checks the notebooks' numbers; the book build executes them again (figures are made
# at build time, and the generated pages need records from this run) and the browser check opens
# every page of that build in headless Chromium.
test: venv
	@status=0; \
	$(MAKE) --no-print-directory unit || status=1; \
	$(MAKE) --no-print-directory nbval || status=1; \
	{ $(MAKE) --no-print-directory book && $(MAKE) --no-print-directory browser; } || status=1; \
	if [ $$status -ne 0 ]; then echo "make test: FAILED (see above)"; fi; \
	exit $$status

# Hypothesis runs derandomised (profile "ci", tests/conftest.py): the same examples on every run, so
# CI is reproducible; `HYPOTHESIS_PROFILE=thorough make unit` explores more.
unit: venv
	HYPOTHESIS_PROFILE=$${HYPOTHESIS_PROFILE:-ci} $(BIN)/pytest tests

# --nbval-lax: every cell must run without error; outputs are compared only for cells marked
# "# NBVAL_CHECK_OUTPUT". --nbval-current-env: run the kernel with this venv's python whatever
# kernelspec the notebook names.
nbval: venv
	$(NB_ENV) $(BIN)/pytest --nbval-lax --nbval-current-env \
	    --nbval-cell-timeout=$(NB_CELL_TIMEOUT) notebooks

# The book's prose, API page and notebook sources built with -W but without executing the
# notebooks (nbval executes them): catches docstring and markup warnings in CI in seconds.
book-check: venv
	@mkdir -p _build/check
	sed 's/execute_notebooks: force/execute_notebooks: "off"/' book/_config.yml > _build/check/_config.yml
	$(NB_ENV) $(BIN)/jupyter-book build . --path-output _build/check --config _build/check/_config.yml \
	    --toc $(BOOK_TOC) -W --keep-going --all

# Open every page of the built book (_build/html, from `make book`) in headless Chromium (Debian's
# chromium on PATH, driven by Playwright; no browser download): no console errors, no request
# leaving 127.0.0.1, MathJax typeset, figures loaded, internal links and #fragments resolve.
# Screenshots and browser_check.json go to _build/artefacts.
.PHONY: browser
browser: venv
	$(BIN)/python tools/browser_check.py _build/html --artefacts _build/artefacts

lint: venv
	$(BIN)/ruff check .

# The book's Performance page: benchmarks/run_all.py measures every comparison in one run (about 40
# minutes, on a quiet machine) and regenerates book/performance_results.md and its figures.
benchmarks: venv
	$(BIN)/python benchmarks/run_all.py

# Run the Examples sections of the docstrings (not part of `make test`).
doctest: venv
	$(BIN)/pytest --doctest-modules ddmrc

clean:
	rm -rf _build .pytest_cache .hypothesis .jupyter_cache .ruff_cache *.egg-info
	find . -path ./$(VENV) -prune -o \( -name __pycache__ -o -name .ipynb_checkpoints \) \
	    -type d -print -exec rm -rf {} +

# Also drops the joblib caches of Monte Carlo simulations (.ddmrc_cache, wherever a notebook ran).
distclean: clean
	find . -path ./$(VENV) -prune -o -name .ddmrc_cache -type d -print -exec rm -rf {} +
	rm -rf $(VENV)
