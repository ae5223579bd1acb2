"""Policy-network speed on CPU: acting latency (T=1, B=1, one thread) and training throughput.

    .venv/bin/python bench/model_speed.py [--quick]

- latency: one jitted policy step (encoder + S5 stack + heads + sampling the two action heads, the carry
  fed back), N=15, B=1, T=1, in a child process pinned to one core with XLA's CPU thread pools at one
  thread. Median (and p10 / p90) over many calls.
- throughput: jitted forward + backward of a value + logits loss on T=32 sequences, B sequences per
  step, in a child process with XLA's default threading (all cores of this machine). samples/s = T*B/s.
Sizes come from conf/preset/{cpu,paper}.yaml (`model` node). The machine's load is printed: on a
shared machine the figures are upper bounds on the time.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SINGLE_THREAD_FLAGS = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
T_TRAIN = 32  # training sequence length of the throughput figure
N_AGENTS = 15  # the paper's training swarm size


def machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    return f"{cpu}, {os.cpu_count()} cores, load average {load}"


def _setup(preset: str, name: str):
    """(net, params) for encoder `name` at the preset's size."""
    import jax
    import numpy as np

    sys.path.insert(0, str(ROOT))
    from bench.param_counts import preset_model
    from isli.models import make_actor_critic
    from tests.graphs import random_graph

    net = make_actor_critic({"name": name}, preset_model(preset))
    obs = random_graph(0, (1, 1), N_AGENTS)
    params = jax.jit(net.init)(jax.random.PRNGKey(0), net.initialize_carry(1), obs, np.ones((1, 1), bool))
    return net, params


def child_latency(presets: list[str], calls: int) -> None:
    """Print one JSON line per (preset, arch): median / p10 / p90 of a jitted policy step, in ms."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from isli.models import ENCODER_NAMES
    from tests.graphs import random_graph

    for preset in presets:
        for name in ENCODER_NAMES:
            net, params = _setup(preset, name)

            @jax.jit
            def policy_step(params, carry, obs, reset, key):
                carry, (logits, value) = net.apply(params, carry, obs, reset)
                action = jax.random.categorical(key, logits[0, 0])  # (2,): one index per action axis
                return carry, action, value[0, 0]

            obs = jax.tree.map(jnp.asarray, random_graph(1, (1, 1), N_AGENTS))
            reset = jnp.zeros((1, 1), bool)
            carry, key = net.initialize_carry(1), jax.random.PRNGKey(0)
            for _ in range(20):
                carry, action, value = policy_step(params, carry, obs, reset, key)
            jax.block_until_ready((carry, action, value))
            times = np.empty(calls)
            for i in range(calls):
                t0 = time.perf_counter()
                carry, action, value = policy_step(params, carry, obs, reset, key)
                jax.block_until_ready((carry, action, value))
                times[i] = time.perf_counter() - t0
            ms = np.percentile(times, [50, 10, 90]) * 1e3
            print(json.dumps(dict(part="latency", preset=preset, arch=name, median_ms=ms[0], p10_ms=ms[1],
                                  p90_ms=ms[2], calls=calls)), flush=True)


def child_throughput(presets: list[str], batch: int, reps: int) -> None:
    """Print one JSON line per (preset, arch): forward+backward samples/s on (T_TRAIN, batch) sequences."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from isli.models import ENCODER_NAMES
    from tests.graphs import random_graph

    rng = np.random.default_rng(0)
    obs = jax.tree.map(jnp.asarray, random_graph(2, (T_TRAIN, batch), N_AGENTS))
    resets = jnp.asarray(rng.uniform(size=(T_TRAIN, batch)) < 0.02).at[0].set(True)
    actions = jnp.asarray(rng.integers(0, 13, size=(T_TRAIN, batch, 2)))
    targets = jnp.asarray(rng.normal(size=(T_TRAIN, batch)), jnp.float32)
    for preset in presets:
        for name in ENCODER_NAMES:
            net, params = _setup(preset, name)

            def loss(params):
                _, (logits, value) = net.apply(params, net.initialize_carry(batch), obs, resets)
                logp = jnp.take_along_axis(jax.nn.log_softmax(logits), actions[..., None], -1)
                return jnp.mean((value - targets) ** 2) - jnp.mean(logp)

            step = jax.jit(jax.value_and_grad(loss))
            t0 = time.perf_counter()
            jax.block_until_ready(step(params))
            compile_s = time.perf_counter() - t0
            times = []
            for _ in range(reps):
                t0 = time.perf_counter()
                jax.block_until_ready(step(params))
                times.append(time.perf_counter() - t0)
            sec = float(np.median(times))
            print(json.dumps(dict(part="throughput", preset=preset, arch=name, T=T_TRAIN, B=batch,
                                  samples_per_s=T_TRAIN * batch / sec, step_ms=sec * 1e3,
                                  compile_s=compile_s, reps=reps)), flush=True)


def run_child(part: str, quick: bool) -> list[dict]:
    env = dict(os.environ)
    if part == "latency":
        env["XLA_FLAGS"] = (env.get("XLA_FLAGS", "") + " " + SINGLE_THREAD_FLAGS).strip()
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", part] + (["--quick"] if quick else [])
    out = subprocess.run(cmd, env=env, cwd=ROOT, check=True, capture_output=True, text=True)
    return [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer calls / repetitions (about 3 minutes)")
    ap.add_argument("--child", choices=["latency", "throughput"], help=argparse.SUPPRESS)
    args = ap.parse_args()
    presets = ["paper", "cpu"]
    if args.child == "latency":
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})  # one core, before jax starts
        child_latency(presets, calls=300 if args.quick else 3000)
        return
    if args.child == "throughput":
        child_throughput(presets, batch=16, reps=3 if args.quick else 10)
        return

    import jax

    print(f"machine (start): {machine()}; jax {jax.__version__}")
    lat = run_child("latency", args.quick)
    thr = run_child("throughput", args.quick)
    print(f"machine (end): {machine()}\n")
    print(f"Acting latency: one jitted policy step, T=1, B=1, N={N_AGENTS}, one core, one XLA thread "
          f"({lat[0]['calls']} calls)\n")
    print("| preset | arch | median ms | p10 ms | p90 ms |\n|---|---|---:|---:|---:|")
    for r in lat:
        print(f"| {r['preset']} | {r['arch']} | {r['median_ms']:.3f} | {r['p10_ms']:.3f} | {r['p90_ms']:.3f} |")
    print(f"\nTraining throughput: jitted forward+backward (value MSE + action log-likelihood), "
          f"T={T_TRAIN}, B={thr[0]['B']}, N={N_AGENTS}, default XLA threading (median of {thr[0]['reps']})\n")
    print("| preset | arch | samples/s | ms / step | compile s |\n|---|---|---:|---:|---:|")
    for r in thr:
        print(f"| {r['preset']} | {r['arch']} | {r['samples_per_s']:,.0f} | {r['step_ms']:.1f} | "
              f"{r['compile_s']:.1f} |")


if __name__ == "__main__":
    main()
