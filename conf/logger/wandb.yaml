defaults:
  - base_logger
  - _self_
# wandb, offline by default: no account and no network needed. `wandb sync <run>/wandb/offline-run-*` uploads later.
name: wandb
mode: offline           # offline | online | disabled
project: isli           # wandb project
entity: null            # wandb entity (team); null = your default
init_timeout_s: 30      # if wandb cannot start in this time, training goes on with local files and one warning
