"""The held-out identification probe of a training run: how often the prober, as evaluated, finds the leader.

Every `train.heldout_every_updates` updates, the trained network acts greedily (the evaluation's default,
eval.baselines.greedy) in `train.heldout_episodes` fresh episodes at N = `train.heldout_num_agents`,
v_max = `train.heldout_v_max`, on the env's full max_steps; each episode is scored at its end by the
estimator-free identification (argmax q: the most-touched agent is the leader, ties split; isli.env's
info["argmax_correct"]) and the leader's share of the interactions. The episodes are the same at every
probe (fixed keys, apart from the training stream), so the curve compares like with like. Nothing here
touches the training state: a run with the probe on learns exactly what it learns with it off.

Logged per probe in metrics.parquet (NaN on other updates): heldout_argmax_q, heldout_leader_share and
heldout_s (the probe's wall time, not counted in wall_time_s). bench/time_to_skill.py reads them.
"""
from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp

from isli import env as isli_env
from isli.probers.registry import make_policy

HELDOUT_KEY = 0x5EED  # folded into the run's seed: probe episodes never share keys with training


def make_heldout(setup, seed: int, num_agents: int, v_max: float, episodes: int, stream: int = HELDOUT_KEY):
    """probe(params with a leading seed axis) -> {"heldout_argmax_q": (S,), "heldout_leader_share": (S,)}.

    `stream` is folded into the seed for the episodes' keys: another stream gives other episodes (the
    checkpoint selection's validation episodes, isli.train.select)."""
    env_params = setup.env_params.replace(num_agents=int(num_agents), v_max=float(v_max), hide_mask=None)
    policy = make_policy("learned", env_params, net=setup.net, greedy=True)
    keys = jax.random.split(jax.random.fold_in(jax.random.PRNGKey(seed), int(stream)), episodes)
    probe = jax.jit(jax.vmap(partial(_probe_one_seed, policy, int(env_params.max_steps)), in_axes=(0, None, None)))
    # the env's numbers and the episodes' keys are arguments, not constants: one program per shape
    return lambda params: probe(params, env_params, keys)


def _probe_one_seed(policy, steps: int, params, env_params, keys):
    """One seed's probe: greedy episodes of `steps` steps from `keys`, each scored at its first end."""
    episodes = keys.shape[0]
    obs, state = jax.vmap(isli_env.reset, in_axes=(0, None))(keys, env_params)
    first = jnp.ones((episodes,), bool)
    ended = jnp.zeros((episodes,), bool)
    score = (jnp.zeros((episodes,)), jnp.zeros((episodes,)))

    def body(c, k):
        carry, obs, state, first, ended, (hit, share) = c
        step_keys = jax.vmap(lambda e: jax.random.fold_in(e, k))(keys)
        carry, action = policy.act(params, carry, obs, first, step_keys)
        obs, state, _, done, info = jax.vmap(isli_env.step_env, in_axes=(0, 0, 0, None))(
            step_keys, state, action, env_params)
        now = done & ~ended  # each episode is scored once, at its first end
        hit = jnp.where(now, info["argmax_correct"], hit)
        share = jnp.where(now, info["leader_share"], share)
        return (carry, obs, state, jnp.zeros_like(first), ended | done, (hit, share)), None

    init = (policy.init_carry(episodes), obs, state, first, ended, score)
    (*_, (hit, share)), _ = jax.lax.scan(body, init, jnp.arange(steps))
    return {"heldout_argmax_q": jnp.mean(hit), "heldout_leader_share": jnp.mean(share)}


def probe_due(done: int, n: int, every: int, num_updates: int) -> bool:
    """After a chunk of n updates that ended at `done`: did it cross a multiple of `every`, or end training?"""
    if every <= 0:
        return False
    return done // every > (done - n) // every or done == num_updates
