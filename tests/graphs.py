"""Synthetic observation graphs that follow the isli.env.types.Graph contract, for the tests and the benchmarks
(bench/ imports it as tests.graphs).

Built with numpy on the host (no compiles); leaves come back as numpy arrays, which jit accepts.
"""
from __future__ import annotations

import numpy as np

from isli.env.types import NUM_GLOBALS, Graph


def graph_from_parts(nodes, node_mask, q, globals_, k) -> Graph:
    """Edges of the contract from interaction counts, for leading dims (...).

    nodes (..., N+1, 2), node_mask (..., N+1) bool, q (..., N) counts, globals_ (..., 8), k (...).
    Swarm-swarm 1 (self edges included), swarm->prober 1 + q_s / sum of q over visible agents (edge 1
    when there is no interaction yet), prober->swarm 0, prober self 1, rows/cols of hidden nodes 0.
    """
    nodes = np.asarray(nodes, np.float32)
    mask = np.asarray(node_mask, bool)
    N = nodes.shape[-2] - 1
    qv = np.asarray(q, np.float32) * mask[..., :N]
    total = qv.sum(-1, keepdims=True)
    ratio = np.where(total > 0, qv / np.where(total > 0, total, 1.0), 0.0)
    edges = np.ones(mask.shape + (N + 1,), np.float32)
    edges[..., :N, N] = 1.0 + ratio
    edges[..., N, :N] = 0.0
    edges = np.where(mask[..., :, None] & mask[..., None, :], edges, 0.0).astype(np.float32)
    return Graph(nodes=np.where(mask[..., None], nodes, 0.0).astype(np.float32), node_mask=mask, edges=edges,
                 globals=np.asarray(globals_, np.float32), k=np.asarray(k, np.float32))


def random_graph(seed, shape: tuple[int, ...], N: int, p_hidden: float = 0.2, zero_interaction: bool = False,
                 ) -> Graph:
    """Random graphs with leaves (*shape, ...), N swarm agents, each hidden with probability p_hidden.

    zero_interaction: every IO edge is exactly 1 (no interaction yet).
    """
    rng = np.random.default_rng(seed)
    nodes = rng.normal(size=shape + (N + 1, 2))
    nodes[..., N, :] = 0.0
    mask = np.concatenate([rng.uniform(size=shape + (N,)) >= p_hidden, np.ones(shape + (1,), bool)], -1)
    q = np.zeros(shape + (N,)) if zero_interaction else rng.poisson(3.0, shape + (N,))
    globals_ = rng.normal(size=shape + (NUM_GLOBALS,))
    k = rng.integers(1, 2000, size=shape)
    return graph_from_parts(nodes, mask, q, globals_, k)
