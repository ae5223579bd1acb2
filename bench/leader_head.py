"""Does the trained prober's network know where the leader is? Its auxiliary leader head, measured.

The shipped TGR prober was trained with a head that regresses the leader's offset (prober frame; a
privileged label while training only). This rolls the network out in the run's env (100 s episodes), driven
in each of the ways below, and compares the head's guess with a guess that knows nothing about the leader, the
flock centroid:
  * mean squared error of the offset (m^2), head vs centroid;
  * "nearest agent to the guess is the leader" per step, head vs centroid, against chance 1/N.
Printed per time window and per driver, so an identification that builds up over the episode shows, and so does
a guess that holds from afar but not in contact. The drivers: the actor as trained, sampled and argmax; the
station-keeping and the intercepting oracle's controllers (isli.train.privileged.teacher_action) aimed at the
head's guess; the intercepting controller aimed at the agent nearest the guess (the head as a classifier); and
the same controller on the true leader (the oracle, for scale). Per episode: the leader share of interactions
and the estimator-free argmax-q accuracy.

    .venv/bin/python bench/leader_head.py [--run trained/runs/tgr-a81e9c31f3] [--envs 32] [--n 15 19]
        [--checkpoint last] [--drives ...]
"""
from __future__ import annotations

import argparse
import os
import platform

import jax
import jax.numpy as jnp
import numpy as np

from isli import env as isli_env
from isli.env.geometry import rotate
from isli.evaluate.source import load_source
from isli.train.privileged import teacher_action
from isli.runs.record import RunRecord

WINDOWS_S = ((0, 10), (10, 30), (30, 60), (60, 100))
HEAD_TEACHERS = {"head": "oracle_station", "head_intercept": "oracle_intercept"}
DRIVES = {"actor": "the trained actor, sampled", "greedy": "the trained actor, argmax action",
          "head": "station-keeping on the head's guess", "head_intercept": "intercepting the head's guess",
          "snap_intercept": "intercepting the agent nearest the head's guess",
          "oracle_intercept": "intercepting the true leader (the oracle)"}


def rollout(source, num_agents: int, envs: int, steps: int, seed: int, drive: str = "actor"):
    """drive: "actor" (the trained policy's sampled action), "greedy" (its argmax action), "head" (station-keeping
    on the head's guess) or "head_intercept" (oracle_intercept's controller on the head's guess)."""
    cfg = dict(source.container["env"], num_agents=num_agents, max_steps=steps)
    params_env = isli_env.make_params(cfg)
    net = source.net
    params = jax.tree_util.tree_map(lambda x: x[0], source.params)  # the first trained seed
    keys = jax.random.split(jax.random.PRNGKey(seed), envs)
    obs, state = jax.vmap(isli_env.reset, in_axes=(0, None))(keys, params_env)
    carry = net.initialize_carry(envs)
    reset = jnp.ones((envs,), bool)

    def body(c, key):
        carry, obs, state, reset = c
        seq = jax.tree_util.tree_map(lambda x: x[None], obs)
        (carry, (logits, _)), sown = net.apply(params, carry, seq, reset[None], mutable=["intermediates"])
        guess = sown["intermediates"]["leader_guess"][0][0]  # (B, 2) prober frame
        k_act, k_env = jax.random.split(key)
        rel = jax.vmap(lambda s: rotate(s.p - s.p_p, -s.theta_p))(state)  # (B, N, 2) agents in the prober frame
        if drive in HEAD_TEACHERS:
            action = jax.vmap(teacher_action, in_axes=(None, None, 0, 0))(params_env, HEAD_TEACHERS[drive], guess, obs)
        elif drive in ("snap_intercept", "oracle_intercept"):  # the agent nearest the head's guess, or the leader
            # (true positions: set C observes them without noise)
            nearest = jnp.argmin(jnp.sum((rel - guess[:, None]) ** 2, -1), -1)
            target = nearest if drive == "snap_intercept" else state.leader
            action = jax.vmap(teacher_action, in_axes=(None, None, 0, 0))(
                params_env, "oracle_intercept", rel[jnp.arange(envs), target], obs)
        elif drive == "greedy":
            action = jnp.argmax(logits[0], axis=-1).astype(jnp.int32)
        else:
            action = jax.random.categorical(k_act, logits[0]).astype(jnp.int32)
        leader = state.leader
        true = rel[jnp.arange(envs), leader]
        centroid = rel.mean(1)
        near_head = jnp.argmin(jnp.sum((rel - guess[:, None]) ** 2, -1), -1) == leader
        near_centroid = jnp.argmin(jnp.sum((rel - centroid[:, None]) ** 2, -1), -1) == leader
        out = (jnp.sum((guess - true) ** 2, -1), jnp.sum((centroid - true) ** 2, -1), near_head, near_centroid)
        ks = jax.random.split(k_env, envs)
        obs, state, _, done, info = jax.vmap(isli_env.step_env, in_axes=(0, 0, 0, None))(ks, state, action, params_env)
        ended = (done, info["leader_share"], info["argmax_correct"])
        return (carry, obs, state, jnp.zeros_like(reset)), (out, ended)

    _, (out, (done, share, argmax)) = jax.jit(lambda c, k: jax.lax.scan(body, c, k))(
        (carry, obs, state, reset), jax.random.split(jax.random.PRNGKey(seed + 1), steps))
    done = np.array(done)
    done[-1] = True  # an episode still running at the last step ends there
    first = np.argmax(done, 0)  # (B,) each episode's end step
    cols = np.arange(envs)
    outcome = {"leader_share": np.asarray(share)[first, cols], "argmax_correct": np.asarray(argmax)[first, cols]}
    alive = np.arange(steps)[:, None] <= first[None, :]  # (K, B): steps up to each episode's end
    return [np.asarray(x) for x in out], alive, float(params_env.dt), outcome


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", default="trained/runs/tgr-a81e9c31f3")
    parser.add_argument("--envs", type=int, default=32)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--n", type=int, nargs="+", default=[15, 19])
    parser.add_argument("--checkpoint", default="last", help="eval.checkpoint's forms: last, an update, a criterion")
    parser.add_argument("--drives", nargs="+", default=list(DRIVES), choices=list(DRIVES))
    args = parser.parse_args()
    source = load_source(RunRecord(args.run), checkpoint=args.checkpoint)
    print(f"# {platform.processor() or platform.machine()}, load {os.getloadavg()[0]:.2f}; run {source.run_id} "
          f"(seed 0, checkpoint {args.checkpoint}); {args.envs} episodes of {args.steps} steps per N; the run's env")
    print("| N | driven by | window s | steps | head MSE m^2 | centroid MSE m^2 | head: nearest is leader | "
          "centroid: nearest is leader | chance |")
    print("|---|---|---|---|---|---|---|---|---|")
    closed = {}
    for n in args.n:
        for drive in args.drives:
            label = DRIVES[drive]
            (mse_h, mse_c, hit_h, hit_c), alive, dt, closed[n, drive] = rollout(source, n, args.envs, args.steps,
                                                                                seed=7, drive=drive)
            t = np.arange(args.steps)[:, None] * dt
            for lo, hi in WINDOWS_S:
                m = alive & (t >= lo) & (t < hi)
                if m.sum() == 0:
                    continue
                print(f"| {n} | {label} | {lo}-{hi} | {int(m.sum())} | {mse_h[m].mean():.3f} | {mse_c[m].mean():.3f} | "
                      f"{hit_h[m].mean():.1%} | {hit_c[m].mean():.1%} | {1 / n:.1%} |")
    print("\n| N | driven by | episodes | leader share | argmax-q accuracy | chance |")
    print("|---|---|---|---|---|---|")
    for (n, drive), o in closed.items():
        print(f"| {n} | {DRIVES[drive]} | {len(o['leader_share'])} | {o['leader_share'].mean():.3f} | "
              f"{o['argmax_correct'].mean():.1%} | {1 / n:.1%} |")

if __name__ == "__main__":
    main()
