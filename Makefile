# pneuhaptic: two commands on a fresh machine, `make demo` and `make test`.
# Both install the exact versions in requirements/requirements-lock.txt with uv (`uv pip
# sync`: nothing more, nothing less; `make lock` re-resolves it on purpose; `make
# test-latest` runs the suite on a fresh resolution to see upstream breakage early).
# pyproject.toml keeps the lower bounds for installing pneuhaptic elsewhere.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
LOCK := requirements/requirements-lock.txt
STAMP := $(VENV)/.installed
# the installer, at the version the lock pins (the lock lists it so that sync keeps it)
UV_VERSION := $(shell sed -n 's/^uv==//p' $(LOCK))
# numba's compiled kernels and pneuhaptic's generated loops, shared by demo, test and bench
export NUMBA_CACHE_DIR ?= $(CURDIR)/$(VENV)/numba-cache
# Python's own bytecode cache: an environment that sets PYTHONDONTWRITEBYTECODE (as some
# containers do) makes every process compile its ~1,500 imported modules from source again,
# about 5 CPU-s each for the CLI, every test worker and every pool worker; `make` keeps the
# cache (written once, on first import, beside the sources and in the virtual environment)
unexport PYTHONDONTWRITEBYTECODE

.PHONY: demo test check test-latest lock bench bench-all docs lint clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check uv==$(UV_VERSION)

# the lock pins pip and the build backend too: the package is built without isolation
$(STAMP): pyproject.toml $(LOCK) | $(BIN)/python
	$(BIN)/uv pip sync --quiet --python $(BIN)/python $(LOCK)
	$(BIN)/uv pip install --quiet --python $(BIN)/python --no-deps --no-build-isolation -e .
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/pneuhaptic reproduce --out results

test: $(STAMP)
	@$(MAKE) --no-print-directory check VENV=$(VENV)

# the suite on an installed environment (VENV=...): ruff, mypy, the import contracts, pytest
check:
	$(BIN)/ruff check src tests benchmarks tools examples
	$(BIN)/mypy
	$(BIN)/python -m pytest -q

# a fresh resolution of pyproject.toml's ranges (newest releases), in its own environment
test-latest:
	rm -rf .venv-latest
	$(PY) -m venv .venv-latest
	.venv-latest/bin/python -m pip install --quiet --upgrade pip
	.venv-latest/bin/python -m pip install --quiet --upgrade -e ".[test,docs]"
	@$(MAKE) --no-print-directory check VENV=.venv-latest

# re-resolve the lock on purpose (newest releases within pyproject.toml's ranges)
lock:
	$(PY) -m venv .venv-lock
	.venv-lock/bin/python -m pip install --quiet uv==$(or $(UV_VERSION),0.13.15)
	.venv-lock/bin/uv pip compile --upgrade --quiet pyproject.toml requirements/tools.in \
	    --extra test --extra docs --python-version 3.11 --python-platform x86_64-manylinux_2_28 \
	    -o $(LOCK)
	@echo "lock: $(LOCK) rewritten; run make test before committing it"

docs: $(STAMP)
	PNEUHAPTIC_QUICK=1 MPLBACKEND=Agg $(BIN)/sphinx-build -q -W --keep-going -b html docs docs/_build/html
	@echo "docs: docs/_build/html/index.html"

# the whole chain on every plant of the zoo (src/pneuhaptic/data/zoo/): results/zoo/zoo.html
.PHONY: zoo
zoo: $(STAMP)
	$(BIN)/pneuhaptic zoo --quick --out results/zoo

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py

bench-all: $(STAMP)
	$(BIN)/python benchmarks/run.py --all

clean:
	rm -rf $(VENV) .venv-latest .venv-lock results .pytest_cache .ruff_cache docs/_build docs/generated docs/auto_examples
