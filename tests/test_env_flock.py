"""Flock quality at Set A (cohesive, reaches its goal) and passive leader guessers against chance.

The prober is parked far away (no interactions), so this measures the swarm alone. As a script it
prints the full report that isli/env/PARAMS.md quotes:

    .venv/bin/python tests/test_env_flock.py --episodes 200
"""
from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from isli.env import make_params, reset, step_env

GUESSERS = ("front_most", "fastest", "slowest", "steadiest_heading", "smallest_nn_dist", "most_goalward")
WARMUP = 20  # policy steps (1 s) skipped before the guessers start averaging


def _unit(v):
    n = jnp.linalg.norm(v, axis=-1, keepdims=True)
    return jnp.where(n > 0, v / jnp.where(n > 0, n, 1.0), 0.0)


def flock_rollout(params, num_episodes: int, seed: int = 0):
    """Per-episode statistics of num_episodes swarms run for params.max_steps steps (vmapped, jitted).

    Returns a dict of numpy arrays: arrived (E,), t_arrive (E,) steps, far_max (E,) largest
    agent-centroid distance, nn_min (E,) smallest pairwise distance, polarisation (E,), leader (E,),
    and one (E,) pick per passive guesser. Statistics stop at arrival.
    """
    n = params.num_agents
    # parked, never lost; arrival within 1 m of the goal marks the end of the transit these statistics describe
    watch = params.replace(term_dist=1e4, prober_dist_min=200.0, prober_dist_max=200.0, goal_tol=1.0)
    keys = jax.random.split(jax.random.PRNGKey(seed), num_episodes)
    action = jnp.full((num_episodes, 2), 6, jnp.int32)  # standing still
    steps = int(params.max_steps)
    eye = jnp.eye(n, dtype=bool)

    def run(keys):
        _, st = jax.vmap(reset, (0, None))(keys, watch)
        zeros = jnp.zeros((num_episodes, n))
        acc = dict(front=zeros, speed=zeros, turn=zeros, nn=zeros, goalward=zeros, count=jnp.zeros(num_episodes),
                   far=jnp.zeros(num_episodes), nn_min=jnp.full(num_episodes, jnp.inf), pol=jnp.zeros(num_episodes),
                   alive=jnp.ones(num_episodes, bool), t_arrive=jnp.full(num_episodes, steps))

        def body(carry, t):
            st, acc = carry
            _, st2, _, _, info = jax.vmap(step_env, (0, 0, 0, None))(keys, st, action, watch)
            alive = acc["alive"]
            c0, c1 = st.p.mean(1), st2.p.mean(1)
            rel = st2.p - c1[:, None]
            d = jnp.linalg.norm(st2.p[:, :, None] - st2.p[:, None], axis=-1)
            nn = jnp.min(jnp.where(eye, jnp.inf, d), axis=-1)
            heading = jnp.stack([jnp.cos(st2.theta), jnp.sin(st2.theta)], -1)
            speed = jnp.linalg.norm(st2.p - st.p, axis=-1) / watch.dt
            turn = jnp.abs(jnp.angle(jnp.exp(1j * (st2.theta - st.theta))))
            front = jnp.sum(rel * _unit(c1 - c0)[:, None], -1)
            goalward = jnp.sum(heading * _unit(st2.goal[:, None] - st2.p), -1)
            w = (alive & (t >= WARMUP)).astype(jnp.float32)[:, None]
            acc = dict(
                front=acc["front"] + w * front, speed=acc["speed"] + w * speed, turn=acc["turn"] + w * turn,
                nn=acc["nn"] + w * nn, goalward=acc["goalward"] + w * goalward, count=acc["count"] + w[:, 0],
                far=jnp.where(alive, jnp.maximum(acc["far"], jnp.linalg.norm(rel, axis=-1).max(-1)), acc["far"]),
                nn_min=jnp.where(alive, jnp.minimum(acc["nn_min"], nn.min(-1)), acc["nn_min"]),
                pol=acc["pol"] + alive * jnp.linalg.norm(heading.mean(1), axis=-1),
                alive=alive & ~info["reached_goal"],
                t_arrive=jnp.where(alive & info["reached_goal"], t + 1, acc["t_arrive"]),
            )
            return (st2, acc), None

        (_, acc), _ = jax.lax.scan(body, (st, acc), jnp.arange(steps))
        return st.leader, acc

    leader, acc = jax.jit(run)(keys)
    acc = {k: np.asarray(v) for k, v in acc.items()}
    out = dict(arrived=~acc["alive"], t_arrive=acc["t_arrive"], far_max=acc["far"], nn_min=acc["nn_min"],
               polarisation=acc["pol"] / np.maximum(acc["t_arrive"], 1), leader=np.asarray(leader))
    picks = dict(front_most=acc["front"].argmax(1), fastest=acc["speed"].argmax(1), slowest=acc["speed"].argmin(1),
                 steadiest_heading=acc["turn"].argmin(1), smallest_nn_dist=acc["nn"].argmin(1),
                 most_goalward=acc["goalward"].argmax(1))
    out.update(picks)
    return out


def guesser_accuracy(stats):
    """Fraction of episodes in which each passive guesser picks the leader."""
    return {g: float(np.mean(stats[g] == stats["leader"])) for g in GUESSERS}


@pytest.mark.parametrize("leader_rule", ["paper", "boid"])
def test_set_a_flock_is_cohesive_and_reaches_the_goal(leader_rule):
    # set C, N = 15, v_max = 0.3: set A's flock (the contact model differs, and no one is touched)
    params = make_params({"leader_rule": leader_rule})
    stats = flock_rollout(params, num_episodes=24, seed=0)
    assert stats["arrived"].mean() >= 0.9  # 100% over 64 episodes under either leader (boid: 200 episodes)
    assert np.median(stats["far_max"]) < 1.6  # the farthest agent a median 1.1 m (boid) / 1.5 m (paper) from the centre
    assert stats["far_max"].max() < 3.0  # no agent lost (as written with p_i - p_j: a median 35 m)
    assert stats["nn_min"].min() > 0.05  # no collisions: separation keeps agents apart
    assert np.median(stats["polarisation"]) > 0.6
    assert np.median(stats["t_arrive"]) * float(params.dt) < 90.0  # well inside the 100 s episode
    acc = guesser_accuracy(stats)  # against chance 1/15 = 0.067 (64 episodes, 2026-12-17)
    if leader_rule == "boid":
        assert acc["smallest_nn_dist"] >= 0.9  # the followers crowd the leader: its passive tell (1.000)
        assert acc["fastest"] <= 0.1  # far below chance: the leader is never the fastest (0.000)
    else:
        assert acc["front_most"] >= 0.8  # the paper's leader leads from the front (0.906) ...
        assert acc["steadiest_heading"] >= 0.9  # ... on the steadiest heading (1.000): its passive tells
        assert acc["smallest_nn_dist"] <= 0.2  # and is not where the followers crowd (0.016)


def _report(name, overrides, episodes, seed):
    params = make_params(overrides)
    t0 = time.perf_counter()
    stats = flock_rollout(params, episodes, seed)
    dt = float(params.dt)
    acc = guesser_accuracy(stats)
    arrived = stats["arrived"]
    print(f"\n## {name}  (N={params.num_agents}, v_max={params.v_max}, {episodes} episodes, "
          f"{time.perf_counter() - t0:.0f} s)")
    print(f"arrived {arrived.mean():.1%}, median time {np.median(stats['t_arrive'][arrived]) * dt:.1f} s; "
          f"farthest agent from centre: median {np.median(stats['far_max']):.2f} m, max {stats['far_max'].max():.2f} m; "
          f"closest pair {stats['nn_min'].min():.3f} m; polarisation {np.median(stats['polarisation']):.2f}")
    print(f"chance 1/N = {1 / params.num_agents:.3f}; " + ", ".join(f"{g} {a:.3f}" for g, a in acc.items()))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    _report("Set A", {}, args.episodes, args.seed)
    _report("Set B (strong leader)", {"w_L": 25.0, "K_La": 0.0}, args.episodes, args.seed)
    _report("Set A, N = 6", {"num_agents": 6}, args.episodes, args.seed)
    _report("Set A, v_max = 0.5", {"v_max": 0.5}, args.episodes, args.seed)
    _report("Set A, paper leader law", {"leader_rule": "paper"}, args.episodes, args.seed)
