# @package _global_
# Paper Table I: PPO clip x entropy x S5 width x S5 depth for TGR, 16 runs, all else equal.
# usage: python -m isli.train -m +sweep=grid_search              (cpu preset)
#        python -m isli.train -m +sweep=grid_search preset=paper (the paper's 100M steps per run)
defaults:
  - /arch: tgr
sweep_name: grid_search
hydra:
  sweeper:
    params:
      ppo.clip_eps: 0.2,0.3       # paper Table I
      ppo.ent_coef: 0.01,0.02     # paper Table I
      model.d_model: 128,256      # paper Table I (S5 model dimension)
      model.n_layers: 2,4         # paper Table I (S5 number of layers)
