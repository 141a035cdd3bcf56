# Every target runs inside .venv, made by `make install`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
export OMP_NUM_THREADS ?= 1
export OPENBLAS_NUM_THREADS ?= 1
export MKL_NUM_THREADS ?= 1

.PHONY: install test test-all lint bench-env bench-learners bench-costs demo

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# torch first, pinned: on this bench's machines the CPU build of 2.13.0 lies on disk; an unpinned
# torch would pull a multi-GB CUDA build. Installed once: the stamp is remade when pyproject.toml
# changes (delete it, or the venv, to install again).
STAMP := $(VENV)/.installed

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet "torch==2.13.0" || $(BIN)/pip install --quiet "torch>=2.3"
	$(BIN)/pip install --quiet -e ".[dev,ray]"
	touch $(STAMP)

install: $(STAMP)

# the fast lane: unit and contract tests on both cores
test: install
	$(BIN)/python -m pytest -q -n 2 -m "not slow"

# every test, the slow integration tests too (what CI runs), with the 25 slowest listed
test-all: install
	$(BIN)/python -m pytest -q -n 2 --durations=25

lint: install
	$(BIN)/ruff check suite tests tools
	$(BIN)/ruff format --check suite tests tools
	$(BIN)/mypy suite

bench-env: install
	$(BIN)/python -m suite.bench env

bench-learners: install
	$(BIN)/python -m suite.bench learners

bench-costs: install
	$(BIN)/python -m suite.bench costs

demo: install
	$(BIN)/python -m suite.study distribution --quick --workers 2
