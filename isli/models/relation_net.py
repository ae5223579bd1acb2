"""Relation Network (Santoro et al. 2017) readout: g_RN = RN(H', S, R) (paper, policy.tex)."""
from __future__ import annotations

import jax.numpy as jnp
from flax import linen as nn

from isli.models.activations import relu
from isli.models.masking import edge_mask, masked_mean


class RelationNet(nn.Module):
    """g_RN = f( mean_{s->r existing} g(h_s, h_r, e_sr) ).

    g(h_s, h_r, e) = W_2 ReLU(W_s h_s + W_r h_r + w_e e + b). Because the mean is linear, W_2 commutes
    with it and is merged into f's first layer: only ReLU(...) is built on the (..., M, M, hidden)
    pairwise array, and W_s h_s, W_r h_r come from one fused per-node Dense. The ReLU is
    isli.models.activations.relu (jax.nn.relu's values and derivatives, without a select on XLA:CPU).
    An edge exists where edges[s, r] > 0 and both nodes are visible (self edges and swarm->prober IO
    edges included).
    Mean over edges, for the same reason as DeepSets: N varies at test time. f is a 2-layer GELU MLP.

    h: (..., M, F), edges: (..., M, M), node_mask: (..., M)  ->  (..., hidden).
    """

    hidden: int

    @nn.compact
    def __call__(self, h: jnp.ndarray, edges: jnp.ndarray, node_mask: jnp.ndarray) -> jnp.ndarray:
        e = edges.astype(jnp.float32)
        proj = nn.Dense(2 * self.hidden, name="W_sr")(h)  # fused: sender | receiver projections
        p_s, p_r = proj[..., : self.hidden], proj[..., self.hidden :]
        w_e = self.param("w_e", nn.initializers.normal(1.0), (self.hidden,))
        pair = relu(p_s[..., :, None, :] + p_r[..., None, :, :] + e[..., None] * w_e)  # (..., s, r, hidden)
        pooled = masked_mean(pair, edge_mask(e, node_mask), axes=(-3, -2))
        x = nn.gelu(nn.Dense(self.hidden, name="f_0")(pooled))
        return nn.Dense(self.hidden, name="f_1")(x)
