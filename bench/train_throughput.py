"""End-to-end PPO throughput (env steps/s, all seeds together), measured side by side in one run.

    .venv/bin/python bench/train_throughput.py [--quick] [--arch tgr]
    .venv/bin/python bench/train_throughput.py --seeds 1 2 5 [--rounds 3] [--updates 2]

Prints: the cpu preset; the paper's network size (S5 256x4, same envs as the cpu preset); 5 vmapped
seeds against 1; steps/s as the number of envs grows. Compile time is reported apart and excluded.
--seeds: only the cost of vmapped seeds at the default training preset, each count compiled once and then
timed in alternating rounds (so every count sees the same load), best round per count.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("JAX_PLATFORMS", "cpu")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import jax  # noqa: E402
from hydra import compose, initialize_config_dir  # noqa: E402

from isli.config import register_configs, to_container, typed  # noqa: E402
from isli.train.ppo import make_train  # noqa: E402
from isli.train.setup import seed_keys  # noqa: E402
from machine import machine  # noqa: E402
from ppo_timing import time_chunks  # noqa: E402

CONF = Path(__file__).resolve().parents[1] / "conf"
PAPER_NET = ["model.d_model=256", "model.n_layers=4", "model.ssm_size=256", "model.blocks=8", "model.hidden=128",
             "model.gat_heads=4", "model.t2v_dim=16", "model.head_hidden=256"]


def measure(overrides: list[str], updates: int, repeats: int) -> dict:
    """Compile, then time `repeats` chunks of `updates` PPO updates; best chunk wins."""
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = typed(to_container(compose("config", overrides=["logger=none", *overrides])))
    _, init, chunk = make_train(cfg)
    compile_s, best = time_chunks(init, chunk, seed_keys(0, cfg.num_seeds), updates, repeats)
    steps = cfg.num_seeds * cfg.ppo.num_envs * cfg.ppo.num_steps * updates
    return {"steps_per_s": steps / best, "compile_s": compile_s, "envs": cfg.ppo.num_envs,
            "seq": cfg.ppo.num_steps, "seeds": cfg.num_seeds, "d_model": cfg.model.d_model,
            "layers": cfg.model.n_layers}


def seed_scaling(base: list[str], counts: list[int], updates: int, rounds: int) -> None:
    """Time `updates` PPO updates for every seed count, alternating counts within each round; print the best
    round per count and its cost against one seed (time for the counts' seeds over the time for one seed)."""
    programs = {}
    for n in counts:
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            cfg = typed(to_container(compose("config", overrides=["logger=none", *base, f"num_seeds={n}"])))
        _, init, chunk = make_train(cfg)
        start = time.perf_counter()
        runners, _ = chunk(init(seed_keys(0, n)), updates)
        jax.block_until_ready(runners)
        compile_s = time.perf_counter() - start  # the compile and one first chunk
        programs[n] = (chunk, runners, n * cfg.ppo.num_envs * cfg.ppo.num_steps * updates)
        print(f"compiled {n} seed(s) in {compile_s:.1f} s (N = {cfg.env.num_agents}, {cfg.ppo.num_envs} envs x "
              f"{cfg.ppo.num_steps} steps per seed and update)", flush=True)
    best = {n: float("inf") for n in counts}
    for r in range(rounds):
        for n in counts:
            chunk, runners, _ = programs[n]
            start = time.perf_counter()
            runners, metrics = chunk(runners, updates)
            jax.block_until_ready(metrics)
            seconds = time.perf_counter() - start
            best[n] = min(best[n], seconds)
            programs[n] = (chunk, runners, programs[n][2])
            print(f"round {r}: {n} seed(s) {seconds:.2f} s for {updates} update(s); load "
                  f"{os.getloadavg()[0]:.2f}", flush=True)
    print(f"| seeds | best s per chunk | env steps/s, all seeds | cost against {counts[0]} seed(s) |")
    print("|---|---|---|---|")
    for n in counts:
        print(f"| {n} | {best[n]:.2f} | {programs[n][2] / best[n]:,.0f} | {best[n] / best[counts[0]]:.2f}x |")


def row(label: str, r: dict) -> str:
    return (f"| {label} | {r['seeds']} | {r['envs']} | {r['seq']} | {r['d_model']}x{r['layers']} | "
            f"{r['steps_per_s']:,.0f} | {r['compile_s']:.1f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer updates and configurations")
    parser.add_argument("--arch", default="tgr")
    parser.add_argument("--seeds", type=int, nargs="+", help="only the vmapped-seed cost, for these seed counts")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--updates", type=int, default=2)
    args = parser.parse_args()
    register_configs()
    if args.seeds:
        print(f"# vmapped seeds at the default training preset, arch={args.arch}, jax {jax.__version__}; "
              f"machine (start): {machine()}", flush=True)
        seed_scaling([f"+arch={args.arch}"], sorted(set(args.seeds)), args.updates, args.rounds)
        print(f"machine (end): {machine()}")
        return
    updates, repeats = (1, 1) if args.quick else (2, 2)
    base = [f"+arch={args.arch}", "preset=cpu"]
    print(f"# PPO end-to-end throughput, arch={args.arch}, {os.cpu_count()} CPU cores, jax {jax.__version__}")
    print("| setting | seeds | envs | T | S5 | env steps/s | compile s |")
    print("|---|---|---|---|---|---|---|")
    cpu = measure(base, updates, repeats)
    print(row("cpu preset", cpu), flush=True)
    paper = measure(base + PAPER_NET, 1, 1)
    print(row("paper network (S5 256x4), cpu envs", paper), flush=True)
    five = measure(base + ["num_seeds=5"], updates, repeats)
    print(row("cpu preset, 5 vmapped seeds", five), flush=True)
    env_counts = [16, 64] if args.quick else [16, 64, 256]
    scaling = {}
    for envs in env_counts:
        scaling[envs] = measure(base + [f"ppo.num_envs={envs}"], updates, repeats)
        print(row(f"cpu preset, {envs} envs", scaling[envs]), flush=True)
    print()
    print(f"paper network / cpu preset: {paper['steps_per_s'] / cpu['steps_per_s']:.2f}x steps/s")
    cost = (5 / five["steps_per_s"]) / (1 / cpu["steps_per_s"])
    print(f"5 vmapped seeds cost {cost:.2f}x the time of 1 seed for 5x the steps (target <= 2x)")
    print(f"paper's figure: 100M steps in ~1 h on an RTX A5500 = ~27,800 steps/s; "
          f"cpu preset here: {cpu['steps_per_s']:,.0f} steps/s = {1e8 / cpu['steps_per_s'] / 3600:.1f} h per 100M")


if __name__ == "__main__":
    main()
