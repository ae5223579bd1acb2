# A Ray cluster. Needs the Ray plugin, which is not in the lock (it pulls all of Ray):
#   .venv/bin/pip install hydra-ray-launcher
# usage: python -m isli.train -m hydra/launcher=ray hydra.launcher.ray.init.address=auto +sweep=arch_comparison
_target_: hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher
ray:
  init:
    address: null        # null starts a local Ray; "auto" joins a running cluster
  remote:
    num_gpus: 1          # per job
    num_cpus: 4
    max_calls: 1         # a fresh worker per job: no JAX state carried across jobs
