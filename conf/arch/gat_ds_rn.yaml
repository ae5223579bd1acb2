# Graph encoder "GAT+(DS+RN)" (paper, sim_experiments.tex): GAT, then DeepSets and RelationNet outputs ADDED (the failing baseline).
defaults:
  - base_arch  # the ArchConfig schema registered in Hydra's ConfigStore (group arch)
  - _self_
name: gat_ds_rn  # encoder key in isli.models.encoders.ENCODERS; widths live in the `model` node (presets)
