# @package _global_
# The former default (until the identification work): N = 6, 20 s episodes, set A. The results of
# results/ (arch comparison, grid search) were made with it; results/paper_cpu.sh names it.
# Measured on this 2-core machine (busy; with the old uniform prober spawn): TGR at N=15 with 100 s episodes showed no trend in 330k steps
# (about 1-2k steps/s), while at N=6 with 20 s episodes its return rose from about -98 to -72..-83 in
# 500k steps (reward-term trend: smoother actions, closer to the leader). preset=paper restores N=15.
preset_name: cpu_n6
defaults:
  - override /env: isli_set_a   # set A (the paper's push), as in the results it made
env:
  num_agents: 6         # chosen for the CPU: the smallest swarm of the paper's generalization range
  max_steps: 400        # chosen for the CPU: 20 s episodes, so that a few minutes hold hundreds of episodes
ppo:
  num_steps: 64         # S5 training sequence length: the schema's 64 envs x 64 steps = 4096 env steps per update
  total_timesteps: 1000000  # measured (`make train`, 2026-12-15): 3 min 21 s in all, 180 s of training, return -38 -> +1.8
  lr: 1.0e-3            # chosen for short runs: at 1e-3 a DS prober at N=6 improved its return -94 -> -63 in 300k steps
model:
  d_model: 32           # small S5: the per-node layers and S5 width dominate CPU cost
  n_layers: 2
  ssm_size: 32
  hidden: 32
  gat_heads: 2
  t2v_dim: 8
  head_hidden: 64
