# attn: one command sets up, one runs the main job, one runs the tests.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: install test bench lint simulate sweep reproduce-figures train-models clean results \
	results-tracking results-rates results-baselines results-search results-arvi \
	results-arvi-large results-arvi-budget results-curves

install:  ## create .venv and install attn with its test tools
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet -e '.[dev]'
	@$(BIN)/attn --version

test:  ## run the test suite (exit code 5, "no tests collected", counts as a failure)
	$(BIN)/python -m pytest -q; rc=$$?; if [ $$rc -eq 5 ]; then echo "pytest collected no tests" >&2; exit 1; fi; exit $$rc

bench:  ## print the speed figures: simulator, evaluation, rendering and videos, ARVI, training
	$(BIN)/python benchmarks/bench_env.py
	$(BIN)/python benchmarks/bench_vec.py
	$(BIN)/python benchmarks/bench_eval.py
	$(BIN)/python benchmarks/bench_render.py
	$(BIN)/python benchmarks/bench_arvi.py
	$(BIN)/python benchmarks/bench_train.py
	$(BIN)/python benchmarks/bench_ppo.py

lint:
	$(BIN)/ruff check attn_cli hydra_plugins tests benchmarks experiments

simulate:  ## roll out random actions in the simulator
	$(BIN)/attn simulate

sweep:  ## the main job on embedded defaults: every paper configuration, random, greedy and attn
	$(BIN)/attn eval sweep

FIGURES ?= outputs/figures
# recovery.png (in-sight jobs) and visit_freq_map.png (sweep=scanned_area, run into the paper
# sweep's folder) are rendered from the jobs' stored episode traces; index.html holds it all.
reproduce-figures:  ## the paper's sweeps with every agent; all tables and figures in $(FIGURES)
	$(BIN)/attn eval sweep sweep=paper
	$(BIN)/attn eval sweep sweep=scanned_area hydra.sweep.dir=outputs/sweeps/paper/scanned_area
	$(BIN)/attn eval aggregate outputs/sweeps/paper --out $(FIGURES)

TRAIN := outputs/train/shipped
# The shipped models are the ATTN network cloned from a hand-written teacher (docs/training.md):
# the cross-entropy demonstration loss alone on the teacher's steps, then 2 DAgger rounds
# labelled by the teacher without its goal memory (each followed by a refit on everything so
# far), a collision flag in the network's input, half of every batch mirrored left-right and a
# margin 4 wider for the moves that would collide; 500 Deep ADFQ steps, and validation on 50
# episodes per task picks the model (it picked the pre-trained one, step 0, for every run).
CLONE_RECIPE := agent.dueling=true teacher_fraction=0.5 agent.demo_margin=0.8 \
	agent.demo_loss=cross_entropy teacher_memory=false agent.collision_input=true \
	pretrain_td=false dagger_rounds=2 total_steps=500 agent.mirror=0.5 agent.collision_margin=4
# Single target (RESULTS.md; how the recipe grew: docs/experiments.md, 2026-12-18 to 2026-12-20):
# 120,000 steps of the map-aware searcher, its search goals discounted over 5 m instead of 10
# and its moves kept off the cells next to the walls' margin (edge_cost 0.5 m), fits of
# 40,000 steps, DAgger rounds of 40,000; 30 % of the training episodes (demonstrations and
# DAgger rounds) start as the discovery task does (the target lost behind obstacles).
SHIPPED_RECIPE := $(CLONE_RECIPE) teacher=search demo_steps=120000 dagger_steps=40000 \
	pretrain_steps=40000 +teacher_options.discount_dist=5 +teacher_options.edge_cost=0.5 \
	episode_mix.discovery=0.3
# Two targets (RESULTS.md; docs/experiments.md, 2026-12-19, c1454e5): 60,000 steps of the
# watcher (agent=watch), fits of 20,000 steps, DAgger rounds of 20,000.
TWO_TARGET_RECIPE := $(CLONE_RECIPE) env=two_target teacher=watch demo_steps=60000 \
	dagger_steps=20000 pretrain_steps=20000
# 3 runs at once: each holds about 5 GB (200,000 labelled states); TRAIN_JOBS=2 needs less memory, more time
TRAIN_JOBS ?= 3
train-models:  ## retrain the shipped ATTN models (3 seeds of the recipe above + two targets; ~2.5-3 h on 2 idle cores)
	$(BIN)/attn train -m seed=0,1,2 $(SHIPPED_RECIPE) hydra/launcher=local n_jobs=$(TRAIN_JOBS) resume=auto progress=false hydra.sweep.dir=$(TRAIN)/single_target
	$(BIN)/attn train seed=0 $(TWO_TARGET_RECIPE) resume=auto progress=false hydra.run.dir=$(TRAIN)/attn_two_target
	@echo "ship one with: $(BIN)/python -m attn_cli.agents.ship <run folder> attn_seed0"

# RESULTS.md, one target per section's measurements; each writes its sweep folder under
# $(RESULTS) with its tables in <folder>/aggregate/ (attn eval aggregate). Times are on 2 cores.
RESULTS ?= outputs/results
RESULTS_JOBS ?= 2
EVAL_SWEEP := $(BIN)/attn eval sweep n_jobs=$(RESULTS_JOBS)
results: results-tracking results-rates results-baselines results-search results-arvi \
	results-arvi-large results-arvi-budget results-curves  ## every RESULTS.md section (~9 h on 2 cores)

results-tracking:  ## the shipped models in sight (9 points) and on two targets (3 q): 3 seeds x 100 episodes (~10 min)
	$(EVAL_SWEEP) sweep=tracking agent=attn hydra.sweep.dir=$(RESULTS)/attn_tracking

results-rates:  ## the shipped models' navigation and discovery rates: 3 seeds x 100 episodes (~3 min)
	$(EVAL_SWEEP) sweep=rates agent=attn hydra.sweep.dir=$(RESULTS)/attn_rates

results-baselines:  ## random and greedy on all 16 configurations: 3 seeds x 100 episodes (~5 min)
	$(EVAL_SWEEP) sweep=large agent=random,greedy hydra.sweep.dir=$(RESULTS)/baselines

results-search:  ## the map-aware searcher on all 16 configurations: seed 0 x 100 episodes (~10 min)
	$(EVAL_SWEEP) sweep=large agent=search seed=0 hydra.sweep.dir=$(RESULTS)/search

results-arvi:  ## ARVI (0.5 s per plan) on all 16 configurations: the paper's 3 seeds x 10 episodes (~45 min)
	$(EVAL_SWEEP) sweep=paper agent=arvi hydra.sweep.dir=$(RESULTS)/arvi_paper

results-arvi-large:  ## ARVI on 7 of the 100-episode sets, seed 0 (~80 min)
	$(EVAL_SWEEP) sweep=arvi_large hydra.sweep.dir=$(RESULTS)/arvi_large

results-arvi-budget: results-rates  ## ARVI's navigation rate at 6 node budgets, 10 episodes, and its figure (~25 min)
	$(EVAL_SWEEP) sweep=arvi_budget hydra.sweep.dir=$(RESULTS)/arvi_budget
	$(BIN)/python experiments/arvi_budget_figure.py $(RESULTS)/arvi_budget \
		--attn-from $(RESULTS)/attn_rates --out $(RESULTS)/arvi_budget.png

# Deep ADFQ's learning curves (the paper's training, dueling head): 3 seeds of 30,000 steps,
# each then continued to 100,000 (as they were measured), then the curves and held-out rates.
CURVES := $(RESULTS)/curves
results-curves:  ## Deep ADFQ's validation curves to 100K steps, 3 seeds, and held-out rates (~4 h)
	$(BIN)/attn train -m seed=0,1,2 agent.dueling=true hydra/launcher=local n_jobs=$(RESULTS_JOBS) \
		resume=auto progress=false hydra.sweep.dir=$(CURVES)
	for d in $(CURVES)/*/; do $(BIN)/attn train resume=$$d total_steps=100000 progress=false & done; wait
	$(BIN)/attn train aggregate $(CURVES) --heldout --jobs $(RESULTS_JOBS)

clean:
	rm -rf $(VENV) outputs multirun .pytest_cache .hypothesis .ruff_cache
