"""Permutation invariance, any-N, and masking == removing, for every encoder through the whole policy."""
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from isli.env.types import Graph
from isli.models import ENCODER_NAMES, ModelConfig, make_actor_critic
from isli.models.synthetic import graph_from_parts, random_graph_seq

SMALL = ModelConfig(d_model=16, n_layers=2, ssm_size=8, blocks=2, hidden=8, gat_heads=2, t2v_dim=4,
                    head_hidden=16, head_layers=1)
T, B = 3, 2


@functools.lru_cache(maxsize=None)
def built(name):
    """(jitted apply, params) for one encoder at the small test size; params made at N=15."""
    net = make_actor_critic({"name": name}, SMALL)
    obs = random_graph_seq(jax.random.PRNGKey(0), T, B, 15)
    resets = jnp.zeros((T, B), bool).at[0].set(True)
    params = net.init(jax.random.PRNGKey(1), net.initialize_carry(B), obs, resets)
    # Perturb every parameter so that no symmetry of the init (zero biases, unit LN scales) hides a bug.
    leaves, tree = jax.tree.flatten(params)
    keys = jax.random.split(jax.random.PRNGKey(2), len(leaves))
    leaves = [x + 0.1 * jax.random.normal(k, x.shape) for x, k in zip(leaves, keys)]
    params = jax.tree.unflatten(tree, leaves)
    return jax.jit(net.apply), params, net


def run(name, obs, resets=None):
    apply, params, net = built(name)
    b = obs.node_mask.shape[1]
    if resets is None:
        resets = jnp.zeros(obs.node_mask.shape[:2], bool).at[0].set(True)
    _, (logits, value) = apply(params, net.initialize_carry(b), obs, resets)
    return np.asarray(logits), np.asarray(value)


def permute_swarm(obs: Graph, perm: np.ndarray) -> Graph:
    """Reorder the swarm agents; the prober (last row) stays last. Edge rows and columns move together."""
    full = np.concatenate([perm, [len(perm)]])
    return Graph(nodes=obs.nodes[..., full, :], node_mask=obs.node_mask[..., full],
                 edges=obs.edges[..., full, :][..., :, full], globals=obs.globals, k=obs.k)


@pytest.mark.parametrize("name", ENCODER_NAMES)
def test_permuting_swarm_agents_keeps_logits_and_value(name):
    N = 9
    obs = random_graph_seq(jax.random.PRNGKey(3), T, B, N, p_hidden=0.3)
    perm = np.random.default_rng(0).permutation(N)
    assert not np.array_equal(perm, np.arange(N))
    l0, v0 = run(name, obs)
    l1, v1 = run(name, permute_swarm(obs, perm))
    np.testing.assert_allclose(l1, l0, atol=1e-5)
    np.testing.assert_allclose(v1, v0, atol=1e-5)


@pytest.mark.parametrize("name", ENCODER_NAMES)
def test_prober_row_is_not_a_swarm_agent(name):
    """Swapping the prober with an agent changes the output: the encoders do see which row is the prober."""
    obs = random_graph_seq(jax.random.PRNGKey(4), T, B, 6, p_hidden=0.0)
    swap = np.array([6, 1, 2, 3, 4, 5, 0])
    bad = Graph(nodes=obs.nodes[..., swap, :], node_mask=obs.node_mask[..., swap],
                edges=obs.edges[..., swap, :][..., :, swap], globals=obs.globals, k=obs.k)
    assert not np.allclose(run(name, bad)[0], run(name, obs)[0], atol=1e-5)


@pytest.mark.parametrize("name", ENCODER_NAMES)
def test_same_params_run_at_any_n(name):
    for N in (6, 15, 19):
        logits, value = run(name, random_graph_seq(jax.random.PRNGKey(N), T, B, N))
        assert logits.shape == (T, B, 2, 13) and value.shape == (T, B)
        assert np.isfinite(logits).all() and np.isfinite(value).all()


def two_views(key, N, hidden_idx):
    """The same scene as (N agents, agent `hidden_idx` masked), as (N-1 agents, that agent removed) and
    as (N agents, all visible). Hidden-agent node rows get garbage (1e6, NaN): the contract leaves them open.
    """
    seqs_masked, seqs_removed, seqs_visible = [], [], []
    for t, kt in enumerate(jax.random.split(key, T)):
        kn, kq, kg = jax.random.split(kt, 3)
        nodes = jax.random.normal(kn, (N + 1, 2)).at[N].set(0.0)
        q = jax.random.poisson(kq, 2.0, (N,)).astype(jnp.float32)
        g = jax.random.normal(kg, (8,))
        mask = jnp.ones(N + 1, bool).at[hidden_idx].set(False)
        masked = graph_from_parts(nodes, mask, q, g, float(10 + t))
        garbage = jnp.array([1e6, np.nan]) if t % 2 else jnp.array([-3e5, 7.0])
        masked = masked.replace(nodes=masked.nodes.at[hidden_idx].set(garbage))
        keep = np.array([i for i in range(N + 1) if i != hidden_idx])
        removed = graph_from_parts(nodes[keep], jnp.ones(N, bool), q[keep[:-1]], g, float(10 + t))
        seqs_masked.append(masked)
        seqs_removed.append(removed)
        seqs_visible.append(graph_from_parts(nodes, jnp.ones(N + 1, bool), q, g, float(10 + t)))
    stack = lambda gs: jax.tree.map(lambda *x: jnp.stack(x)[:, None], *gs)  # (T, 1, ...)
    return stack(seqs_masked), stack(seqs_removed), stack(seqs_visible)


@pytest.mark.parametrize("name", ENCODER_NAMES)
def test_masking_an_agent_equals_removing_it(name):
    masked, removed, visible = two_views(jax.random.PRNGKey(5), N=7, hidden_idx=2)
    lm, vm = run(name, masked)
    lr, vr = run(name, removed)
    assert np.isfinite(lm).all()
    np.testing.assert_allclose(lm, lr, atol=1e-5)
    np.testing.assert_allclose(vm, vr, atol=1e-5)
    # ... and the masked agent did matter while visible (so the test can fail):
    assert not np.allclose(run(name, visible)[0], lm, atol=1e-5)


@pytest.mark.parametrize("name", ENCODER_NAMES)
def test_no_nan_when_every_agent_is_hidden(name):
    obs = random_graph_seq(jax.random.PRNGKey(6), T, B, 5, p_hidden=1.0)
    assert not obs.node_mask[..., :-1].any()
    logits, value = run(name, obs)
    assert np.isfinite(logits).all() and np.isfinite(value).all()
