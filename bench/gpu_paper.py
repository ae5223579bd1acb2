"""The paper preset on an accelerator: steps/s, compile time and device memory, in one short run.

    .venv/bin/python bench/gpu_paper.py [--updates 3] [--chunks 3]

Prepared for the device machine (run it with JAX_PLATFORMS unset, where jax[cuda] is installed): it
compiles `preset=paper` (512 envs x 128 steps, S5 256 x 4, TGR), times `--chunks` chunks of
`--updates` PPO updates, and prints the device's name, env steps/s, compile seconds and the peak
device memory. On a CPU it runs too (slowly), which is how it is tested to start.
Goal (training-speed issue): >= 28k env steps/s, the paper's RTX A5500 (100M steps in about 1 h).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import jax  # noqa: E402
from hydra import compose, initialize_config_dir  # noqa: E402

from isli.config import register_configs, to_container, typed  # noqa: E402
from isli.train.ppo import make_train  # noqa: E402
from isli.train.setup import seed_keys  # noqa: E402

CONF = Path(__file__).resolve().parents[1] / "conf"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--updates", type=int, default=3, help="PPO updates per timed chunk")
    ap.add_argument("--chunks", type=int, default=3, help="timed chunks (best one wins)")
    ap.add_argument("--override", nargs="*", default=[], help="extra Hydra overrides (e.g. ppo.num_envs=64)")
    args = ap.parse_args()
    register_configs()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = typed(to_container(compose("config", overrides=["+arch=tgr", "preset=paper", "logger=none",
                                                                *args.override])))
    device = jax.devices()[0]
    print(f"device: {device.device_kind} ({device.platform}), jax {jax.__version__}")
    setup, init, chunk = make_train(cfg)
    t0 = time.perf_counter()
    runners = init(seed_keys(0, 1))
    runners, _ = chunk(runners, args.updates)
    jax.block_until_ready(runners)
    compile_s = time.perf_counter() - t0
    best = float("inf")
    for _ in range(args.chunks):
        t0 = time.perf_counter()
        runners, metrics = chunk(runners, args.updates)
        jax.block_until_ready(metrics)
        best = min(best, time.perf_counter() - t0)
    steps = setup.ppo.num_envs * setup.ppo.num_steps * args.updates
    rate = steps / best
    stats = device.memory_stats() or {}
    peak = stats.get("peak_bytes_in_use")
    print(f"preset=paper: {setup.ppo.num_envs} envs x {setup.ppo.num_steps} steps, S5 {cfg.model.d_model} x "
          f"{cfg.model.n_layers}; compile + first chunk {compile_s:.1f} s")
    print(f"env steps/s: {rate:,.0f} (goal >= 28,000); 100M steps would take {1e8 / rate / 60:.1f} min")
    print(f"peak device memory: {peak / 2**30:.2f} GiB" if peak else "peak device memory: not reported by this device")
    return 0


if __name__ == "__main__":
    sys.exit(main())
