"""Permutation invariance, any N, and masking == removing, for every encoder through the whole policy.

Every graph here has T=3, B=2 and N in {6, 15, 19}, so each encoder compiles three times.
"""
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from isli.env.types import Graph
from isli.models import ENCODER_NAMES, ModelConfig, make_actor_critic
from graphs import graph_from_parts, random_graph

SMALL = ModelConfig(d_model=16, n_layers=2, ssm_size=8, blocks=2, hidden=8, gat_heads=2, t2v_dim=4,
                    head_hidden=16, head_layers=1)
T, B = 3, 2


@functools.lru_cache(maxsize=None)
def built(name):
    """(jitted apply, params, net) for one encoder at the small size, with every parameter perturbed so
    that no symmetry of the init (zero biases, unit LayerNorm scales) can hide a bug."""
    net = make_actor_critic({"name": name}, SMALL)
    obs = random_graph(0, (1, 1), 2)
    params = jax.jit(net.init)(jax.random.PRNGKey(1), net.initialize_carry(1), obs, jnp.ones((1, 1), bool))
    leaves, tree = jax.tree.flatten(params)
    rng = np.random.default_rng(2)
    params = jax.tree.unflatten(tree, [x + 0.1 * rng.normal(size=x.shape).astype(np.float32) for x in leaves])
    return jax.jit(net.apply), params, net


def run(name, obs):
    apply, params, net = built(name)
    resets = np.zeros((T, B), bool)
    resets[0] = True
    _, (logits, value) = apply(params, net.initialize_carry(B), obs, resets)
    return np.asarray(logits), np.asarray(value)


def permute_nodes(obs: Graph, order: np.ndarray) -> Graph:
    """Reorder the nodes; edge rows and columns move together."""
    return Graph(nodes=obs.nodes[..., order, :], node_mask=obs.node_mask[..., order],
                 edges=obs.edges[..., order, :][..., :, order], globals=obs.globals, k=obs.k)


@pytest.mark.parametrize("name", ENCODER_NAMES)
def test_permuting_swarm_agents_keeps_logits_and_value(name):
    N = 15
    obs = random_graph(3, (T, B), N, p_hidden=0.3)
    perm = np.random.default_rng(0).permutation(N)
    l0, v0 = run(name, obs)
    l1, v1 = run(name, permute_nodes(obs, np.concatenate([perm, [N]])))  # the prober stays last
    np.testing.assert_allclose(l1, l0, atol=1e-5)
    np.testing.assert_allclose(v1, v0, atol=1e-5)


@pytest.mark.parametrize("name", ENCODER_NAMES)
def test_prober_row_is_not_a_swarm_agent(name):
    """Swapping the prober with an agent changes the output (so the invariance test above can fail)."""
    obs = random_graph(4, (T, B), 6, p_hidden=0.0)
    swap = np.array([6, 1, 2, 3, 4, 5, 0])
    assert not np.allclose(run(name, permute_nodes(obs, swap))[0], run(name, obs)[0], atol=1e-4)


@pytest.mark.parametrize("name", ENCODER_NAMES)
def test_same_params_run_at_any_n(name):
    outs = []
    for N in (6, 15, 19):
        logits, value = run(name, random_graph(N, (T, B), N))
        assert logits.shape == (T, B, 2, 13) and value.shape == (T, B)
        assert logits.dtype == np.float32 and value.dtype == np.float32
        assert np.isfinite(logits).all() and np.isfinite(value).all()
        outs.append(logits)
    assert not np.allclose(outs[0], outs[1])


def three_views(seed, N, hidden):
    """One scene as (N agents, `hidden` masked), (those agents removed), and (all N visible).

    Hidden agents' node rows hold garbage (1e6, NaN): the contract leaves them unspecified.
    """
    rng = np.random.default_rng(seed)
    nodes = rng.normal(size=(T, B, N + 1, 2))
    nodes[..., N, :] = 0.0
    q = rng.poisson(2.0, (T, B, N))
    g = rng.normal(size=(T, B, 8))
    k = np.broadcast_to(np.arange(T, dtype=np.float32)[:, None] + 10, (T, B))
    mask = np.ones((T, B, N + 1), bool)
    mask[..., hidden] = False
    masked = graph_from_parts(nodes, mask, q, g, k)
    garbage = masked.nodes.copy()
    garbage[0, :, hidden] = 1e6
    garbage[1, :, hidden] = np.nan
    masked = masked.replace(nodes=garbage)
    keep = np.array([i for i in range(N + 1) if i not in hidden])
    removed = graph_from_parts(nodes[..., keep, :], np.ones((T, B, len(keep)), bool), q[..., keep[:-1]], g, k)
    visible = graph_from_parts(nodes, np.ones((T, B, N + 1), bool), q, g, k)
    return masked, removed, visible


@pytest.mark.parametrize("name", ENCODER_NAMES)
def test_masking_agents_equals_removing_them(name):
    masked, removed, visible = three_views(5, N=19, hidden=[0, 3, 11, 18])  # 19 agents seen as 15
    assert removed.nodes.shape[-2] == 16
    lm, vm = run(name, masked)
    lr, vr = run(name, removed)
    assert np.isfinite(lm).all()
    np.testing.assert_allclose(lm, lr, atol=1e-5)
    np.testing.assert_allclose(vm, vr, atol=1e-5)
    assert not np.allclose(run(name, visible)[0], lm, atol=1e-4)  # the hidden agents mattered when seen


@pytest.mark.parametrize("name", ENCODER_NAMES)
def test_no_nan_when_every_agent_is_hidden(name):
    obs = random_graph(6, (T, B), 6, p_hidden=1.0)
    assert not obs.node_mask[..., :-1].any() and obs.node_mask[..., -1].all()
    logits, value = run(name, obs)
    assert np.isfinite(logits).all() and np.isfinite(value).all()
