"""S5 (Smith et al. 2022) with the reset-aware parallel scan of Lu et al. 2023, time-major.

Per layer, for a diagonal state x_t in C^{P/2} (conjugate symmetry keeps P/2 of P modes):
    x_t = Lambda_bar * x_{t-1} * (1 - reset_t) + B_bar u_t,     y_t = 2 Re(C_tilde x_t) + D * u_t
    Lambda_bar = exp(Lambda Delta),  B_bar = (Lambda_bar - 1) / Lambda * B_tilde     (ZOH)
Lambda is initialised from HiPPO-N (the normal part of HiPPO-LegS), diagonalised by V, optionally as J
identical blocks; B_tilde = V^-1 B and C_tilde = C V are complex parameters (stored as stacked real and
imaginary parts), Delta = exp(log_step) per mode. reset_t zeroes the state before step t; the carry enters
as the state before step 0. Time is handled by one jax.lax.associative_scan, never a Python loop.
Shapes: u (T, B, H), resets (T, B) bool, carry (B, P/2) complex64 per layer.
"""
from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import scipy.linalg
from flax import linen as nn


def make_hippo_n(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Diagonalised HiPPO-N: Lambda (n,) complex, V (n, n) unitary, with V diag(Lambda) V^H = S.

    S = A_LegS + p p^T is the normal part of HiPPO-LegS: S = -I/2 + a skew-symmetric matrix, so every
    eigenvalue has real part -1/2; eigh sorts the imaginary parts ascending, so column i and column
    n-1-i are a conjugate pair and the first n/2 columns hold one of each pair.
    """
    q = np.sqrt(1.0 + 2.0 * np.arange(n))
    A = -(np.tril(q[:, None] * q[None, :]) - np.diag(np.arange(n)))
    p = np.sqrt(np.arange(n) + 0.5)
    S = A + p[:, None] * p[None, :]
    Lambda_re = np.mean(np.diagonal(S)) * np.ones(n)
    Lambda_im, V = np.linalg.eigh(S * -1j)
    return Lambda_re + 1j * Lambda_im, V


@functools.lru_cache(maxsize=None)
def init_Lambda_V(ssm_size: int, blocks: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Block-diagonal conjugate-symmetric init: Lambda (P/2,), V (P, P/2), V_inv (P/2, P), all complex."""
    size = ssm_size // blocks
    Lambda, V = make_hippo_n(size)
    Lambda, V = Lambda[: size // 2], V[:, : size // 2]
    Lambda = np.tile(Lambda, blocks)
    V_full = scipy.linalg.block_diag(*([V] * blocks))
    V_inv = scipy.linalg.block_diag(*([V.conj().T] * blocks))
    return Lambda, V_full, V_inv


def discretize_zoh(Lambda: jnp.ndarray, Delta: jnp.ndarray):
    """ZOH of the diagonal system: Lambda_bar = exp(Lambda Delta) and the input gain (Lambda_bar - 1) / Lambda,
    both (P/2,) complex; B_bar = gain[:, None] * B_tilde, so B_bar u = gain * (B_tilde u)."""
    Lambda_bar = jnp.exp(Lambda * Delta)
    return Lambda_bar, (Lambda_bar - 1.0) / Lambda


def reset_binary_operator(e_i, e_j):
    """Compose two affine steps x -> A x + b (i before j); a reset in j drops everything before it.

    Elements are (A, b, reset). Lu et al. 2023, with the (1 - c) products written as selects.
    """
    A_i, b_i, r_i = e_i
    A_j, b_j, r_j = e_j
    A = jnp.where(r_j, A_j, A_j * A_i)
    b = jnp.where(r_j, b_j, A_j * b_i + b_j)
    return A, b, r_i | r_j


def apply_ssm(Lambda_bar, gain, B_tilde, C_tilde, D, x0, u, resets):
    """Run the diagonal SSM over time with one associative scan (real matmuls, complex state).

    Lambda_bar, gain (P/2,) complex; B_tilde (2, P/2, H) real = (Re, Im) of the complex B_tilde;
    C_tilde (H, 2, P/2) real = (Re, Im) of the complex C_tilde; D (H,); x0 (B, P/2) complex;
    u (T, B, H); resets (T, B) bool  ->  (x_T (B, P/2) complex, y (T, B, H) real).
    The layouts make each projection one dot over a free reshape.
    """
    P2, H = B_tilde.shape[1], B_tilde.shape[2]
    z = u @ B_tilde.reshape(2 * P2, H).T  # (T, B, 2 P/2): (Re, Im) of B_tilde u
    Bu = gain * jax.lax.complex(z[..., :P2], z[..., P2:])  # B_bar u, (T, B, P/2) complex64
    r = resets[..., None]
    # Fold the carry into the first step: x_0 = Lambda_bar x0 (unless reset) + B_bar u_0.
    Bu = Bu.at[0].add(jnp.where(r[0], 0.0, Lambda_bar * x0))
    A = jnp.broadcast_to(Lambda_bar, Bu.shape)
    _, xs, _ = jax.lax.associative_scan(reset_binary_operator, (A, Bu, r), axis=0)
    # 2 Re(C x) = 2 (C_re x_re - C_im x_im)
    y = 2.0 * (jnp.concatenate([xs.real, -xs.imag], -1) @ C_tilde.reshape(H, 2 * P2).T) + D * u
    return xs[-1], y


class S5SSM(nn.Module):
    """One S5 SSM with parameters Lambda_re, Lambda_im (P/2,), B_tilde (2, P/2, H), C_tilde (H, 2, P/2),
    D (H,), log_step (P/2,); B_tilde and C_tilde hold the real and imaginary parts of complex matrices.

    carry (B, P/2) complex, u (T, B, H), resets (T, B) bool -> (carry (B, P/2), y (T, B, H)).
    """

    ssm_size: int
    blocks: int
    dt_min: float
    dt_max: float

    @nn.compact
    def __call__(self, carry, u, resets):
        H = u.shape[-1]
        P2 = self.ssm_size // 2

        def init_B(key, shape):  # B_tilde = V^-1 B with a real lecun-normal B (P, H)
            V_inv = jnp.asarray(init_Lambda_V(self.ssm_size, self.blocks)[2], jnp.complex64)
            B_tilde = V_inv @ nn.initializers.lecun_normal()(key, (self.ssm_size, H)).astype(jnp.complex64)
            return jnp.stack([B_tilde.real, B_tilde.imag], 0)

        def init_C(key, shape):  # C_tilde = C V with a complex truncated-normal C (H, P), std 1/sqrt(P)
            V = jnp.asarray(init_Lambda_V(self.ssm_size, self.blocks)[1], jnp.complex64)
            k_re, k_im = jax.random.split(key)
            C = jax.lax.complex(jax.random.truncated_normal(k_re, -2.0, 2.0, (H, self.ssm_size)),
                                jax.random.truncated_normal(k_im, -2.0, 2.0, (H, self.ssm_size)))
            C_tilde = (C / np.sqrt(self.ssm_size)) @ V
            return jnp.stack([C_tilde.real, C_tilde.imag], 1)

        def init_log_step(key, shape):  # log Delta ~ U[log dt_min, log dt_max]
            return jax.random.uniform(key, shape, jnp.float32, np.log(self.dt_min), np.log(self.dt_max))

        def init_Lambda(part):  # HiPPO-N eigenvalues
            return lambda key, shape: jnp.asarray(
                getattr(init_Lambda_V(self.ssm_size, self.blocks)[0], part), jnp.float32)

        Lambda_re = self.param("Lambda_re", init_Lambda("real"), (P2,))
        Lambda_im = self.param("Lambda_im", init_Lambda("imag"), (P2,))
        B_tilde = self.param("B_tilde", init_B, (2, P2, H))
        C_tilde = self.param("C_tilde", init_C, (H, 2, P2))
        D = self.param("D", nn.initializers.normal(1.0), (H,))
        log_step = self.param("log_step", init_log_step, (P2,))

        Lambda = jax.lax.complex(jnp.minimum(Lambda_re, -1e-4), Lambda_im)  # Re(Lambda) < 0: stable
        Lambda_bar, gain = discretize_zoh(Lambda, jnp.exp(log_step))
        return apply_ssm(Lambda_bar, gain, B_tilde, C_tilde, D, carry, u.astype(jnp.float32),
                         resets.astype(bool))


class S5Layer(nn.Module):
    """y = x + LN_post(GELU(S5(LN_pre(x)))): pre- and post-LayerNorm around the S5 branch, residual
    around both (policy.tex: "pre-normalization and post-normalization using LayerNorm ... residual
    connections"). The residual path stays an identity; the post-LN bounds what each layer adds.

    carry (B, P/2) complex, x (T, B, H), resets (T, B) -> (carry, (T, B, H)).
    """

    ssm_size: int
    blocks: int
    dt_min: float
    dt_max: float

    @nn.compact
    def __call__(self, carry, x, resets):
        z = nn.LayerNorm(name="pre_norm")(x)
        carry, z = S5SSM(self.ssm_size, self.blocks, self.dt_min, self.dt_max, name="ssm")(carry, z, resets)
        z = nn.LayerNorm(name="post_norm")(nn.gelu(z))
        return carry, x + z


class S5Stack(nn.Module):
    """n_layers S5Layers of width d_model, then a final LayerNorm for the heads.

    carry: tuple of n_layers (B, P/2) complex64; x (T, B, d_model); resets (T, B) bool
    -> (new carry, y (T, B, d_model)).
    """

    n_layers: int
    ssm_size: int
    blocks: int
    dt_min: float
    dt_max: float

    @nn.nowrap
    def initialize_carry(self, batch_size: int):
        """Zero states, one (batch_size, P/2) complex64 array per layer."""
        return tuple(jnp.zeros((batch_size, self.ssm_size // 2), jnp.complex64) for _ in range(self.n_layers))

    @nn.compact
    def __call__(self, carry, x, resets):
        new_carry = []
        for i in range(self.n_layers):  # over layers, not time
            c, x = S5Layer(self.ssm_size, self.blocks, self.dt_min, self.dt_max, name=f"layer_{i}")(
                carry[i], x, resets
            )
            new_carry.append(c)
        return tuple(new_carry), nn.LayerNorm(name="out_norm")(x)
