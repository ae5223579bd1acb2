# Graph encoder "DS" (paper, sim_experiments.tex): DeepSets over the raw nodes + graph-level features; ignores the edges.
defaults:
  - /schema_arch@_here_  # the ArchConfig schema registered in Hydra's ConfigStore (isli/config.py), no option itself
  - _self_
name: ds  # encoder key in isli.models.encoders.ENCODERS; widths live in the `model` node (presets)
