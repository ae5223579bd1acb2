# @package _global_
# Paper, sim_results.tex "Leader identification" (Fig. confidence_test_speed): N = 19, v_max = 0.5 m/s,
# 1000 environments, the most demanding generalization task; the paper's prober was right in 70.7%.
# usage: python -m isli.evaluate +experiment=confidence_n19_fast run=RUN
eval:
  name: confidence_n19_fast  # the record folder and the figures find it by this name
  num_agents: [19]       # paper: N = 19
  v_max: [0.5]           # paper: v_max = 0.5 m/s
  env_settings: [isli, set_a]  # chosen: set C (the trained env) first, then the paper's push (set A)
  episodes: 1000         # paper: 1000 environments (per trained seed here)
  paper_accuracy: 0.707  # paper: 707 of 1000 correct
  record:
    posterior_num_agents: [19]  # chosen: the only N of this experiment
