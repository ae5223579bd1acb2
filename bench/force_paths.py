"""The swarm's forces by hand against jax.grad of the energy: env steps/s side by side in one run.

    .venv/bin/python bench/force_paths.py [--quick]

For each N it compiles the same auto-reset env rollout (bench/env_throughput.py's `jax_rollout_fn`)
on both force paths (env.forces = by_hand | autodiff) and times them alternately, A B A B ..., so
both see the same machine load; the ratio is the figure, the absolute rates are for this machine.
It also checks that the two paths' forces agree on the states it ran.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from env_throughput import jax_rollout_fn  # noqa: E402
from machine import machine  # noqa: E402
from isli.env import make_params, reset  # noqa: E402
from isli.env.energy import energy_gradients, energy_gradients_by_hand  # noqa: E402

PATHS = ("autodiff", "by_hand")


def compiled_rollout(n: int, path: str, batch: int, steps: int):
    params = make_params({"num_agents": n, "forces": path})
    _, st = jax.jit(jax.vmap(reset, in_axes=(0, None)))(jax.random.split(jax.random.PRNGKey(0), batch), params)
    fn = jax_rollout_fn(params, batch, steps).lower(st, jax.random.PRNGKey(1)).compile()
    st, acc = fn(st, jax.random.PRNGKey(2))
    jax.block_until_ready(acc)
    return fn, st


def max_force_gap(n: int, st) -> float:
    """Largest |by_hand - autodiff| over the forces of every env state reached."""
    params = make_params({"num_agents": n})
    il = jnp.arange(n)[None] == st.leader[:, None]
    u, s = jnp.tile(jnp.array([[1.0, 0.0]]), (il.shape[0], 1)), jnp.full((il.shape[0],), 0.5)
    args = (st.p[..., 0], st.p[..., 1], st.theta, il, u, s)
    f = lambda g: jax.jit(jax.vmap(lambda *a: g(*a, params)))(*args)  # noqa: E731
    return max(float(jnp.abs(a - b).max()) for a, b in zip(f(energy_gradients_by_hand), f(energy_gradients)))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps and repeats")
    args = ap.parse_args()
    batch, steps, repeats = (4096, 20, 3) if args.quick else (4096, 50, 5)
    print(f"machine (start): {machine()}; jax {jax.__version__}")
    print(f"B = {batch} envs x T = {steps} steps per call, best of {repeats} alternating calls per path")
    print(f"{'N':>3} {'autodiff steps/s':>17} {'by_hand steps/s':>16} {'ratio':>6} {'max |force gap|':>16}")
    for n in (6, 15, 19):
        fns = {path: compiled_rollout(n, path, batch, steps) for path in PATHS}
        best = {path: np.inf for path in PATHS}
        for r in range(repeats):
            for path in PATHS:
                fn, st = fns[path]
                t0 = time.perf_counter()
                st, acc = fn(st, jax.random.PRNGKey(10 + r))
                jax.block_until_ready(acc)
                best[path] = min(best[path], time.perf_counter() - t0)
                fns[path] = (fn, st)
        rate = {path: batch * steps / best[path] for path in PATHS}
        gap = max_force_gap(n, fns["by_hand"][1])
        print(f"{n:>3} {rate['autodiff']:>17,.0f} {rate['by_hand']:>16,.0f} {rate['by_hand'] / rate['autodiff']:>5.2f}x"
              f" {gap:>16.1e}")
    print(f"machine (end): {machine()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
