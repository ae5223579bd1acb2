# @package _global_
# Paper, real_experiments.tex: the policy ran at 5 Hz on the robot, while it was trained at 20 Hz in
# simulation. Here: the same sim at 20 Hz, each action held for 4 sim steps (the S5 sees every 4th
# observation), zero-shot, next to the 20 Hz reference on the same episodes.
# usage: python -m isli.evaluate +experiment=control_rate_5hz run=RUN
eval:
  name: control_rate_5hz # the record folder and the figures find it by this name
  num_agents: [8, 15]    # paper: the robot experiment's N = 8 figure; 15 = the training size
  v_max: [0.3]           # chosen: the training speed
  episodes: 200          # chosen: enough to tell 5 Hz from 20 Hz by Wilson intervals on 2 CPU cores
  # the likelihood is fitted at the trained 20 Hz rate (the schema's estimator.fit_action_repeat 1), applied zero-shot
  # at 5 Hz; the posterior kept is of an N = 8 episode (the schema's record), as in the paper's Fig. generalization_exp1
  action_repeat: [4, 1]  # paper: 5 Hz policy (4 x 0.05 s) first, the headline; 1 = the 20 Hz training rate for reference
