#!/usr/bin/env bash
# `make paper-cpu`: the whole pipeline at the cpu preset, each step timed into results/wall_times.csv.
# Sizes (chosen to fit about 2 h of a 2-core CPU; override from the environment):
#   ARCH_STEPS per seed and ARCH_SEEDS vmapped seeds for the architecture comparison,
#   SURFACE_EPISODES test episodes per (N, v_max) point and trained seed of the generalization surface,
#   GRID_STEPS per run for the 16-run grid search (a smoke-sized Table I: the ranking is noise at this size).
# Every step skips what is already completed (runs and evals are identified by their config hash),
# so rerunning this after an interruption redoes only the missing work.
set -euo pipefail
cd "$(dirname "$0")/.."
ARCH_STEPS=${ARCH_STEPS:-1500000}
ARCH_SEEDS=${ARCH_SEEDS:-5}
SURFACE_EPISODES=${SURFACE_EPISODES:-16}
GRID_STEPS=${GRID_STEPS:-32768}
PY=.venv/bin/python
LOG=results/wall_times.csv
[ -f "$LOG" ] || echo "step,command,wall_s,exit_status,finished,note" > "$LOG"

timed() {  # timed NAME CMD...: run CMD, append its wall time and exit status to $LOG
  local name=$1; shift
  local t0=$SECONDS status=0
  echo ">>> $name: $*"
  "$@" || status=$?
  echo "$name,\"$*\",$((SECONDS - t0)),$status,$(date -u +%FT%TZ)," >> "$LOG"
  echo "<<< $name: $((SECONDS - t0)) s, exit $status"
  return 0
}

timed arch_comparison $PY -m isli.train -m +sweep=arch_comparison preset=cpu_n6 hydra/launcher=parallel \
  ppo.total_timesteps=$ARCH_STEPS num_seeds=$ARCH_SEEDS
timed evaluate_generalization $PY -m isli.evaluate.every --only generalization -- eval.episodes=$SURFACE_EPISODES
timed evaluate $PY -m isli.evaluate.every --keep-going \
  --only confidence_n19 confidence_n19_fast disconnection control_rate_5hz baselines
timed grid_search $PY -m isli.train -m +sweep=grid_search preset=cpu_n6 hydra/launcher=parallel ppo.total_timesteps=$GRID_STEPS
timed figures $PY -m isli.report.figures
timed report $PY -m isli.report
# the README's gallery: the PNGs (and the GIF) of this pipeline, committed under docs/figures
mkdir -p docs/figures && cp figures/*.png figures/*.gif docs/figures/ 2>/dev/null || true
cp figures/grid_search.md figures/grid_search.csv results/ 2>/dev/null || true
timed identifiability $PY -m isli.evaluate.diagnose --episodes 64 --out results/identifiability.csv
