# Local parallel jobs on this machine: joblib starts the workers, and every job then trains in a
# fresh Python process (`python -m isli.train --job`), with its thread count capped at cores / n_jobs.
# usage: python -m isli.train -m hydra/launcher=parallel +sweep=arch_comparison
defaults:
  - joblib
n_jobs: 2          # jobs at once (2 cores here: see bench/RESULTS.md for what this gains)
prefer: processes  # loky processes, not threads
