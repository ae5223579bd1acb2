# @package _global_
# The default size: the paper's training point (N = 15, v_max = 0.3 m/s, the schema's env) on the env's full 100 s
# episodes, sized for 2 CPU cores (about 4 h on the Intel Xeon host, 1.5 h on the EPYC host), with `make train`'s
# recipe (conf/recipe/identify.yaml; recipe=paper trains this size without the aids). preset=cpu_n6 is the former
# N = 6 default.
preset_name: cpu
defaults:
  - override /recipe: identify
# env: the schema's N = 15 and its 100 s episodes (max_steps 2000), as evaluated (docs/configs.md: trained on 30 s the
# leader head found the leader late in an episode far less often)
ppo:
  num_steps: 64         # S5 training sequence length: the schema's 64 envs x 64 steps = 4096 env steps per update
  total_timesteps: 24000000  # chosen: under the paper's leader law 6M steps did not teach identification (3 seeds:
  # 10.7-15.7% at N = 19); 24M read 51.2% [27.8, 74.6] over 3 seeds (chance 5.3%, oracle bound 98.8%, passive
  # classifier 100%, paper 75.8%; results/README.md). Seed 0 took 85.7 min on the AVX-512 EPYC host with other work
  # beside it; about 4 h on the Xeon (4x the 54 min of 6M, bench/RESULTS.md)
  lr: 1.0e-3            # chosen for short runs: at 1e-3 a DS prober at N=6 improved its return -94 -> -63 in 300k steps
model:
  d_model: 32           # small S5: the per-node layers and S5 width dominate CPU cost
  n_layers: 2
  ssm_size: 32
  hidden: 32
  gat_heads: 2
  t2v_dim: 8
  head_hidden: 64
train:
  keep_every_updates: 500  # chosen: 12 candidates of the 5,859 updates for the midway selection (2.6 min on the EPYC
                           # host); every 100th would keep 59 (about 55 MB) and select for about 13 min
