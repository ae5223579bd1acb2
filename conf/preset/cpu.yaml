# @package _global_
# The default: the paper's training point (N = 15, v_max = 0.3 m/s) in set C on the env's full 100 s
# episodes, sized for 2 CPU cores (about an hour on the Intel Xeon host). Training aids (curriculum=contact)
# fade out over the first half. preset=cpu_n6 is the former N = 6 default.
preset_name: cpu
defaults:
  - override /curriculum: contact   # chosen: set C alone did not teach targeting in 1M steps (docs/design.md)
# env: the schema's N = 15 (the paper's training N) and its 100 s episodes (max_steps 2000), as evaluated: trained on
# 30 s (run tgr-18e946ae1b) the leader head's guess was nearest the leader in 30% of steps at 30-60 s and 0.8% at
# 60-100 s (N = 15); trained on 100 s (tgr-ee8a717546) 75% and 59% (bench/leader_head.py, results/README.md)
ppo:
  num_steps: 64         # S5 training sequence length: the schema's 64 envs x 64 steps = 4096 env steps per update
  total_timesteps: 6000000  # chosen: 54 min on the 2-core Xeon (tgr-ee8a717546: 3253 s, load 1.5-3)
  stagger_starts: true  # chosen: with 100 s episodes all 64 envs would reset together and each update see one phase
  reward_scale: 0.05    # chosen: values of O(1) for the value clip and the gradient clip; at 1 the value loss was
                        # 300-1200 and the leader share 0.12 after 6M steps (tgr-ee8a717546), at 0.05 (tgr-a81e9c31f3) see results/README.md
  lr: 1.0e-3            # chosen for short runs: at 1e-3 a DS prober at N=6 improved its return -94 -> -63 in 300k steps
  leader_coef: 1.0      # chosen, beyond the paper: the auxiliary leader-offset loss (m^2); alone (run tgr-0682f6e0d8) its error fell
                        # 0.96 -> 0.2 m^2 in 4M steps but the leader share did not rise (0.01-0.02): no measured effect on targeting
  imitation_coef: 1.0   # chosen, beyond the paper: cross-entropy to the station-keeping oracle's action; with it (run tgr-18e946ae1b)
                        # the leader share rose 0.02 -> 0.05-0.07 and N = 19 accuracy 4.5% -> 10% (results/README.md)
  imitation_teacher: oracle_intercept  # chosen: the best oracle under the paper's leader law (N = 15, v 0.3: 98.4%
                        # against station keeping's 86.7%, results/identifiability.csv)
model:
  d_model: 32           # small S5: the per-node layers and S5 width dominate CPU cost
  n_layers: 2
  ssm_size: 32
  hidden: 32
  gat_heads: 2
  t2v_dim: 8
  head_hidden: 64
  leader_head: true     # the head ppo.leader_coef trains (ignored when acting)
train:
  heldout_every_updates: 100  # chosen: the held-out probe (200 greedy episodes, N = 19) every 100 updates (~4-5 min of
                              # training here); bench/time_to_skill.py reads it
  keep_every_updates: 100     # chosen: keep the checkpoint of every held-out probe (1.3 MB each for 2 seeds), the
                              # candidates of isli.train.select (docs/configs.md, train.select_after)
  select_after: [midway]      # chosen: once trained, each seed's checkpoint by 200 greedy episodes at N = 17 (between the
                              # training 15 and the test 19); its rank correlation with the N = 19 probe over the second
                              # half's checkpoints was 0.93 / 0.79 against 0.15 / 0.06 at N = 15 (tgr-86ebb30574 / tgr-2be9820757,
                              # bench/selection_criteria.py)
