# A SLURM cluster through submitit: one job per sweep point, one GPU each.
# usage: python -m isli.train -m hydra/launcher=slurm hydra.launcher.partition=gpu +sweep=grid_search preset=paper
defaults:
  - submitit_slurm
timeout_min: 180       # paper: one 100M-step run took about an hour on an RTX A5500
gpus_per_node: 1       # one GPU per run; seeds are vmapped inside it
cpus_per_task: 8       # env stepping and host-side logging
mem_gb: 32
nodes: 1
tasks_per_node: 1
partition: null        # your cluster's partition name
array_parallelism: 16  # the whole Table I grid at once
