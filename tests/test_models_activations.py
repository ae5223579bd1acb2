"""isli.models.activations.relu has jax.nn.relu's values and derivatives, bit for bit, and so does the
RelationNet built on it."""
import jax
import jax.numpy as jnp
import numpy as np

from isli.models.activations import relu, step_gt
from isli.models.relation_net import RelationNet
from graphs import random_graph

EDGE_VALUES = np.array([0.0, -0.0, 1e-45, -1e-45, 1e-38, -1e-38, 0.5, -0.5, 1.0, -1.0, 3.7, 1e30, -1e30,
                        np.finfo(np.float32).max, -np.finfo(np.float32).max, np.inf, -np.inf], np.float32)


def test_step_is_the_indicator_of_positive_values_by_hand():
    x = np.array([-2.0, -0.0, 0.0, 1e-37, 0.3, 1.0, 2.5, 1e38, np.inf, -np.inf], np.float32)
    np.testing.assert_array_equal(np.asarray(step_gt(x)), [0, 0, 0, 1, 1, 1, 1, 1, 1, 0])
    # XLA:CPU flushes subnormals to zero, so 1e-45 counts as 0 here, as it does in jax.nn.relu's compare
    assert np.isnan(np.asarray(step_gt(np.array([np.nan], np.float32)))).all()  # NaN is not hidden as 0 or 1


def test_relu_value_and_derivative_equal_jax_relu_bit_for_bit():
    x = np.concatenate([EDGE_VALUES, np.random.default_rng(0).normal(size=4096).astype(np.float32) * 3])
    t = np.random.default_rng(1).normal(size=x.shape).astype(np.float32)
    mine = jax.jit(lambda x, t: jax.jvp(relu, (x,), (t,)))(x, t)
    ref = jax.jit(lambda x, t: jax.jvp(jax.nn.relu, (x,), (t,)))(x, t)
    for a, b in zip(mine, ref):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    grad = jax.jit(jax.vmap(jax.grad(relu)))(x)
    np.testing.assert_array_equal(np.asarray(grad), np.asarray(jax.jit(jax.vmap(jax.grad(jax.nn.relu)))(x)))
    assert set(np.unique(np.asarray(grad))) == {0.0, 1.0}


def test_relation_net_output_and_gradients_unchanged_against_jax_relu(monkeypatch):
    """The module on the new ReLU against the same module on jax.nn.relu: equal outputs and parameter
    gradients on random graphs with hidden agents."""
    import isli.models.relation_net as rn_module

    obs = random_graph(4, (3, 5), 9, p_hidden=0.3)
    h = jax.random.normal(jax.random.PRNGKey(0), obs.nodes.shape[:-1] + (16,))
    net = RelationNet(16)
    params = net.init(jax.random.PRNGKey(1), h, obs.edges, obs.node_mask)

    def loss(p, h):
        return jnp.sum(jnp.tanh(net.apply(p, h, obs.edges, obs.node_mask)))

    mine = jax.jit(jax.value_and_grad(loss, argnums=(0, 1)))(params, h)
    monkeypatch.setattr(rn_module, "relu", jax.nn.relu)
    ref = jax.jit(jax.value_and_grad(loss, argnums=(0, 1)))(params, h)
    for a, b in zip(jax.tree.leaves(mine), jax.tree.leaves(ref)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert any(float(jnp.max(jnp.abs(g))) > 0 for g in jax.tree.leaves(mine[1]))
