"""The held-out identification probe of a training run: how often the prober, as evaluated, finds the leader.

Every `train.heldout_every_updates` updates, the trained network acts greedily (the evaluation's default,
eval.baselines.greedy) in `train.heldout_episodes` fresh episodes at N = `train.heldout_num_agents`,
v_max = `train.heldout_v_max`, on the env's full max_steps, played by the evaluation's compiled rollout
(isli.probers.program); each episode is scored at its first end by the estimator-free identification
(argmax q: the most-touched agent is the leader, ties split; isli.env.identification) and the leader's share
of the interactions. The episodes are the same at every probe (fixed keys, apart from the training stream), so
the curve compares like with like. Nothing here
touches the training state: a run with the probe on learns exactly what it learns with it off.

Logged per probe in metrics.parquet (NaN on other updates): heldout_argmax_q, heldout_leader_share and
heldout_s (the probe's wall time, not counted in wall_time_s). bench/time_to_skill.py reads them.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

from isli import env as isli_env
from isli.probers.program import compiled_rollout
from isli.probers.registry import make_policy

HELDOUT_KEY = 0x5EED  # folded into the run's seed: probe episodes never share keys with training


def make_heldout(setup, seed: int, num_agents: int, v_max: float, episodes: int, stream: int = HELDOUT_KEY):
    """probe(params with a leading seed axis) -> {"heldout_argmax_q": (S,), "heldout_leader_share": (S,)}.

    The episodes are the evaluation's rollout (isli.probers.program) with one key per episode for all its
    streams. `stream` is folded into the seed for the episodes' keys: another stream gives other episodes (the
    checkpoint selection's validation episodes, isli.train.select)."""
    env_params = setup.env_params.replace(num_agents=int(num_agents), v_max=float(v_max), hide_mask=None)
    policy = make_policy("learned", env_params, net=setup.net, greedy=True)
    keys = jax.random.split(jax.random.fold_in(jax.random.PRNGKey(seed), int(stream)), episodes)
    speeds = jnp.full((episodes,), env_params.v_max, jnp.float32)
    rollout = compiled_rollout(policy, int(env_params.max_steps), streams="one")
    # the env's numbers and the episodes' keys are arguments, not constants: one program per shape
    score = jax.jit(lambda params, env, v, k: scores_at_end(rollout(params, env, v, k, 0)))
    return lambda params: score(params, env_params, speeds, keys)


def scores_at_end(batch) -> dict:
    """Each episode's identification at its first end (its counts are frozen from then on), averaged over the
    episodes of each seed: (S,) argmax q and leader share (isli.env.identification)."""
    final = jax.vmap(jax.vmap(isli_env.identification))(batch.counts[:, :, -1], batch.leader)
    return {"heldout_argmax_q": jnp.mean(final["argmax_correct"], axis=1),
            "heldout_leader_share": jnp.mean(final["leader_share"], axis=1)}


def probe_due(done: int, n: int, every: int, num_updates: int) -> bool:
    """After a chunk of n updates that ended at `done`: did it cross a multiple of `every`, or end training?"""
    if every <= 0:
        return False
    return done // every > (done - n) // every or done == num_updates
