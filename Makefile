# spinweb — set up, run and test.
#   make run    set up .venv (runtime only), compile the numba kernels, serve the API + page
#               on 127.0.0.1:8000 (make run PORT=8123 HOST=0.0.0.0 for another address)
#   make test   set up .venv with the test extras (and the system packages the tests need) and
#               run every check and test
#   make audit  pip-audit of the installed packages (policy: docs/reliability.md)
#
# Compiled numba kernels are cached where spinweb puts them by default,
# $XDG_CACHE_HOME/spinweb/numba (~/.cache/spinweb/numba): one cache for make, the CLI and
# the server. Set NUMBA_CACHE_DIR to use another.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
HOST ?= 127.0.0.1
PORT ?= 8000
PYTEST_ARGS ?=

.PHONY: install install-runtime run test lint format check bench clean system-deps audit

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip >/dev/null

# the runtime only (what make run needs)
$(VENV)/.runtime: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e .
	touch $@

# the runtime and the test extras (Playwright, mypy, schemathesis, ...)
$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e '.[test]'
	touch $@ $(VENV)/.runtime

install: $(VENV)/.installed

install-runtime: $(VENV)/.runtime

# compile (or load) every numba kernel before serving, so no request pays the compile time
run: install-runtime
	$(BIN)/python -m spinweb.jobs.warm
	$(BIN)/spinweb serve --host $(HOST) --port $(PORT)

lint: install
	$(BIN)/ruff check backend tests
	$(BIN)/ruff format --check backend tests
	$(BIN)/mypy
	$(BIN)/lint-imports

format: install
	$(BIN)/ruff format backend tests
	$(BIN)/ruff check --fix backend tests

# system packages the tests need (servers, browser, container tools), installed where missing
system-deps:
	@for f in scripts/system-deps-*.sh; do [ ! -f "$$f" ] || bash "$$f" || exit 1; done

test: install lint system-deps
	$(BIN)/python -m pytest $(PYTEST_ARGS)

# known vulnerabilities fail; an unreachable vulnerability service is reported, not failed
audit: install
	$(BIN)/python scripts/audit.py $(BIN)/pip-audit

bench: install
	$(BIN)/python tests/benchmarks/bench_analytical.py

clean:
	rm -rf $(VENV) .numba_cache .pytest_cache .mypy_cache .ruff_cache  # .numba_cache: older makes
