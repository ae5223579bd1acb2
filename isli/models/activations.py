"""ReLU whose derivative needs no compare-and-select (the RelationNet's pairwise activation).

XLA:CPU (jax 0.10.2) vectorises max, min and ceil inside a fused reduction but not a compare that feeds a
select: the sum of where(x > 0, 1, 0) over 8.4M floats took 14.0 ms against 2.0 ms for the sum of max(x, 0),
and 2.2 ms for min(ceil(max(x, 0)), 1), on the 2-core Intel Xeon. jax.nn.relu differentiates through such a
select, and in the RelationNet it runs over the (..., M, M, hidden) pairwise array of every backward pass
(bench/RESULTS.md, "Exact rewrites of the learner").
"""
from __future__ import annotations

import jax
import jax.numpy as jnp


def step_gt(x: jnp.ndarray) -> jnp.ndarray:
    """1.0 where x > 0, else 0.0 (NaN stays NaN): the ceiling of a positive float is at least 1."""
    return jnp.minimum(jnp.ceil(jnp.maximum(x, 0.0)), 1.0)


@jax.custom_jvp
def relu(x: jnp.ndarray) -> jnp.ndarray:
    """max(x, 0) with derivative step_gt(x): the value and derivative of jax.nn.relu, bit for bit, on every
    non-NaN input (tests/test_models_activations.py)."""
    return jnp.maximum(x, 0.0)


@relu.defjvp
def _relu_jvp(primals, tangents):
    (x,), (t,) = primals, tangents
    return relu(x), t * step_gt(x)
