"""Where one PPO update's time goes, at the default training preset (N = 15, TGR, S5 32 x 2).

    .venv/bin/python bench/ppo_profile.py [--arch tgr] [--repeats 3]

Each piece of `isli.train.ppo.update_step` is jitted alone (one seed, no vmap) and timed after a compile,
best of `repeats`, in one run so the shares are comparable: the env alone (random actions), the
rollout as PPO runs it (policy forward + env + the bootstrap critic forward), the rollout without
bootstrapping, GAE, and the PPO epochs (forward + backward over every minibatch).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from functools import partial
from pathlib import Path

os.environ.setdefault("JAX_PLATFORMS", "cpu")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
from hydra import compose, initialize_config_dir  # noqa: E402

from isli import env as isli_env  # noqa: E402
from machine import machine  # noqa: E402
from isli.config import register_configs, to_container, typed  # noqa: E402
from isli.train.policy import value_of  # noqa: E402
from isli.train.ppo import compute_gae, env_step, init_runner, update_epoch  # noqa: E402
from isli.train.setup import make_setup  # noqa: E402

CONF = Path(__file__).resolve().parents[1] / "conf"


def best_time(fn, args, repeats: int) -> float:
    jax.block_until_ready(fn(*args))
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--arch", default="tgr")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    register_configs()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=["logger=none", f"+arch={args.arch}"])
        no_boot = compose("config", overrides=["logger=none", f"+arch={args.arch}", "ppo.bootstrap_truncation=false",
                                               "ppo.bootstrap_lost=false"])
    setup, setup_nb = make_setup(typed(to_container(cfg))), make_setup(typed(to_container(no_boot)))
    runner = jax.jit(partial(init_runner, setup))(jax.random.PRNGKey(0))
    T, B = setup.ppo.num_steps, setup.ppo.num_envs

    def rollout(s, r):
        return jax.lax.scan(partial(env_step, s, s.env_params), r, None, T)

    def env_only(r):
        step = jax.vmap(isli_env.step, in_axes=(0, 0, 0, None))

        def body(carry, t):
            st, key = carry
            key, ka, ke = jax.random.split(key, 3)
            action = jax.random.randint(ka, (B, 2), 0, isli_env.NUM_ACTIONS, jnp.int32)
            obs, st, rew, done, _ = step(jax.random.split(ke, B), st, action, setup.env_params)
            return (st, key), rew.sum() + obs.nodes.sum()
        return jax.lax.scan(body, (r.env_state, r.key), jnp.arange(T))

    roll = jax.jit(partial(rollout, setup))
    roll_nb = jax.jit(partial(rollout, setup_nb))
    runner2, traj = roll(runner)
    last = value_of(setup, runner2.train_state.params, runner2.carry, runner2.obs, runner2.reset)
    gae = jax.jit(partial(compute_gae, setup))
    adv, targets = gae(traj, last)

    def epochs(r, traj, adv, targets):
        state = (r.train_state, r.carry, traj, adv, targets, r.key)
        return jax.lax.scan(partial(update_epoch, setup), state, None, setup.ppo.update_epochs)

    parts = {
        "env alone (random actions)": (jax.jit(env_only), (runner,)),
        "rollout without bootstrap (policy + env)": (roll_nb, (runner,)),
        "rollout as trained (policy + env + bootstrap critic)": (roll, (runner,)),
        "GAE": (gae, (traj, last)),
        f"{setup.ppo.update_epochs} epochs x {setup.ppo.num_minibatches} minibatches (fwd + bwd)":
            (jax.jit(epochs), (runner, traj, adv, targets)),
    }
    print(f"machine: {machine()}; jax {jax.__version__}")
    print(f"arch {args.arch}, N = {setup.env_params.num_agents}, B = {B} envs x T = {T} steps per update, "
          f"best of {args.repeats}")
    times = {name: best_time(fn, a, args.repeats) for name, (fn, a) in parts.items()}
    update = times["rollout as trained (policy + env + bootstrap critic)"] + times["GAE"] + times[list(parts)[-1]]
    print(f"{'piece':<58} {'ms':>9} {'% of update':>12}")
    for name, t in times.items():
        print(f"{name:<58} {1e3 * t:>9.1f} {100 * t / update:>11.1f}%")
    print(f"{'one update (rollout as trained + GAE + epochs)':<58} {1e3 * update:>9.1f} {100.0:>11.1f}%  "
          f"= {B * T / update:,.0f} env steps/s")
    print(f"machine (end): {machine()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
