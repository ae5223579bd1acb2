# @package _global_
# The arch comparison's identification (the runs of `make sweep-arch`): the learned prober alone at the paper's test
# point, N = 19, v_max 0.3 m/s, set C, 1000 episodes per trained seed, scored as confidence_n19 scores it. The point's
# oracle bound and passive classifier belong to the env, not to an encoder: every confidence_n19 record has them.
# usage: python -m isli.evaluate +experiment=arch_comparison_n19 run=RUN eval.checkpoint=midway
defaults:
  - confidence_n19
  - _self_
eval:
  name: arch_comparison_n19  # its own name: the gallery's confidence figure keeps to the best run's confidence_n19
  env_settings: [isli]       # chosen: set C, the trained env (set A's bound at this point is 23.0%)
  probers: [learned]         # chosen: the oracles' and the passive classifier's rows are in confidence_n19's records
