# Graph encoder "TGR" (paper, policy.tex): GAT, then g_DS * sigmoid(g_RN), concatenated with Time2Vec(k). The paper's model.
defaults:
  - base_arch  # the ArchConfig schema registered in Hydra's ConfigStore (group arch)
  - _self_
name: tgr  # encoder key in isli.models.encoders.ENCODERS; widths live in the `model` node (presets)
