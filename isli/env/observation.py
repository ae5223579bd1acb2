"""The prober's observation graph: NRP nodes, IO edges, eight graph-level features, masking, noise.

Paper section "Observation Graph Features". N swarm agents are nodes 0..N-1, the prober node N.
Agents the prober does not see (hidden by `hide_mask` from `hide_step` on, or beyond
`sensing_radius`) get node_mask False, zero node rows, zero edge rows and columns, and drop out
of every normalisation and aggregate, as if they were absent.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

from isli.env.contact import visible_share
from isli.env.geometry import rotate, safe_norm, safe_unit
from isli.env.params import EnvParams
from isli.env.types import Graph


# --------------------------------------------------------------------------- visibility, noise
def visible_agents(p, p_p, k, params: EnvParams):
    """(N,) bool: agents the prober sees at step k (hide_mask after hide_step; sensing radius)."""
    seen = safe_norm(p - p_p[None, :]) <= params.sensing_radius
    if params.hide_mask is not None:
        hiding = (params.hide_step >= 0) & (k >= params.hide_step)
        seen = seen & ~(params.hide_mask.astype(bool) & hiding)
    return seen


def observed_positions(key, p, params: EnvParams):
    """Positions as the prober measures them: p + obs_noise_std * standard normal. (N, 2).

    The normal draw is skipped (lax.cond) when obs_noise_std is 0, the paper's setting.
    """
    noisy = lambda: p + params.obs_noise_std * jax.random.normal(key, p.shape, p.dtype)  # noqa: E731
    return jax.lax.cond(params.obs_noise_std > 0, noisy, lambda: p)


# --------------------------------------------------------------------------- node and edge features
def normalized_relative_positions(p_obs, p_p, theta_p, visible, params: EnvParams):
    """NRP (N+1, 2): (p_i - p_p) in the prober frame divided by nrp_scale; hidden rows and row N are 0.

    The default scale is the termination distance, so every agent of a live episode near the
    centroid has |NRP| of order 1 (the episode ends when the prober is term_dist from it).
    """
    rel = rotate(p_obs - p_p[None, :], -theta_p) / params.nrp_scale
    rel = jnp.where(visible[:, None], rel, 0.0)
    return jnp.concatenate([rel, jnp.zeros((1, 2), rel.dtype)], axis=0)


def interaction_edge_features(q, visible):
    """paper eq. quantified_interactions: IO edge features 1 + q_i / sum_visible q (N,)

    With no visible interactions every ratio is 0, so every edge feature is 1 (never 0/0).
    """
    return 1.0 + visible_share(q, visible)


def edge_matrix(q, visible):
    """edges (N+1, N+1): swarm-swarm 1, agent->prober 1 + ratio, prober->swarm 0, self 1, hidden 0."""
    n = q.shape[0]
    vis_f = visible.astype(jnp.float32)
    swarm = vis_f[:, None] * vis_f[None, :]  # e_{i->j} = 1 for visible pairs, self edges included
    to_prober = interaction_edge_features(q, visible) * vis_f
    top = jnp.concatenate([swarm, to_prober[:, None]], axis=1)
    bottom = jnp.concatenate([jnp.zeros((1, n)), jnp.ones((1, 1))], axis=1)
    return jnp.concatenate([top, bottom], axis=0)


# --------------------------------------------------------------------------- graph-level features
def _masked_mean(x, w):
    return jnp.sum(w * x) / jnp.maximum(jnp.sum(w), 1.0)


def _masked_var(x, w):
    return _masked_mean((x - _masked_mean(x, w)) ** 2, w)


def _kinematics(p, p_prev, w, dt):
    """Per-agent velocities (N, 2), speeds (N,), previous centroid (2,), centroid displacement (2,)."""
    vel = (p - p_prev) / dt
    c_prev = jnp.sum(p_prev * w[:, None], 0) / jnp.maximum(jnp.sum(w), 1.0)
    c_now = jnp.sum(p * w[:, None], 0) / jnp.maximum(jnp.sum(w), 1.0)
    return vel, safe_norm(vel), c_prev, c_now - c_prev


def mean_speed(p, p_prev, w, dt, theta_p):
    """Mean agent speed (m/s), mean_i ||p_i - p_i_prev|| / dt over visible agents (weights w)."""
    _, speed, _, _ = _kinematics(p, p_prev, w, dt)
    return _masked_mean(speed, w)


def speed_variance(p, p_prev, w, dt, theta_p):
    """Variance of agent speeds about the mean speed ((m/s)^2)."""
    _, speed, _, _ = _kinematics(p, p_prev, w, dt)
    return _masked_var(speed, w)


def swarm_direction(p, p_prev, w, dt, theta_p):
    """Heading of the centroid displacement in the prober frame, divided by pi, in [-1, 1]; 0 if still.

    A scalar angle (not the unit vector) because the contract has one slot per feature; in the
    prober frame it is invariant to world rotations, and 0 means the swarm moves along the
    prober's heading.
    """
    _, _, _, c_disp = _kinematics(p, p_prev, w, dt)
    local = rotate(c_disp, -theta_p)
    moving = safe_norm(c_disp) > 0
    ang = jnp.arctan2(jnp.where(moving, local[1], 0.0), jnp.where(moving, local[0], 1.0))
    return jnp.where(moving, ang / jnp.pi, 0.0)


def centroid_speed(p, p_prev, w, dt, theta_p):
    """Speed of the swarm centroid (m/s), ||c - c_prev|| / dt."""
    _, _, _, c_disp = _kinematics(p, p_prev, w, dt)
    return safe_norm(c_disp) / dt


def _alignments(p, p_prev, w, dt):
    """a_i = cos(angle between agent i's velocity and the swarm direction); 0 if either is zero."""
    vel, _, _, c_disp = _kinematics(p, p_prev, w, dt)
    return jnp.sum(safe_unit(vel) * safe_unit(c_disp)[None, :], axis=-1)


def directional_alignment(p, p_prev, w, dt, theta_p):
    """Mean over agents of a_i, the cosine between each agent's motion and the swarm direction."""
    return _masked_mean(_alignments(p, p_prev, w, dt), w)


def alignment_variance(p, p_prev, w, dt, theta_p):
    """Variance of a_i across agents (directional consensus: low = consensus)."""
    return _masked_var(_alignments(p, p_prev, w, dt), w)


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def angular_momentum(p, p_prev, w, dt, theta_p):
    """Mean (p_i - C_prev) x v_i (m^2/s, unit mass) about the previous centroid C_prev."""
    vel, _, c_prev, _ = _kinematics(p, p_prev, w, dt)
    return _masked_mean(_cross(p - c_prev[None, :], vel), w)


def rotational_tendency(p, p_prev, w, dt, theta_p):
    """Mean of r_hat_i x v_hat_i about C_prev: the tangential share of each agent's motion, in [-1, 1]."""
    vel, _, c_prev, _ = _kinematics(p, p_prev, w, dt)
    return _masked_mean(_cross(safe_unit(p - c_prev[None, :]), safe_unit(vel)), w)


GRAPH_FEATURES = (
    mean_speed,
    speed_variance,
    swarm_direction,
    centroid_speed,
    directional_alignment,
    alignment_variance,
    angular_momentum,
    rotational_tendency,
)


def graph_features(p_obs, p_obs_prev, visible, theta_p, params: EnvParams):
    """The eight graph-level features (8,) from visible agents' observed positions at k-1 and k."""
    w = visible.astype(jnp.float32)
    return jnp.stack([f(p_obs, p_obs_prev, w, params.dt, theta_p) for f in GRAPH_FEATURES])


# --------------------------------------------------------------------------- the snapshot
def build_graph(p_obs, p_obs_prev, p_p, theta_p, q, visible, k, params: EnvParams) -> Graph:
    """Assemble o_k = G_hat[k] from observed positions, interactions and visibility."""
    return Graph(
        nodes=normalized_relative_positions(p_obs, p_p, theta_p, visible, params),
        node_mask=jnp.concatenate([visible, jnp.ones((1,), bool)]),
        edges=edge_matrix(q, visible),
        globals=graph_features(p_obs, p_obs_prev, visible, theta_p, params),
        k=jnp.asarray(k, jnp.float32),
    )


def observe(state, params: EnvParams) -> Graph:
    """The observation o_k of `state` (pure: the noise was drawn into state.p_obs by reset/step)."""
    visible = visible_agents(state.p, state.p_p, state.k, params)
    return build_graph(state.p_obs, state.p_obs_prev, state.p_p, state.theta_p, state.q, visible, state.k, params)
