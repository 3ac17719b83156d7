# make run   -- create .venv, install mlncla, run the main job on the bundled data
# make test  -- create .venv, install mlncla with its test extras, run ruff, mypy and pytest,
#              and pytest again on Python 3.10 (the oldest supported) when one is installed;
#              the dashboard's browser tests need headless Chromium: installed from Debian's
#              packages when run as root, skipped (saying so) otherwise
# make docs  -- the documentation site with the API reference from the docstrings (site/),
#              mkdocs in strict mode: any warning fails the build
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
# the first Python 3.10 that runs: on PATH, or one that pyenv installed
PYTHON310 ?= $(shell for p in python3.10 $(HOME)/.pyenv/versions/3.10*/bin/python3.10; do \
	$$p -c "" 2>/dev/null && { echo $$p; break; }; done)
VENV310 := .venv310
DATA   := src/mlncla/datasets/zhu2014

.PHONY: run test lint typecheck browser pytest pytest-py310 docs clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

# The main job: the paper's "learning new constants" experiment, quick preset (20 runs).
run: $(VENV)/.installed
	$(BIN)/mlncla experiment constants --preset quick --jobs 2 --out results/constants

lint: $(VENV)/.installed
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks

typecheck: $(VENV)/.installed
	$(BIN)/mypy

# Headless Chromium and its WebDriver for tests/service/dashboard/test_browser.py.
browser:
	@if command -v chromedriver >/dev/null 2>&1 && \
		{ command -v chromium || command -v chromium-browser || command -v google-chrome; } >/dev/null 2>&1; then \
		:; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
		echo "installing Debian's chromium and chromium-driver for the browser tests"; \
		{ apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
			chromium chromium-driver; } >/dev/null \
		|| echo "could not install chromium: the browser tests will be skipped"; \
	else \
		echo "no headless Chromium: the browser tests will be skipped" \
			"(install the packages chromium and chromium-driver, or run make test as root)"; \
	fi

# The suite runs on every core (pytest-xdist); the tests that bound wall-clock time run
# afterwards on their own, so that the parallel run cannot slow them down.
PYTEST_PARALLEL := -n auto --maxprocesses 4 -m "not timing"
PYTEST_TIMING   := -m timing

pytest: $(VENV)/.installed browser
	$(BIN)/pytest $(PYTEST_PARALLEL)
	$(BIN)/pytest $(PYTEST_TIMING)

pytest-py310: $(VENV)/.installed
	@if [ -z "$(PYTHON310)" ]; then \
		echo "no Python 3.10 interpreter here: the tests ran on Python 3.11 only"; \
	else \
		set -e; \
		test -x $(VENV310)/bin/python || $(PYTHON310) -m venv $(VENV310); \
		$(VENV310)/bin/python -m pip install --quiet --upgrade pip; \
		$(VENV310)/bin/python -m pip install --quiet -e '.[test]'; \
		$(VENV310)/bin/pytest -p no:cacheprovider $(PYTEST_PARALLEL); \
		$(VENV310)/bin/pytest -p no:cacheprovider $(PYTEST_TIMING); \
	fi

test: lint typecheck pytest pytest-py310

$(VENV)/.docs-installed: $(VENV)/.installed pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[docs]'
	touch $@

docs: $(VENV)/.docs-installed
	$(BIN)/mkdocs build --strict

clean:
	rm -rf $(VENV) $(VENV310) build dist site .pytest_cache .mypy_cache .ruff_cache .hypothesis
