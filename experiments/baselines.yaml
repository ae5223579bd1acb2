# @package _global_
# Beyond the paper: how much of the leader identification needs interaction? Every prober through the same
# rollout and the same estimator (each fitted on its own calibration episodes), on the same episodes, in four
# env settings; the passive motion classifier measures how visible the leader is from motion alone (docs/design.md,
# last section: about 99% at N = 15 under set A).
# usage: python -m isli.evaluate +experiment=baselines run=RUN
eval:
  name: baselines        # the record folder and the figures find it by this name
  probers: [learned, oracle_station, oracle_pursuit, oracle_intercept, random, passive, motion_classifier, scripted_sweep, motion_chaser]  # isli/probers/scripted.py; learned first (headline), the oracles are the upper bound
  env_settings: [isli, set_a, isli_strong_leader, obs_noise, sensing_radius]    # isli/evaluate/schema.py eval.settings; isli (set C) first, set_a = the paper's push
  num_agents: [8, 15, 19]  # chosen: the robot size, the training size and the paper's largest
  v_max: [0.3, 0.5]      # chosen: the training speed and the paper's fastest
  episodes: 50           # chosen: 50 per point (300 per prober and setting: Wilson half-width about 5 points)
  estimator:
    fit_num_agents: [8, 15, 19]  # chosen: the grid's sizes, so the fits reuse the test rollouts' compiled programs
    fit_episodes: 16     # chosen: CPU-sized (x 3 sizes per prober and setting)
