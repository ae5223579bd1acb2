# @package _global_
# The default: learns in about ten minutes on 2 CPU cores (measured figures in bench/RESULTS.md).
preset_name: cpu
ppo:
  num_envs: 64          # 64 envs x 64 steps = 4096 env steps per update
  num_steps: 64         # S5 training sequence length
  total_timesteps: 3000000
  update_epochs: 4
  num_minibatches: 4
  lr: 1.0e-3            # chosen for short runs: at 1e-3 a DS prober at N=6 improved its return -94 -> -63 in 300k steps
model:
  d_model: 32           # small S5: the per-node layers and S5 width dominate CPU cost
  n_layers: 2
  ssm_size: 32
  hidden: 32
  gat_heads: 2
  t2v_dim: 8
  head_hidden: 64
  head_layers: 2
train:
  updates_per_chunk: 10
