# @package _global_
# The paper's scale (policy.tex): 100M env steps, S5 256 x 4, clip 0.2, entropy 0.01. Meant for a GPU.
preset_name: paper
env:
  num_agents: 15        # paper: N = 15 in training
  max_steps: 2000       # chosen (Set A): 100 s episodes
ppo:
  num_envs: 512         # chosen: fills a GPU; the paper does not state its env count
  num_steps: 128        # chosen: PureJaxRL-style rollout length
  total_timesteps: 100000000  # paper: 100M time-steps
  update_epochs: 4
  num_minibatches: 8    # 64 sequences per minibatch keeps the 256x4 S5 backward pass in memory
  clip_eps: 0.2         # paper: grid-search winner
  ent_coef: 0.01        # paper: grid-search winner
model:
  d_model: 256          # paper: grid-search winner
  n_layers: 4           # paper: grid-search winner
  ssm_size: 256
  blocks: 8
  hidden: 128
  gat_heads: 4
  t2v_dim: 16
  head_hidden: 256
  head_layers: 2
train:
  updates_per_chunk: 20
