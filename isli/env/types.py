"""The environment's data types: static sizes, traced physics, state and the observation graph.

This file is the contract between the environment, the models and PPO. Shapes use
N for the number of swarm agents; the prober is always the last node, index N.
"""
from __future__ import annotations

import jax.numpy as jnp
from flax import struct

NUM_ACTIONS = 13  # per axis: -0.3 .. 0.3 m/s in steps of 0.05 (paper, "Action space")
NUM_GLOBALS = 8  # graph-level features (paper, prob_form.tex / env.tex "Graph-Level Features")


@struct.dataclass
class Graph:
    """The prober's snapshot o_k = G_hat[k] (paper, "Observation Graph Features").

    nodes:     (N+1, 2)   NRP of every swarm agent, in the prober's frame; row N is the prober (zeros).
                          NRP = (p_i - p_p) rotated by -theta_p, divided by the env's nrp_scale.
    node_mask: (N+1,)     True where the prober sees the node; the prober's own row is always True.
    edges:     (N+1, N+1) edges[s, r] is the feature of the edge s -> r. Swarm-swarm: 1.
                          Swarm-to-prober (r = N): 1 + q_s / sum q (eq. (quantified_interactions)).
                          Prober-to-swarm: 0 (no edge). Self edges: 1. Rows/cols of hidden nodes: 0.
    globals:   (8,)       the eight graph-level features, in this order (isli.env.observation):
                          mean speed, speed variance, swarm direction (angle in the prober frame / pi),
                          centroid speed, directional alignment mean, alignment variance, angular
                          momentum and rotational tendency about the previous centroid.
    k:         ()         the step index within the episode (float32).
    """

    nodes: jnp.ndarray
    node_mask: jnp.ndarray
    edges: jnp.ndarray
    globals: jnp.ndarray
    k: jnp.ndarray
