defaults:
  - /schema_logger@_here_
  - _self_
# local files only (metrics.parquet, summary.json); no wandb at all
name: none
mode: disabled
init_timeout_s: 0
