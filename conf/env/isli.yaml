defaults:
  - base_env
  - _self_
num_agents: 15
