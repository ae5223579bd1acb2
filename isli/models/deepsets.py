"""DeepSets (Zaheer et al. 2017) readout: g_DS = DS(H') (paper, policy.tex; sim_experiments.tex "DS")."""
from __future__ import annotations

import jax.numpy as jnp
from flax import linen as nn

from isli.models.masking import masked_mean, swarm_mask


class DeepSets(nn.Module):
    """g_DS = rho([ mean_{i visible swarm} phi(h_i) ; phi(h_prober) ; globals ]).

    phi and rho are 2-layer GELU MLPs of width `hidden`; phi is one fused Dense stack over all M rows.
    Mean, not sum: the policy must run zero-shot at other N (6..19), and a sum's scale grows with N.
    The prober's own row is kept out of the mean and concatenated instead: after the GAT it carries the
    interaction (IO) edges, and averaging it with N agents would dilute it by 1/(N+1). No visible agent
    gives a zero mean, never NaN.

    h: (..., M, F), node_mask: (..., M), globals_: (..., G)  ->  (..., hidden).
    """

    hidden: int

    @nn.compact
    def __call__(self, h: jnp.ndarray, node_mask: jnp.ndarray, globals_: jnp.ndarray) -> jnp.ndarray:
        phi = nn.gelu(nn.Dense(self.hidden, name="phi_0")(h))
        phi = nn.gelu(nn.Dense(self.hidden, name="phi_1")(phi))  # (..., M, hidden)
        pooled = masked_mean(phi, swarm_mask(node_mask), axes=(-2,))
        x = jnp.concatenate([pooled, phi[..., -1, :], globals_.astype(jnp.float32)], axis=-1)
        x = nn.gelu(nn.Dense(self.hidden, name="rho_0")(x))
        return nn.Dense(self.hidden, name="rho_1")(x)
