"""S5: HiPPO-N init, conjugate symmetry, reset-aware scan == step-by-step recurrence."""
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg

from isli.models import ModelConfig, make_actor_critic
from isli.models.s5 import S5Stack, apply_ssm, discretize_zoh, init_Lambda_V, make_hippo_n
from graphs import random_graph


def hippo_n_matrix(n):
    """The real normal part S of HiPPO-LegS, written out independently of isli.models.s5."""
    A = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            if i > j:
                A[i, j] = -np.sqrt(2 * i + 1) * np.sqrt(2 * j + 1)
            elif i == j:
                A[i, j] = -(i + 1)
    p = np.sqrt(np.arange(n) + 0.5)
    return A + np.outer(p, p)


def test_hippo_n_eigendecomposition():
    n = 16
    Lambda, V = make_hippo_n(n)
    S = hippo_n_matrix(n)
    assert (Lambda.real < 0).all()
    np.testing.assert_allclose(V @ np.diag(Lambda) @ V.conj().T, S, atol=1e-8)
    np.testing.assert_allclose(V.conj().T @ V, np.eye(n), atol=1e-8)
    np.testing.assert_allclose(Lambda, np.conj(Lambda[::-1]), atol=1e-8)  # conjugate pairs i <-> n-1-i


@pytest.mark.parametrize("P,J", [(16, 1), (16, 2), (24, 3)])
def test_block_init_keeps_one_mode_of_each_pair(P, J):
    Lambda, V, V_inv = init_Lambda_V(P, J)
    assert Lambda.shape == (P // 2,) and V.shape == (P, P // 2) and V_inv.shape == (P // 2, P)
    assert (Lambda.real < 0).all()
    block = Lambda[: P // J // 2]
    assert (block.imag < 0).all()  # one of each conjugate pair, so no pair is kept twice
    np.testing.assert_allclose(Lambda, np.tile(block, J))
    np.testing.assert_allclose(V_inv @ V, np.eye(P // 2), atol=1e-8)


@pytest.mark.parametrize("P,J", [(8, 1), (8, 2)])
def test_conjugate_symmetric_ssm_equals_the_real_system(P, J):
    """2 Re(C V_half x_half) with P/2 modes reproduces the real P-state ZOH system x' = S x + B u, y = C x + D u."""
    rng = np.random.default_rng(0)
    H, T, Bsz, dt = 3, 12, 2, 0.3
    S = scipy.linalg.block_diag(*([hippo_n_matrix(P // J)] * J))
    B = rng.normal(size=(P, H))
    C = rng.normal(size=(H, P))
    D = rng.normal(size=H)
    u = rng.normal(size=(T, Bsz, H))
    A_bar = scipy.linalg.expm(S * dt)
    B_bar = np.linalg.solve(S, (A_bar - np.eye(P)) @ B)
    x = np.zeros((Bsz, P))
    y_ref = []
    for t in range(T):
        x = x @ A_bar.T + u[t] @ B_bar.T
        y_ref.append(x @ C.T + D * u[t])
    y_ref = np.stack(y_ref)

    Lambda, V, V_inv = init_Lambda_V(P, J)
    Lambda_bar, gain = discretize_zoh(jnp.asarray(Lambda, jnp.complex64), dt)
    B_tilde, C_tilde = V_inv @ B, C @ V
    _, y = jax.jit(apply_ssm)(Lambda_bar, gain, jnp.asarray(np.stack([B_tilde.real, B_tilde.imag]), jnp.float32),
                              jnp.asarray(np.stack([C_tilde.real, C_tilde.imag], 1), jnp.float32),
                              jnp.asarray(D, jnp.float32), jnp.zeros((Bsz, P // 2), jnp.complex64),
                              jnp.asarray(u, jnp.float32), jnp.zeros((T, Bsz), bool))
    assert y.dtype == jnp.float32
    np.testing.assert_allclose(np.asarray(y), y_ref, rtol=1e-4, atol=1e-4)


@functools.lru_cache(maxsize=None)
def small_stack():
    """(stack, params, x (10, 3, 6), jitted apply), shared by the tests below to compile once per T."""
    stack = S5Stack(n_layers=2, ssm_size=8, blocks=2, dt_min=0.01, dt_max=0.5)
    x = jax.random.normal(jax.random.PRNGKey(0), (10, 3, 6))
    params = jax.jit(stack.init)(jax.random.PRNGKey(1), stack.initialize_carry(3), x, jnp.zeros((10, 3), bool))
    return stack, params, x, jax.jit(stack.apply)


def test_stepping_with_the_carry_equals_one_scan():
    stack, params, x, apply = small_stack()
    rng = np.random.default_rng(1)
    resets = rng.uniform(size=(10, 3)) < 0.2
    c0 = tuple(jnp.asarray(rng.normal(size=c.shape) + 1j * rng.normal(size=c.shape), jnp.complex64)
               for c in stack.initialize_carry(3))
    c_scan, y_scan = apply(params, c0, x, resets)
    c, ys = c0, []
    for t in range(10):
        c, y = apply(params, c, x[t : t + 1], resets[t : t + 1])
        ys.append(y[0])
    np.testing.assert_allclose(np.stack(ys), y_scan, atol=1e-5)
    for a, b in zip(c, c_scan):
        np.testing.assert_allclose(a, b, atol=1e-5)


def test_reset_inside_a_sequence_equals_two_sequences():
    stack, params, x, apply = small_stack()
    rng = np.random.default_rng(2)
    c0 = tuple(jnp.asarray(rng.normal(size=c.shape) + 1j * rng.normal(size=c.shape), jnp.complex64)
               for c in stack.initialize_carry(3))
    resets = np.zeros((10, 3), bool)
    resets[5] = True
    c_joint, y_joint = apply(params, c0, x, resets)
    _, y_first = apply(params, c0, x[:5], resets[:5])
    c_second, y_second = apply(params, stack.initialize_carry(3), x[5:], resets[5:])
    np.testing.assert_allclose(y_joint[:5], y_first, atol=1e-5)
    np.testing.assert_allclose(y_joint[5:], y_second, atol=1e-5)
    for a, b in zip(c_joint, c_second):
        np.testing.assert_allclose(a, b, atol=1e-5)
    _, y_no_reset = apply(params, c0, x, np.zeros((10, 3), bool))
    assert not np.allclose(y_no_reset[5:], y_second, atol=1e-3)  # the reset did something


def test_reset_at_step_zero_ignores_the_initial_carry():
    stack, params, x, apply = small_stack()
    resets = np.zeros((10, 3), bool)
    resets[0] = True
    ones = tuple(jnp.ones_like(c) * (3 + 2j) for c in stack.initialize_carry(3))
    _, y_fresh = apply(params, stack.initialize_carry(3), x, resets)
    _, y_ones = apply(params, ones, x, resets)
    np.testing.assert_allclose(y_ones, y_fresh, atol=1e-6)
    _, y_kept = apply(params, ones, x, np.zeros((10, 3), bool))
    assert not np.allclose(y_kept, y_fresh, atol=1e-3)


def test_no_python_loop_over_time():
    """The traced program grows like log T (associative scan), not like T (an unrolled loop)."""
    stack, params, _, _ = small_stack()

    def n_eqns(T):
        x = jnp.zeros((T, 3, 6))
        jaxpr = jax.make_jaxpr(stack.apply)(params, stack.initialize_carry(3), x, jnp.zeros((T, 3), bool))
        return len(jaxpr.jaxpr.eqns)

    assert n_eqns(128) < 2.5 * n_eqns(8)


def test_actor_critic_step_by_step_equals_sequence():
    """The PPO interface: shapes and dtypes, and acting with T=1 and the carry reproduces the sequence."""
    cfg = ModelConfig(d_model=16, n_layers=2, ssm_size=8, blocks=1, hidden=8, gat_heads=2, t2v_dim=4,
                      head_hidden=16, head_layers=1)
    net = make_actor_critic({"name": "tgr"}, cfg)
    L, Bsz = 6, 2
    obs = random_graph(7, (L, Bsz), 5)
    resets = np.zeros((L, Bsz), bool)
    resets[0] = True
    resets[3, 1] = True
    params = jax.jit(net.init)(jax.random.PRNGKey(0), net.initialize_carry(Bsz), obs, resets)
    apply = jax.jit(net.apply)
    c_seq, (logits_seq, value_seq) = apply(params, net.initialize_carry(Bsz), obs, resets)
    assert logits_seq.shape == (L, Bsz, 2, 13) and logits_seq.dtype == jnp.float32
    assert value_seq.shape == (L, Bsz) and value_seq.dtype == jnp.float32
    assert jax.tree.structure(c_seq) == jax.tree.structure(net.initialize_carry(Bsz))
    assert np.abs(np.asarray(logits_seq)).max() < 1.0  # near-uniform initial policy, even with raw k ~ 2000
    carry, logits, values = net.initialize_carry(Bsz), [], []
    for t in range(L):
        obs_t = jax.tree.map(lambda a: a[t : t + 1], obs)
        carry, (l, v) = apply(params, carry, obs_t, resets[t : t + 1])
        logits.append(l[0])
        values.append(v[0])
    np.testing.assert_allclose(np.stack(logits), logits_seq, atol=1e-5)
    np.testing.assert_allclose(np.stack(values), value_seq, atol=1e-5)
    for a, b in zip(carry, c_seq):
        np.testing.assert_allclose(a, b, atol=1e-5)
    assert all(c.shape == (Bsz, 4) and c.dtype == jnp.complex64 for c in c_seq)
