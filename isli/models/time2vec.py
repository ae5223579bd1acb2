"""Time2Vec (Kazemi et al. 2019) of the raw step index k (paper, policy.tex, eq. g_TGR = g_GR (+) T2V(k))."""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from flax import linen as nn


def _frequency_init(key, shape, dtype=jnp.float32):
    """Channel 0 (linear): 1e-3 per step. Sine channels: log-spaced 1 .. 1e-3 rad/step (periods 6 .. 6300 steps).

    Chosen so that a raw k in [0, ~2000] (one episode) maps to O(1) values at init; k is not normalised.
    """
    (dim,) = shape
    w = np.empty(dim, np.float32)
    w[0] = 1e-3
    w[1:] = np.logspace(0.0, -3.0, dim - 1) if dim > 1 else []
    return jnp.asarray(w, dtype)


class Time2Vec(nn.Module):
    """T2V(k)[0] = w_0 k + b_0,  T2V(k)[i] = sin(w_i k + b_i) for i = 1..dim-1.

    k: (...,) raw step index (float)  ->  (..., dim).
    """

    dim: int

    @nn.compact
    def __call__(self, k: jnp.ndarray) -> jnp.ndarray:
        w = self.param("w", _frequency_init, (self.dim,))
        b = self.param("b", nn.initializers.zeros, (self.dim,))
        z = jnp.asarray(k, jnp.float32)[..., None] * w + b
        return jnp.concatenate([z[..., :1], jnp.sin(z[..., 1:])], axis=-1)
