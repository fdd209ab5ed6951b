# Every target bootstraps a local virtualenv (.venv) on a fresh machine with Python 3.11.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
OUT    ?= results
SEEDS  ?= 20

.PHONY: reproduce reproduce-quick benchmark benchmark-quick learning train-policy test test-fast lint bench clean signalk

$(BIN)/activate:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(VENV)/.core: $(BIN)/activate pyproject.toml
	$(BIN)/python -m pip install -q -e .
	touch $@

# Test dependencies, including the optional extras the tests exercise (gymnasium, SB3).
# torch is pinned to 2.13.0 (a CPU build available on this machine) before SB3 pulls one in.
$(VENV)/.dev: $(VENV)/.core
	$(BIN)/python -m pip install -q -e '.[dev]'
	if $(BIN)/python -m pip install -q 'torch==2.13.0'; then \
	  $(BIN)/python -m pip install -q -e '.[sb3]'; \
	else echo "torch 2.13.0 not available here: the stable-baselines3 checks will be skipped"; fi
	touch $@

reproduce: $(VENV)/.core
	$(BIN)/adpilot reproduce --out $(OUT) --seeds $(SEEDS)

reproduce-quick: $(VENV)/.core
	$(BIN)/adpilot reproduce --out $(OUT)-quick --quick

# the nonlinear hulls' bound (CasADi/IPOPT): without it their cells are scored on the linearised LP bound
$(VENV)/.nonlinear: $(VENV)/.core
	$(BIN)/python -m pip install -q -e '.[nonlinear]'
	touch $@

# the heading-control benchmark: 15 ships × 8 manoeuvres × the baselines, leaderboard and heatmap
benchmark: $(VENV)/.nonlinear
	$(BIN)/adpilot benchmark --out $(OUT)-benchmark

benchmark-quick: $(VENV)/.core
	$(BIN)/adpilot benchmark --out $(OUT)-benchmark-quick --quick

# the learned policy for any hull (docs/learned.md): the shipped one is this command's (seed 0, ≈ 4 min)
train-policy: $(VENV)/.core
	$(BIN)/adpilot train-policy --out $(OUT)-policy/learned.json

# learning from random weights (docs/learning.md): curves of ADHDP and SAC over 5 training seeds, the
# ablation, the adaptation scenarios (needs the sb3 extra for SAC)
learning: $(VENV)/.dev
	$(BIN)/adpilot learning --out $(OUT)-learning --seeds 5 --episodes 120 --eval-every 15
	$(BIN)/adpilot learning --out $(OUT)-learning/ablation --ablation --seeds 2 --episodes 80 --eval-every 20
	$(BIN)/adpilot adapt --out $(OUT)-learning/adapt --controllers on=adhdp-trained,frozen=frozen:adhdp-trained,pid=pid-tuned,mpc=mpc-adaptive

# A real Signal K server for tests/wire/test_signalk.py (npm, into .cache/signalk; docs/wire.md).
# 2.23.0 is the newest release that runs on Node 20; --ignore-scripts skips an install-telemetry script.
SIGNALK_VERSION ?= 2.23.0
SIGNALK_DIR     ?= .cache/signalk
$(SIGNALK_DIR)/.installed:
	npm install -g --prefix $(SIGNALK_DIR) --ignore-scripts --no-audit --no-fund --loglevel=error \
	  signalk-server@$(SIGNALK_VERSION)
	touch $@

signalk: $(SIGNALK_DIR)/.installed

# the suite on every core (pytest-xdist; TEST_WORKERS=1 runs it in one process), the 30 slowest tests
# listed at the end so that every run shows where the time went; the Signal K server
# is installed first where npm is (without it, that one test says why it skipped)
TEST_WORKERS ?= auto
test: $(VENV)/.dev
	@if command -v npm >/dev/null 2>&1; then $(MAKE) --no-print-directory signalk || \
	  echo "signalk-server could not be installed: the real-server test will be skipped"; \
	else echo "npm not found: the Signal K tests will be skipped (pynmea2 still checks every sentence)"; fi
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --durations=30

# the edit loop (~35 s of pytest on 2 cores): the unit tests without the tests marked slow (over a
# second of CPU each), the engine-equivalence grids, the experiments' end-to-end runs and the wire's
# real processes, all of which `make test` and CI run
FAST_IGNORE = --ignore=tests/wire --ignore=tests/experiments --ignore=tests/sim/test_engines.py \
  --ignore=tests/sim/test_nonlinear_engines.py --ignore=tests/report/test_reproduce.py --ignore=tests/test_robustness.py \
  --ignore=tests/hardening --ignore=tests/envs
test-fast: $(VENV)/.dev
	$(BIN)/python -m pytest -n $(TEST_WORKERS) -q -m "not slow" $(FAST_IGNORE) --durations=10

lint: $(VENV)/.dev
	$(BIN)/ruff check .

# the benchmarks time the Dask executor too (the dask extra)
$(VENV)/.bench: $(VENV)/.core
	$(BIN)/python -m pip install -q -e '.[dask,nonlinear]'
	touch $@

bench: $(VENV)/.bench
	$(BIN)/python benchmarks/run.py

clean:
	rm -rf $(VENV) results results-quick results-benchmark results-benchmark-quick results-learning results-policy .pytest_cache
