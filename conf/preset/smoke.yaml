# @package _global_
# The whole pipeline in well under a minute: tests and first tries. It learns nothing worth plotting.
preset_name: smoke
ppo:
  num_envs: 8           # a handful of envs
  num_steps: 16         # short sequences
  total_timesteps: 512  # 4 updates
  update_epochs: 1
  num_minibatches: 2
model:
  d_model: 16
  n_layers: 1
  ssm_size: 8
  hidden: 16
  gat_heads: 2
  t2v_dim: 4
  head_hidden: 32
  head_layers: 1
train:
  updates_per_chunk: 2
env:
  max_steps: 64         # short episodes so that some end inside the smoke run
