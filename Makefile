# spinweb — set up, run and test.
#   make run    set up .venv and serve the API + page on 127.0.0.1:8000
#   make test   set up .venv (and system packages the tests need) and run every check and test
#   make audit  pip-audit of the installed packages (policy: docs/reliability.md)

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
HOST ?= 127.0.0.1
PORT ?= 8000
export NUMBA_CACHE_DIR ?= $(CURDIR)/.numba_cache
PYTEST_ARGS ?=

.PHONY: install run test lint format check bench clean system-deps audit

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip >/dev/null

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e '.[test]'
	touch $@

install: $(VENV)/.installed

run: install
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
	rm -rf $(VENV) .numba_cache .pytest_cache .mypy_cache .ruff_cache
