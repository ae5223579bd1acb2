defaults:
  - /schema_ppo@_here_
  - _self_
# The paper's PPO: every value and its reason is the schema's (isli/config.py PPOConfig); presets change sizes.
