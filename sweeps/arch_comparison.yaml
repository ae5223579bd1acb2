# @package _global_
# Paper sim_results.tex, Fig. mean_return_plot: the four graph encoders with everything else equal,
# 5 seeds each, vmapped inside each run (so 4 jobs, not 20).
# usage: python -m isli.train -m +sweep=arch_comparison
defaults:
  - /arch: tgr
sweep_name: arch_comparison
num_seeds: 5       # paper: 5 seeds per architecture
hydra:
  sweeper:
    params:
      arch: ds,gat_ds,gat_ds_rn,tgr
