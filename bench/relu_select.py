"""The RelationNet's ReLU without a select (isli/models/activations.py) against jax.nn.relu, side by side.

    .venv/bin/python bench/relu_select.py [--calls 21]

1. The kernel behind it: sums over 8.4M float32 (one minibatch's (64, 16, 16, 16, 32) pairwise array) of
   where(x > 0, 1, 0), of max(x, 0), and of the select-free step min(ceil(max(x, 0)), 1).
2. One jitted encoder forward + backward (a PPO minibatch of the default preset: 64 steps x 16 envs, N = 15,
   cpu widths) with the RelationNet on either ReLU, in one process, calls alternating; and the largest
   difference between the two's loss and gradients (0: bit for bit).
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
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from machine import machine  # noqa: E402

import isli.models.relation_net as relation_net  # noqa: E402
from isli.models.activations import relu, step_gt  # noqa: E402
from kernel_profile import encoder_minibatch  # noqa: E402


def median_ms(fn, args, calls: int) -> float:
    jax.block_until_ready(fn(*args))
    times = []
    for _ in range(calls):
        start = time.perf_counter()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def kernels(calls: int) -> None:
    x = jax.random.normal(jax.random.PRNGKey(0), (64 * 16 * 16 * 16 * 32,))
    forms = {"sum where(x > 0, 1, 0)": lambda x: jnp.sum(jnp.where(x > 0, 1.0, 0.0)),
             "sum max(x, 0)": lambda x: jnp.sum(jnp.maximum(x, 0.0)),
             "sum min(ceil(max(x, 0)), 1)": lambda x: jnp.sum(step_gt(x))}
    print(f"| reduction over {x.size:,} float32 | median ms |\n|---|---:|")
    for name, fn in forms.items():
        print(f"| {name} | {median_ms(jax.jit(fn), (x,), calls):.2f} |")


def encoder(calls: int) -> None:
    fns, results = {}, {}
    for name, act in {"jax.nn.relu": jax.nn.relu, "isli relu": relu}.items():
        relation_net.relu = act  # read when the module is traced, below
        for arch in ("gat_ds_rn", "tgr"):
            enc, params, obs = encoder_minibatch(arch)
            fn = jax.jit(jax.value_and_grad(lambda p, enc=enc, obs=obs: jnp.sum(jnp.tanh(enc.apply(p, obs)))))
            results[(arch, name)] = jax.block_until_ready(fn(params))
            fns[(arch, name)] = (fn, params)
    relation_net.relu = relu
    times: dict = {key: [] for key in fns}
    for _ in range(calls):  # alternate, so that both see the same load
        for key, (fn, params) in fns.items():
            start = time.perf_counter()
            jax.block_until_ready(fn(params))
            times[key].append(time.perf_counter() - start)
    print("\n| encoder fwd + bwd | jax.nn.relu ms | isli relu ms | ratio | max abs difference |\n|---|---:|---:|---:|---:|")
    for arch in ("gat_ds_rn", "tgr"):
        old, new = (1e3 * float(np.median(times[(arch, n)])) for n in ("jax.nn.relu", "isli relu"))
        gap = max(float(jnp.max(jnp.abs(a - b))) for a, b in
                  zip(jax.tree.leaves(results[(arch, "jax.nn.relu")]), jax.tree.leaves(results[(arch, "isli relu")])))
        print(f"| {arch} | {old:.1f} | {new:.1f} | {old / new:.2f}x | {gap:.1e} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--calls", type=int, default=21)
    args = ap.parse_args()
    print(f"machine (start): {machine()}; jax {jax.__version__}")
    kernels(args.calls)
    encoder(args.calls)
    print(f"machine (end): {machine()}")


if __name__ == "__main__":
    main()
