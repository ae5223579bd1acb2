"""Synthetic observation graphs that follow the isli.env.types.Graph contract, for tests and benchmarks."""
from __future__ import annotations

import jax
import jax.numpy as jnp

from isli.env.types import NUM_GLOBALS, Graph


def graph_from_parts(nodes, node_mask, q, globals_, k) -> Graph:
    """Build the edges of the contract from interaction counts q (N,) for one graph.

    Swarm-swarm 1 (self edges included), swarm->prober 1 + q_s / sum q over visible agents (uniform when
    there is no interaction: edge 1), prober->swarm 0, prober self 1, rows/cols of hidden nodes 0.
    """
    N = nodes.shape[0] - 1
    mask = node_mask.astype(bool)
    vis = mask[:N].astype(jnp.float32)
    qv = q * vis
    total = qv.sum()
    ratio = jnp.where(total > 0, qv / jnp.where(total > 0, total, 1.0), 0.0)
    edges = jnp.ones((N + 1, N + 1), jnp.float32)
    edges = edges.at[:N, N].set(1.0 + ratio)
    edges = edges.at[N, :N].set(0.0)
    both = mask[:, None] & mask[None, :]
    edges = jnp.where(both, edges, 0.0)
    return Graph(nodes=jnp.where(mask[:, None], nodes, 0.0), node_mask=mask, edges=edges,
                 globals=globals_, k=jnp.asarray(k, jnp.float32))


def random_graph(key, N: int, p_hidden: float = 0.2, zero_interaction: bool = False) -> Graph:
    """One random Graph with N swarm agents; each agent hidden with probability p_hidden."""
    k_n, k_m, k_q, k_g, k_k = jax.random.split(key, 5)
    nodes = jax.random.normal(k_n, (N + 1, 2)).at[N].set(0.0)
    mask = jnp.concatenate([jax.random.uniform(k_m, (N,)) >= p_hidden, jnp.ones((1,), bool)])
    q = jnp.zeros((N,)) if zero_interaction else jax.random.poisson(k_q, 3.0, (N,)).astype(jnp.float32)
    globals_ = jax.random.normal(k_g, (NUM_GLOBALS,))
    k = jax.random.randint(k_k, (), 1, 2000).astype(jnp.float32)
    return graph_from_parts(nodes, mask, q, globals_, k)


def random_graph_seq(key, T: int, B: int, N: int, p_hidden: float = 0.2, zero_interaction: bool = False) -> Graph:
    """A Graph with leaves (T, B, ...) of independent random graphs."""
    keys = jax.random.split(key, T * B).reshape(T, B, -1)
    return jax.vmap(jax.vmap(lambda k: random_graph(k, N, p_hidden, zero_interaction)))(keys)
