defaults:
  - /schema_logger@_here_
  - _self_
# wandb, offline: the schema's defaults (isli/config.py LoggerConfig). logger.mode=online uploads as it runs.
