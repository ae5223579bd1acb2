"""Masks of the dense observation graph, shared by GAT, DeepSets and RelationNet.

Shapes: M = N+1 nodes, the prober is the last row. Leading batch dims (...) are free.
"""
from __future__ import annotations

import jax.numpy as jnp


def edge_mask(edges: jnp.ndarray, node_mask: jnp.ndarray) -> jnp.ndarray:
    """An edge s->r exists where edges[s, r] > 0 and both nodes are visible. (..., M, M) -> (..., M, M) bool."""
    m = node_mask.astype(bool)
    return (edges > 0) & m[..., :, None] & m[..., None, :]


def swarm_mask(node_mask: jnp.ndarray) -> jnp.ndarray:
    """Visible swarm agents: node_mask without the prober's (last) row. (..., M) -> (..., M) bool."""
    is_prober = jnp.arange(node_mask.shape[-1]) == node_mask.shape[-1] - 1
    return node_mask.astype(bool) & ~is_prober


def masked_mean(x: jnp.ndarray, mask: jnp.ndarray, axes: tuple[int, ...]) -> jnp.ndarray:
    """Mean of x over `axes` where mask is True; 0 where nothing is visible (never NaN).

    x: (..., *S, F), mask: (..., *S) with S the reduced axes (given as negative indices of x).
    """
    m = mask.astype(x.dtype)[..., None]
    total = jnp.sum(x * m, axis=axes)
    count = jnp.sum(m, axis=axes)
    return total / jnp.maximum(count, 1.0)


def node_inputs(nodes: jnp.ndarray, node_mask: jnp.ndarray) -> jnp.ndarray:
    """Raw node features [NRP, is_prober], hidden rows zeroed. (..., M, 2) -> (..., M, 3).

    The prober is distinguishable by position (the contract puts it last); the flag makes that explicit,
    and zeroing hidden rows keeps whatever the env left there (even NaN) out of every sum.
    """
    m = node_mask.astype(bool)[..., None]
    x = jnp.where(m, nodes.astype(jnp.float32), 0.0)
    M = nodes.shape[-2]
    flag = (jnp.arange(M) == M - 1).astype(jnp.float32)
    flag = jnp.broadcast_to(flag[:, None], x.shape[:-1] + (1,))
    return jnp.concatenate([x, flag], axis=-1)
