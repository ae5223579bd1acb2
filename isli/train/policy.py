"""The prober's policy as PPO uses it: one factorized categorical per velocity axis (two axes of 13 actions,
paper "Action space") and the critic's value, one step of the recurrent S5 network at a time.

Shapes: B envs; logits (..., 2, 13); an action (..., 2) int32.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

from isli.env.types import Graph
from isli.train.setup import Setup


def policy_step(setup: Setup, params, carry, obs: Graph, reset, key):
    """One acting step for B envs: returns (new carry, action (B,2), log_prob (B,), value (B,))."""
    seq = jax.tree_util.tree_map(lambda x: x[None], obs)
    carry, (logits, value) = setup.net.apply(params, carry, seq, reset[None])
    logits, value = logits[0], value[0]
    action = jax.random.categorical(key, logits)  # (B, 2): one categorical per velocity axis
    return carry, action.astype(jnp.int32), log_prob_of(logits, action), value


def log_prob_of(logits, action):
    """Log-probability of the factorized action: the sum over the two axes. logits (..., 2, 13)."""
    logp = jax.nn.log_softmax(logits)
    return jnp.take_along_axis(logp, action[..., None], axis=-1)[..., 0].sum(-1)


def entropy_of(logits):
    """Entropy of the factorized action distribution, summed over the two axes."""
    logp = jax.nn.log_softmax(logits)
    return -(jnp.exp(logp) * logp).sum(-1).sum(-1)


def value_of(setup: Setup, params, carry, obs: Graph, reset):
    """Critic value (B,) of one observation per env, given the S5 state before it."""
    seq = jax.tree_util.tree_map(lambda x: x[None], obs)
    _, (_, value) = setup.net.apply(params, carry, seq, reset[None])
    return value[0]
