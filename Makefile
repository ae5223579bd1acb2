# The front door. Every target installs what is missing first (a venv from the hashed lock), then runs.
PYTHON ?= python3
VENV   := .venv
TOOLS  := .tools
UV     := $(TOOLS)/bin/uv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
ARGS   ?=
# pytest-xdist workers, one test file each at a time (--dist loadfile: a file's tests share its compiled programs).
# On the 2-core Intel Xeon host two workers took the clean-clone suite from 41 min 7 s (f354de7, one process) to
# 35 min 52 s (19342ca): compiling, most of the suite, already keeps 1.3 cores busy in one process.
TEST_WORKERS ?= auto

export JAX_PLATFORMS ?= cpu
export WANDB_MODE ?= offline
export WANDB_SILENT ?= true

.PHONY: install test test-fast train select sweep-grid sweep-arch sweep-speed-mix evaluate generalize figures report paper-cpu bench runs lock clean

install: $(STAMP)

$(UV): requirements-tools.lock
	$(PYTHON) -m venv $(TOOLS)
	$(TOOLS)/bin/python -m pip install --quiet --disable-pip-version-check --require-hashes -r requirements-tools.lock
	touch $@

# Bytecode is compiled once here: where PYTHONDONTWRITEBYTECODE is set (as on the 2-core hosts) Python would
# otherwise compile every imported module again in each process (9.2 s of a 39 s profiled smoke training; import
# jax.numpy 7.4 s -> 3.9 s, bench/rejected_command.py). install takes about 55 s instead of 30.
$(STAMP): requirements.lock pyproject.toml $(UV)
	test -x $(PY) || $(UV) venv --quiet --python $(PYTHON) $(VENV)
	$(UV) pip sync --quiet --compile-bytecode --python $(PY) --require-hashes requirements.lock
	$(UV) pip install --quiet --python $(PY) --no-deps --no-build-isolation -e .
	$(PY) -m compileall -q isli
	touch $@

test: install  ## the layering contract (pyproject.toml [tool.importlinter]), then the whole test suite (what CI runs)
	$(VENV)/bin/lint-imports
	$(PY) -m pytest -n $(TEST_WORKERS) --dist loadfile --durations=25 $(ARGS)

test-fast: install  ## the unit tier alone (pytest -m unit: no subprocess, no training past a smoke update), for the inner loop
	$(PY) -m pytest -m unit -n $(TEST_WORKERS) --dist loadfile --durations=10 $(ARGS)

train: install  ## train a TGR prober at the cpu preset (python -m isli.train +arch=tgr)
	$(PY) -m isli.train +arch=tgr $(ARGS)

select: install  ## each seed's best kept checkpoint of a run (ARGS="RUN --criterion validation|midway|heldout")
	$(PY) -m isli.train.select $(ARGS)

sweep-grid: install  ## paper Table I: 16 TGR runs (clip x entropy x d_model x layers)
	$(PY) -m isli.train -m +sweep=grid_search $(ARGS)

sweep-arch: install  ## ds, gat_ds, gat_ds_rn, tgr x seeds 0-2 at make train's recipe; skips or resumes the runs in trained/long_budget
	$(PY) -m isli.train -m +sweep=arch_comparison $(ARGS)

sweep-speed-mix: install  ## make train's recipe with the flock speed spread over 0.23-0.5 m/s, seeds 0-2 (a measured aid for v 0.5); resumes the runs in trained/speed_mix
	$(PY) -m isli.train -m +sweep=speed_mix $(ARGS)

evaluate: install  ## every evaluation experiment on the best TGR run in the index
	$(PY) -m isli.evaluate.every $(ARGS)

generalize: install  ## the zero-shot N x v_max surface on the best TGR run
	$(PY) -m isli.evaluate.every --only generalization $(ARGS)

figures: install  ## every figure from the tracked runs into figures/
	$(PY) -m isli.report.figures $(ARGS)

paper-cpu: install  ## the whole pipeline at the cpu preset (arch comparison, evaluation, grid search, figures), timed
	bash results/paper_cpu.sh

report: install  ## the result tables (CSV + results/RESULTS.md) from the tracked runs
	$(PY) -m isli.report.tables $(ARGS)

runs: install  ## the run index as a table
	$(PY) -m isli.runs $(ARGS)

bench: install  ## speed benchmarks; figures go to bench/RESULTS.md
	$(PY) bench/env_throughput.py $(ARGS)
	$(PY) bench/model_speed.py $(ARGS)
	$(PY) bench/train_throughput.py $(ARGS)

lock: $(UV)  ## re-pin requirements.lock from pyproject.toml (hashes, no download addresses)
	$(UV) pip compile pyproject.toml --extra dev --generate-hashes --python-version 3.11 \
	  --no-header --no-annotate -o requirements.lock

clean:
	rm -rf $(VENV) $(TOOLS) .pytest_cache
