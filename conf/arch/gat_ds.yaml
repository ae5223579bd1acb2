# Graph encoder "GAT+DS" (paper, sim_experiments.tex): one multi-head GAT layer over the IO edges, then DeepSets.
defaults:
  - /schema_arch@_here_  # the ArchConfig schema registered in Hydra's ConfigStore (isli/config.py), no option itself
  - _self_
name: gat_ds  # encoder key in isli.models.encoders.ENCODERS; widths live in the `model` node (presets)
