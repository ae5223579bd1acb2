# @package _global_
# Paper, sim_results.tex: the TGR prober trained at N = 15, v_max = 0.3 m/s, that every evaluation starts from.
# usage: python -m isli.train +experiment=paper_train            (cpu preset)
#        python -m isli.train +experiment=paper_train preset=paper   (the paper's 100M steps, S5 256x4; GPU)
defaults:
  - /arch: tgr
env:
  num_agents: 15   # paper: N = 15 in training
  v_max: 0.3       # paper: v_max = 0.3 m/s in training
num_seeds: 5       # paper: results averaged over 5 seeds (vmapped inside this one run)
notes: paper Fig. speed_num_agents / confidence_test source model
