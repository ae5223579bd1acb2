# @package _global_
# Paper sim_results.tex, Fig. mean_return_plot: the four graph encoders at `make train`'s recipe, everything else
# equal, seeds 0-2 as separate runs (12 jobs). The tgr jobs are `make train`'s seeds, whose runs are committed in
# trained/long_budget: a job whose run is completed there is skipped, an interrupted one resumes, so the sweep goes
# on across sittings. `output_root=outputs` trains every job afresh.
# usage: python -m isli.train -m +sweep=arch_comparison
# No sweep_name: it is part of a run's identity (isli/runs/record.py), and the tgr seeds were trained without it;
# the report takes every train run under its --root (isli.report.loaders.load_return_curves).
defaults:
  - /arch: tgr
  - override /logger: none  # metrics.parquet holds every logged number; wandb's offline files would add 11 MB a run
output_root: trained/long_budget
train:
  heldout_every_updates: 500  # chosen: the held-out probe (200 greedy episodes, N = 19) at every kept checkpoint;
                              # every 100th took 10.8% of tgr seeds 0 and 1's wall time (59 probes of 9-13 s,
                              # metrics.parquet heldout_s), every 500th 5.7% of ds seed 0's
hydra:
  sweeper:
    params:
      arch: ds,gat_ds,gat_ds_rn,tgr
      seed: 0,1,2   # the issue's minimum of three seeds; make train's seed 0 is the tgr job with seed=0
