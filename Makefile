# Two entry points: `make test` and `make demo`. Both create .venv/ at the repository root if it
# is missing and install the project into it.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: test test-fast demo bench install clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# torch first, pinned to the CPU build, so that stable-baselines3 does not pull a CUDA build.
$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet "torch==2.13.0"
	$(BIN)/python -m pip install --quiet -e ".[test,train,report]"
	touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q

# the quick tier for development: no slow study, no training
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow and not training"

demo: $(STAMP)
	$(BIN)/python -m experiments.demo --out results

bench: $(STAMP)
	$(BIN)/python -m experiments.bench_physics

clean:
	rm -rf $(VENV) results .pytest_cache
