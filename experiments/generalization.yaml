# @package _global_
# Paper, sim_results.tex "Generalization Test" (Fig. speed_num_agents): the prober trained at N = 15,
# v_max = 0.3 m/s, evaluated zero-shot over N = 6..19 and v_max = 0.23..0.5 m/s, plus leader identification
# (accuracy, confidence, time to identification) at every point.
# usage: python -m isli.evaluate +experiment=generalization run=RUN
#        python -m isli.evaluate -m +experiment=generalization run=RUN eval.num_agents=6,7,8,9,10,11,12,13,14,15,16,17,18,19
#          (one job per N, e.g. with hydra/launcher=slurm; the parts merge into one record)
eval:
  name: generalization   # the record folder and the figures find it by this name
  num_agents: [6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19]  # paper: N = [6, ..., 19]
  v_max: [0.23, 0.25, 0.28, 0.3, 0.33, 0.35, 0.38, 0.4, 0.43, 0.45, 0.48, 0.5]  # paper: v_max = [0.23, ..., 0.5] m/s; chosen: 12 speeds about 0.025 apart, with the training speed 0.3 on the grid
  # episodes: the schema's 16 per point and seed (paper: 1000; 14 x 12 x 16 = 2688 episodes per seed, bench/RESULTS.md)
  merge_parts: true      # chosen: a multirun over eval.num_agents merges its parts into one surface
  record:
    posterior_num_agents: [8, 15]  # paper: the robot figure used N = 8; 15 is the training size
