# @package _global_
# The paper's scale (policy.tex): 100M env steps, S5 256 x 4, clip 0.2, entropy 0.01. Meant for a GPU.
# The paper's widths (S5 256 x 4, grid-search winners), clip, entropy, N = 15 and 100 s episodes are the schema's
# defaults (isli/models/config.py ModelConfig, isli/config.py PPOConfig, the env); this file states the rest.
preset_name: paper
ppo:
  num_envs: 512         # chosen: fills a GPU; the paper does not state its env count
  total_timesteps: 100000000  # paper: 100M time-steps
  num_minibatches: 8    # 64 sequences per minibatch keeps the 256x4 S5 backward pass in memory
model:
  blocks: 8             # HiPPO-N blocks of the S5 init at the paper's state size
train:
  updates_per_chunk: 20
