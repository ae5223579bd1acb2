"""EnvParams (the fields of isli.env.fields as a JAX pytree: static sizes, traced physics) and EnvState (one
episode's state). Derived values (the spawn radius for N agents, the substep length, the NRP scale) are computed
where they are used, never stored.
"""
from __future__ import annotations

from typing import Optional

import jax.numpy as jnp
from flax import struct

from isli.env.fields import EnvFields


@struct.dataclass
class EnvParams(EnvFields):
    """Every parameter of the iSLI environment: the fields of EnvFields (isli/env/fields.py: values, units and
    defaults, set C, as the Hydra schema `isli.env.config.EnvConfig` derived from them) and the hide mask.

    hide_mask: (N,) bool or None (None: nobody is ever hidden).
    leader_mixture: static; the `paper` rule's episodes may have a `boid_arrive` leader (`boid_arrive_share` > 0, or
    that training aid's curriculum). Off, the step compiles the pure law, whose values the mixture reproduces only
    up to the last bits of a differently fused program.
    """

    hide_mask: Optional[jnp.ndarray] = None  # (N,) bool
    leader_mixture: bool = struct.field(pytree_node=False, default=False)


@struct.dataclass
class EnvState:
    """One episode's state. N agents; the leader is index `leader`.

    p: (N, 2) positions; theta: (N,) headings; p_p: (2,) prober position; theta_p: () prober
    heading; v_cmd: (2,) last commanded local-frame prober velocity; goal: (2,); leader: () int32;
    integ: (2,) the leader's integral of the goal error; q: (N,) int32 cumulative interactions;
    p_obs: (N, 2) positions as the prober observes them now (noise included);
    p_obs_prev: (N, 2) the observed positions one step earlier (for the graph-level features);
    d_leader_prev: () prober-leader distance at the previous step; k: () int32 step index;
    ep_return: () running return; ep_length: () int32 running length; boid_leader: () bool, this episode's leader is
    a `boid_arrive` one (drawn at reset with chance `boid_arrive_share`, a training aid; False in every evaluated env).
    """

    p: jnp.ndarray
    theta: jnp.ndarray
    p_p: jnp.ndarray
    theta_p: jnp.ndarray
    v_cmd: jnp.ndarray
    goal: jnp.ndarray
    leader: jnp.ndarray
    integ: jnp.ndarray
    q: jnp.ndarray
    p_obs: jnp.ndarray
    p_obs_prev: jnp.ndarray
    d_leader_prev: jnp.ndarray
    k: jnp.ndarray
    ep_return: jnp.ndarray
    ep_length: jnp.ndarray
    boid_leader: jnp.ndarray
