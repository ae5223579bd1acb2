"""Multi-head graph attention over the dense observation graph (paper, policy.tex: H' = GAT(H, S, R))."""
from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import linen as nn

from isli.models.masking import edge_mask

_NEG = -1e9  # finite "minus infinity": an all-masked row stays NaN-free in value and gradient


class GAT(nn.Module):
    """One GAT layer (Velickovic et al. 2018) with the IO edge feature e_sr in logits and values.

    For receiver r, head h (a_s, a_r: per-node scores from the same fused Dense as the values W h):
        z_srh     = LeakyReLU(a_s(h_s) + a_r(h_r) + w_e[h] e_sr)
        alpha_srh = softmax_s(z_srh) over the existing edges s->r  (edges[s,r] > 0, both nodes visible)
        m_rh      = sum_s alpha_srh (W_v h_s + w_ev[h] e_sr)
        H'_r      = LayerNorm(h_r + W_o ELU(concat_h m_rh)),   hidden rows set to 0.
    The edge enters the values too, so that a graph whose edges are all 1 (no interactions yet) still
    gives w_e, w_ev a gradient. Dense masked softmax, no scatters; O(M^2 * heads) pairwise work.

    h: (..., M, hidden), edges: (..., M, M), node_mask: (..., M)  ->  (..., M, hidden).
    """

    hidden: int
    heads: int

    @nn.compact
    def __call__(self, h: jnp.ndarray, edges: jnp.ndarray, node_mask: jnp.ndarray) -> jnp.ndarray:
        H, d = self.heads, self.hidden // self.heads
        M = h.shape[-2]
        e = edges.astype(jnp.float32)
        proj = nn.Dense(self.hidden + 2 * H, name="W")(h)  # fused: values | sender score | receiver score
        W_v = proj[..., : self.hidden].reshape(h.shape[:-2] + (M, H, d))
        a_s = proj[..., self.hidden : self.hidden + H]  # (..., M, H)
        a_r = proj[..., self.hidden + H :]  # (..., M, H)
        w_e = self.param("w_e", nn.initializers.normal(1.0), (H,))
        w_ev = self.param("w_ev", nn.initializers.normal(1.0), (H, d))

        adj = edge_mask(e, node_mask)[..., None]  # (..., s, r, 1)
        z = nn.leaky_relu(a_s[..., :, None, :] + a_r[..., None, :, :] + e[..., None] * w_e, 0.2)
        z = jnp.where(adj, z, _NEG)
        z = z - jax.lax.stop_gradient(jnp.max(z, axis=-3, keepdims=True))
        w = jnp.exp(z) * adj
        alpha = w / jnp.maximum(jnp.sum(w, axis=-3, keepdims=True), 1e-30)  # (..., s, r, H)

        m = jnp.einsum("...srh,...shd->...rhd", alpha, W_v)
        m = m + jnp.einsum("...srh,...sr->...rh", alpha, e)[..., None] * w_ev
        out = nn.Dense(self.hidden, name="W_o")(nn.elu(m.reshape(h.shape[:-1] + (self.hidden,))))
        out = nn.LayerNorm(name="norm")(h + out)
        return out * node_mask.astype(out.dtype)[..., None]
