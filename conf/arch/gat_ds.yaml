# Graph encoder "GAT+DS" (paper, sim_experiments.tex): one multi-head GAT layer over the IO edges, then DeepSets.
defaults:
  - base_arch  # the ArchConfig schema registered in Hydra's ConfigStore (group arch)
  - _self_
name: gat_ds  # encoder key in isli.models.encoders.ENCODERS; widths live in the `model` node (presets)
