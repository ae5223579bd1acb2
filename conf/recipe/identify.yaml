# @package _global_
# `make train`'s recipe: the training aids beyond the paper with which the prober learned to identify at the
# cpu size (results/README.md). The sizes are the preset's; the measurements behind each choice are in
# docs/configs.md ("Training aids of the default recipe").
recipe_name: identify
defaults:
  - override /curriculum: contact   # chosen: set C alone did not teach targeting in 1M steps (docs/design.md)
ppo:
  stagger_starts: true  # chosen: with 100 s episodes all 64 envs would reset together and each update see one phase
  reward_scale: 0.05    # chosen: values of O(1) for the value clip and the gradient clip (docs/configs.md)
  leader_coef: 1.0      # chosen, beyond the paper: the auxiliary leader-offset loss (m^2)
  imitation_coef: 1.0   # chosen, beyond the paper: cross-entropy to an oracle's action (docs/configs.md)
  imitation_teacher: oracle_intercept  # chosen: the best oracle under the paper's leader law (N = 15, v 0.3: 98.4%
                        # against station keeping's 86.7%, results/identifiability.csv)
env:
  nrp_scale: 1.0        # chosen: NRP in metres, not tenths of term_dist (the paper names no scale); at 6M steps the
                        # held-out probe's second half read 17.5% [2.3, 32.8] over 2 seeds against 10 m's 12.4%
                        # [3.6, 21.2] over 3 (N = 19: chance 5.3%, oracle bound 98.4%, passive classifier 100%;
                        # results/README.md): a hint only, and the 24M-step runs used it
model:
  leader_head: true     # the head ppo.leader_coef trains (ignored when acting)
train:
  heldout_every_updates: 100  # chosen: the held-out probe (200 greedy episodes, N = 19) every 100 updates
  keep_every_updates: 100     # chosen: keep the checkpoint of every held-out probe, the candidates of isli.train.select
  select_after: [midway]      # chosen: each seed's checkpoint by 200 greedy episodes at N = 17, between the training 15
                              # and the test 19 (docs/configs.md, "Checkpoint selection")
