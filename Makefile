# Every target bootstraps a local virtualenv (.venv) on a fresh machine with Python 3.11.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
OUT    ?= results
SEEDS  ?= 20

.PHONY: reproduce reproduce-quick benchmark benchmark-quick learning test lint bench clean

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

# learning from random weights (docs/learning.md): curves of ADHDP and SAC over 5 training seeds, the
# ablation, the adaptation scenarios (needs the sb3 extra for SAC)
learning: $(VENV)/.dev
	$(BIN)/adpilot learning --out $(OUT)-learning --seeds 5 --episodes 120 --eval-every 15
	$(BIN)/adpilot learning --out $(OUT)-learning/ablation --ablation --seeds 2 --episodes 80 --eval-every 20
	$(BIN)/adpilot adapt --out $(OUT)-learning/adapt --controllers on=adhdp-trained,frozen=frozen:adhdp-trained,pid=pid-tuned,mpc=mpc-adaptive

# the suite on every core (pytest-xdist; TEST_WORKERS=1 runs it in one process)
TEST_WORKERS ?= auto
test: $(VENV)/.dev
	$(BIN)/python -m pytest -n $(TEST_WORKERS)

lint: $(VENV)/.dev
	$(BIN)/ruff check .

# the benchmarks time the Dask executor too (the dask extra)
$(VENV)/.bench: $(VENV)/.core
	$(BIN)/python -m pip install -q -e '.[dask,nonlinear]'
	touch $@

bench: $(VENV)/.bench
	$(BIN)/python benchmarks/run.py

clean:
	rm -rf $(VENV) results results-quick results-benchmark results-benchmark-quick results-learning .pytest_cache
