# Graph encoder "GAT+(DS+RN)" (paper, sim_experiments.tex): GAT, then DeepSets and RelationNet outputs ADDED (the failing baseline).
defaults:
  - /schema_arch@_here_  # the ArchConfig schema registered in Hydra's ConfigStore (isli/config.py), no option itself
  - _self_
name: gat_ds_rn  # encoder key in isli.models.encoders.ENCODERS; widths live in the `model` node (presets)
