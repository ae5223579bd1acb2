"""Gradients of a value + logits loss are finite, and non-zero for every parameter of every encoder."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from isli.models import ENCODER_NAMES, ModelConfig, make_actor_critic
from graphs import random_graph

SMALL = ModelConfig(d_model=16, n_layers=2, ssm_size=8, blocks=2, hidden=8, gat_heads=2, t2v_dim=4,
                    head_hidden=16, head_layers=1)
T, B, N = 4, 2, 6


@pytest.mark.parametrize("name", ENCODER_NAMES)
def test_gradients_finite_and_nonzero_for_every_parameter(name):
    net = make_actor_critic({"name": name}, SMALL)
    resets = np.zeros((T, B), bool)
    resets[0] = True
    resets[2, 0] = True
    params = jax.jit(net.init)(jax.random.PRNGKey(0), net.initialize_carry(B), random_graph(0, (T, B), N), resets)
    rng = np.random.default_rng(1)
    w_logits = rng.normal(size=(T, B, 2, 13)).astype(np.float32)
    w_value = rng.normal(size=(T, B)).astype(np.float32)

    def loss(p, obs):
        _, (logits, value) = net.apply(p, net.initialize_carry(B), obs, resets)
        return jnp.sum(w_logits * jax.nn.log_softmax(logits)) + jnp.sum(w_value * value)

    grad = jax.jit(jax.grad(loss))
    cases = {
        "random": random_graph(2, (T, B), N, p_hidden=0.3),
        "zero_interaction": random_graph(3, (T, B), N, p_hidden=0.0, zero_interaction=True),
    }
    e = cases["zero_interaction"].edges
    assert np.all(e[..., :N, N] == 1.0)  # every IO edge exactly 1
    for case, obs in cases.items():
        flat = jax.tree_util.tree_flatten_with_path(grad(params, obs))[0]
        for path, g in flat:
            where = f"{case}: {jax.tree_util.keystr(path)}"
            assert np.isfinite(g).all(), where
            assert np.abs(g).max() > 0, where
    # All agents hidden: only the prober is left. Still no NaN anywhere.
    g = grad(params, random_graph(4, (T, B), N, p_hidden=1.0))
    assert all(np.isfinite(x).all() for x in jax.tree.leaves(g))

