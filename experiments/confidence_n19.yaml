# @package _global_
# Paper, sim_results.tex "Leader identification" (Fig. confidence_test): N = 19, v_max = 0.3 m/s,
# 1000 environments; the paper's prober was right in 75.8% of them.
# usage: python -m isli.evaluate +experiment=confidence_n19 run=RUN
eval:
  name: confidence_n19   # the record folder and the figures find it by this name
  num_agents: [19]       # paper: N = 19 (out of the training distribution, N = 15)
  v_max: [0.3]           # paper: v_max = 0.3 m/s (the training speed)
  env_settings: [isli, set_a]  # chosen: set C (the trained env) first, then the paper's push (set A)
  episodes: 1000         # paper: 1000 environments (per trained seed here)
  paper_accuracy: 0.758  # paper: 758 of 1000 correct
  record:
    posterior_num_agents: [19]  # chosen: the only N of this experiment
