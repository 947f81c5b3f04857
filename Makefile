# attn: one command sets up, one runs the main job, one runs the tests.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: install test bench lint simulate sweep reproduce-figures clean

install:  ## create .venv and install attn with its test tools
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet -e '.[dev]'
	@$(BIN)/attn --version

test:  ## run the test suite (exit code 5, "no tests collected", counts as a failure)
	$(BIN)/python -m pytest -q; rc=$$?; if [ $$rc -eq 5 ]; then echo "pytest collected no tests" >&2; exit 1; fi; exit $$rc

bench:  ## print the speed figures: simulator, evaluation, ARVI
	$(BIN)/python benchmarks/bench_env.py
	$(BIN)/python benchmarks/bench_eval.py
	$(BIN)/python benchmarks/bench_arvi.py
	$(BIN)/python benchmarks/bench_train.py

lint:
	$(BIN)/ruff check attn_cli hydra_plugins tests benchmarks

simulate:  ## roll out random actions in the simulator
	$(BIN)/attn simulate

sweep:  ## the main job on embedded defaults: every paper configuration, random, greedy and attn
	$(BIN)/attn eval sweep

FIGURES ?= outputs/figures
reproduce-figures:  ## the paper's sweeps with every agent; all tables and figures in $(FIGURES)
	$(BIN)/attn eval sweep sweep=paper
	$(BIN)/attn eval aggregate outputs/sweeps/paper --out $(FIGURES)

clean:
	rm -rf $(VENV) outputs multirun .pytest_cache .hypothesis .ruff_cache
