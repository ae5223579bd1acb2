"""Guarded vector helpers and the pair layout shared by the swarm's energy and dynamics.

Shapes: N agents. Positions enter the hot path as separate x, y components (N,): XLA on CPU
vectorises these far better than (N, 2) rows. Pair terms live in "pair slots" (see
`DENSE_PAIRS_ABOVE`): a flat (N(N-1)/2,) axis for small N, dense (N, N) arrays for large N.
"""
from __future__ import annotations

import functools

import jax.numpy as jnp
import numpy as np

_TINY = 1e-12


# --------------------------------------------------------------------------- guarded helpers
def safe_hypot(a, b):
    """sqrt(a^2 + b^2), 0 with a zero gradient where both are 0 (coincident points)."""
    sq = a * a + b * b
    pos = sq > _TINY
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, sq, 1.0)), 0.0)


def safe_norm(v):
    """Euclidean norm of 2-vectors v (..., 2); 0 at v = 0."""
    return safe_hypot(v[..., 0], v[..., 1])


def safe_div(a, b):
    """a / b where b != 0, else 0."""
    nz = b != 0
    return jnp.where(nz, a / jnp.where(nz, b, 1.0), 0.0)


def safe_unit(v):
    """v / ||v|| for 2-vectors (..., 2); 0 where v = 0."""
    n = safe_norm(v)
    return v * safe_div(1.0, n)[..., None]


def clip_norm(v, max_norm):
    """v (..., 2) scaled down so that ||v|| <= max_norm (max_norm >= 0)."""
    n = safe_norm(v)
    return v * jnp.where(n > max_norm, safe_div(max_norm, n), 1.0)[..., None]


def wrap_angle(theta):
    """Angles wrapped into [-pi, pi)."""
    return (theta + jnp.pi) % (2.0 * jnp.pi) - jnp.pi


def rotate(v, angle):
    """Rotate 2-vectors v (..., 2) counter-clockwise by angle (radians)."""
    c, s = jnp.cos(angle), jnp.sin(angle)
    return jnp.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]], axis=-1)


DENSE_PAIRS_ABOVE = 48
"""Pair layout: up to this N, the P = N(N-1)/2 unordered pairs as a flat axis built by constant
incidence products (N^3 flops, but XLA on CPU vectorises the long pair axis well: 4x faster than
dense at N = 15, even at N = 50); above it, dense (N, N) broadcasts with every pair listed twice
at weight 1/2 (N^2 flops, for large swarms)."""


def _dense(n: int) -> bool:
    return n > DENSE_PAIRS_ABOVE


@functools.lru_cache(maxsize=None)
def pair_matrices(n: int):
    """Constant incidence matrices (E_i, E_j), each (N, P), of the unordered pairs i < j.

    v @ E_i gathers v_i for every pair, so x @ (E_i - E_j) is every x_i - x_j at once.
    """
    i, j = np.triu_indices(n, k=1)
    e_i = np.zeros((n, len(i)), np.float32)
    e_j = np.zeros((n, len(i)), np.float32)
    e_i[i, np.arange(len(i))] = 1.0
    e_j[j, np.arange(len(i))] = 1.0
    return e_i, e_j


def pair_weights(n: int) -> np.ndarray:
    """Weight of every pair slot, so that sum(w * pair_energy) counts each unordered pair once.

    Flat layout: ones (P,). Dense layout: (N, N), 1/2 off the diagonal (each pair is listed as
    (i, j) and (j, i)) and 0 on it (no self pairs).
    """
    return _pair_weights(n, _dense(n))


@functools.lru_cache(maxsize=None)
def _pair_weights(n: int, dense: bool) -> np.ndarray:
    if dense:
        return 0.5 * (1.0 - np.eye(n, dtype=np.float32))
    return np.ones(n * (n - 1) // 2, np.float32)


def pair_gather(v):
    """(v_i, v_j) for every pair slot of agent values v (N,)."""
    n = v.shape[-1]
    if _dense(n):
        return jnp.broadcast_to(v[:, None], (n, n)), jnp.broadcast_to(v[None, :], (n, n))
    e_i, e_j = pair_matrices(n)
    return v @ e_i, v @ e_j


def pair_difference(v):
    """v_i - v_j for every pair slot (one product in the flat layout)."""
    n = v.shape[-1]
    if _dense(n):
        return v[:, None] - v[None, :]
    e_i, e_j = pair_matrices(n)
    return v @ (e_i - e_j)


def to_agents(v, first: float, second: float, n: int):
    """Per-agent sums (N,) of pair values v: slot (i, j) adds first * v to agent i and second * v to j."""
    if _dense(n):
        return first * jnp.sum(v, axis=1) + second * jnp.sum(v, axis=0)
    e_i, e_j = pair_matrices(n)
    return v @ (first * e_i + second * e_j).T


def pairwise(x, y):
    """dx = x_i - x_j, dy and the zero-guarded distance for every pair slot (see `pair_weights`)."""
    dx, dy = pair_difference(x), pair_difference(y)
    return dx, dy, safe_hypot(dx, dy)


def _well(dist, radius, alpha):
    """(1 - d/radius)^alpha / alpha inside the radius, 0 outside; the power is exp(alpha log .)."""
    z = 1.0 - dist / radius
    inside = z > 0
    return jnp.where(inside, jnp.exp(alpha * jnp.log(jnp.where(inside, z, 1.0))), 0.0) / alpha


def leader_position(x, y, is_leader):
    """p_L (2,) picked by the boolean mask is_leader (N,)."""
    return jnp.stack([jnp.sum(jnp.where(is_leader, x, 0.0)), jnp.sum(jnp.where(is_leader, y, 0.0))])
