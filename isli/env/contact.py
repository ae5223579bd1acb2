"""The prober's contact with the swarm: the push it gives (paper eq. (force_model)), its recoil, the count.

The paper's push (p_i - p_p) / ||p_i - p_p||^2 is unbounded: at r_p = 0.3 m it moves an agent at
3.3 m/s and the prober back at the same speed, against a 0.3 m/s prober, so contact lasts a few
steps (docs/design.md, "The contact model"). `push_cap` bounds it: the push on every
agent, and the prober's recoil, are clipped in norm to push_cap * v_max (set C: 0.5). An infinite
cap is the paper's literal push, bit for bit.
"""
from __future__ import annotations

import jax.numpy as jnp

from isli.env.params import EnvParams

_TINY = 1e-12


def prober_neighbourhood(d2, r_p):
    """paper eq. prober_neigh: The prober's neighbourhood N_p = {i | 0 < d_ip <= r_p} as a mask (N,) from squared distances d2 (N,).

    "0 <" is d2 > _TINY, so an agent on top of the prober (no direction to push it in) is not in it."""
    return (d2 > _TINY) & (d2 <= r_p * r_p)


def interaction_force(x, y, p_p, r_p):
    """paper eq. force_model: f_pi = 1[i in N_p] (p_i - p_p) / ||p_i - p_p||^2 as (fx, fy), each (N,).

    paper eq. (force_model); acts on every agent, the leader included; 0 at d = 0.
    """
    rx, ry = x - p_p[0], y - p_p[1]
    d2 = rx * rx + ry * ry
    near = prober_neighbourhood(d2, r_p)
    inv = jnp.where(near, 1.0 / jnp.where(near, d2, 1.0), 0.0)
    return rx * inv, ry * inv


def cap_speed(fx, fy, limit):
    """(fx, fy) scaled down so that sqrt(fx^2 + fy^2) <= limit (broadcasts; limit may be inf).

    Where the norm is within the limit the scale is exactly 1, so an infinite limit changes nothing.
    """
    norm = jnp.sqrt(fx * fx + fy * fy)
    over = norm > limit
    scale = jnp.where(over, limit / jnp.where(over, norm, 1.0), 1.0)
    return fx * scale, fy * scale


def push_limit(params: EnvParams):
    """The largest push speed, m/s: push_cap * v_max (inf for the paper's unbounded push)."""
    return params.push_cap * params.v_max


def push_forces(x, y, p_p, params: EnvParams):
    """(fx, fy) (N,) on the agents and the prober's recoil (2,) = the capped sum of those pushes.

    Paper eq. (force_model) within r_p, each agent's push capped at `push_limit`; the recoil
    sum_i f_pi of eq. (flock_dynamics) capped at the same speed (a prober pressing on two agents
    is not thrown back twice as fast as it can drive).
    """
    fx, fy = interaction_force(x, y, p_p, params.r_p)
    limit = push_limit(params)
    fx, fy = cap_speed(fx, fy, limit)
    rx, ry = cap_speed(jnp.sum(fx), jnp.sum(fy), limit)
    return fx, fy, jnp.stack([rx, ry])


def count_interactions(x, y, p_p, r_p):
    """paper eq. counting: q^i[k] = 1 if ||p_p - p_i|| <= r_p else 0 (N,) int32."""
    rx, ry = x - p_p[0], y - p_p[1]
    return (rx * rx + ry * ry <= r_p * r_p).astype(jnp.int32)


def visible_share(q, visible):
    """Each agent's share of the visible agents' accumulated interactions, q_i / sum_visible q (N,), as eqs.
    ratio and quantified_interactions use it: 0 for a hidden agent, and 0 for every agent before any
    interaction (never 0/0)."""
    qv = jnp.where(visible, q, 0).astype(jnp.float32)
    total = jnp.sum(qv)
    return qv / jnp.where(total > 0, total, 1.0)
