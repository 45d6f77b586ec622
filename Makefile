# Two entry points: `make test` and `make demo`. Both create .venv/ at the repository root if it
# is missing and install the project into it.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
CLIENTS_STAMP := $(VENV)/.installed-clients

.PHONY: test test-fast demo bench install warm clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# torch first, pinned to the CPU build, so that stable-baselines3 does not pull a CUDA build.
# Then the compile cache is warmed, so that no test or run waits for numba's first compiles.
$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet "torch==2.13.0"
	$(BIN)/python -m pip install --quiet -e ".[test,train,report]"
	$(BIN)/python -m vrd_gym.warmup
	touch $(STAMP)

# the RL libraries of tests/clients/ (the [clients] extra), for the full suite; torch named again
# so that the resolver keeps the CPU build installed above
$(CLIENTS_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet "torch==2.13.0" -e ".[test,train,report,clients]"
	touch $(CLIENTS_STAMP)

install: $(STAMP)

# compile what the sources changed since the install (loads the rest from the cache)
warm: $(STAMP)
	$(BIN)/python -m vrd_gym.warmup

# the whole suite, as CI runs it (tests/clients/ included)
test: $(CLIENTS_STAMP)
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
