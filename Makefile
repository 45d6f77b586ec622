# Two entry points: `make test` and `make demo` (and `make lint`, the static checks CI runs). Both create .venv/ at the repository root if it
# is missing and install the project into it. `make test` also creates .venv-rllib/ (RLlib
# pins its own Gymnasium, so it gets an environment of its own) and runs the RLlib tests there.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
CLIENTS_STAMP := $(VENV)/.installed-clients
LINT_STAMP := $(VENV)/.installed-lint
RLLIB_VENV := .venv-rllib
RLLIB_BIN := $(RLLIB_VENV)/bin
RLLIB_STAMP := $(RLLIB_VENV)/.installed
# in the RLlib environment: RLlib itself, and the environments on RLlib's Gymnasium
RLLIB_TESTS := tests/rllib tests/test_env.py tests/test_vector_env.py tests/test_rollout.py

.PHONY: test test-fast test-rllib rllib lint demo bench install warm clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# torch first, pinned to the CPU build, so that stable-baselines3 does not pull a CUDA build.
# Then the compile cache is warmed, so that no test or run waits for numba's first compiles.
$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet "torch==2.13.0"
	$(BIN)/python -m pip install --quiet -e ".[test,train,report,ray]"
	$(BIN)/python -m vrd_gym.warmup
	touch $(STAMP)

# the RL libraries of tests/clients/ (the [clients] extra), for the full suite; torch named again
# so that the resolver keeps the CPU build installed above
$(CLIENTS_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet "torch==2.13.0" -e ".[test,train,report,ray,clients]"
	touch $(CLIENTS_STAMP)

# the linters (the [dev] extra, pinned); torch named again to keep the CPU build
$(LINT_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet "torch==2.13.0" -e ".[test,train,report,ray,dev]"
	touch $(LINT_STAMP)

$(RLLIB_BIN)/python:
	$(PYTHON) -m venv $(RLLIB_VENV)
	$(RLLIB_BIN)/python -m pip install --quiet --upgrade pip

# The same order: torch's CPU build first, then the project with RLlib (and its Gymnasium);
# the warm-up loads the compile cache .venv filled (the same numba) or fills it.
$(RLLIB_STAMP): $(RLLIB_BIN)/python pyproject.toml
	$(RLLIB_BIN)/python -m pip install --quiet "torch==2.13.0"
	$(RLLIB_BIN)/python -m pip install --quiet -e ".[rllib]" "pytest>=8"
	$(RLLIB_BIN)/python -m vrd_gym.warmup
	touch $(RLLIB_STAMP)

rllib: $(RLLIB_STAMP)

install: $(STAMP)

# compile what the sources changed since the install (loads the rest from the cache)
warm: $(STAMP)
	$(BIN)/python -m vrd_gym.warmup

# the whole suite, as CI runs it (tests/clients/ included), then the RLlib tests in their own
# environment
test: $(CLIENTS_STAMP) $(RLLIB_STAMP)
	$(BIN)/python -m pytest -q
	$(RLLIB_BIN)/python -m pytest -q $(RLLIB_TESTS)

# the RLlib tests alone
test-rllib: $(RLLIB_STAMP)
	$(RLLIB_BIN)/python -m pytest -q $(RLLIB_TESTS)

# the static checks, as CI runs them (settings in pyproject.toml): ruff, mypy on vrd_gym, and
# the import contracts of docs/architecture.md (each room imports only the rooms below it)
lint: $(LINT_STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy
	$(BIN)/lint-imports

# the quick tier for development: no slow study, no training
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow and not training"

demo: $(STAMP)
	$(BIN)/python -m experiments.demo --out results

bench: $(STAMP)
	$(BIN)/python -m experiments.bench_physics

clean:
	rm -rf $(VENV) $(RLLIB_VENV) results .pytest_cache
