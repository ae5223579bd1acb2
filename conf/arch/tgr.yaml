# Graph encoder "TGR" (paper, policy.tex): GAT, then g_DS * sigmoid(g_RN), concatenated with Time2Vec(k). The paper's model.
defaults:
  - /schema_arch@_here_  # the ArchConfig schema registered in Hydra's ConfigStore (isli/config.py), no option itself
  - _self_
name: tgr  # encoder key in isli.models.encoders.ENCODERS; widths live in the `model` node (presets)
