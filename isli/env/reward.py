"""The prober's reward: MLI (ratio/softmax mixture with the distance mask), LD and AS terms.

Paper section "Reward function". Agents the prober does not see drop out of the
normalisation: the distribution Q is over the visible agents and N becomes the visible count.
"""
from __future__ import annotations

import jax.numpy as jnp

from isli.env.contact import visible_share
from isli.env.geometry import safe_norm
from isli.env.params import EnvParams


def interaction_ratio(q, visible):
    """paper eq. ratio: R_i = q_i / sum_j q_j over visible agents (N,)

    With no interactions R is uniform, 1/N_visible; hidden agents get 0.
    """
    vis_f = visible.astype(jnp.float32)
    uniform = vis_f / jnp.maximum(jnp.sum(vis_f), 1.0)
    return jnp.where(jnp.any(jnp.where(visible, q, 0) > 0), visible_share(q, visible), uniform)


def interaction_softmax(q, visible):
    """paper eq. softmax: S_i = exp(q_i) / sum_j exp(q_j) over visible agents (N,)

    Computed as exp(q_i - max q) so counts in the thousands do not overflow; hidden agents get 0.
    """
    qf = q.astype(jnp.float32)
    q_max = jnp.max(jnp.where(visible, qf, -jnp.inf))
    q_max = jnp.where(jnp.isfinite(q_max), q_max, 0.0)
    ex = jnp.where(visible, jnp.exp(jnp.where(visible, qf - q_max, 0.0)), 0.0)
    return ex / jnp.maximum(jnp.sum(ex), 1e-30)


def interaction_mixture(q, visible):
    """paper eq. mixture: Q_i = (R_i + S_i) / 2 (N,)"""
    return 0.5 * (interaction_ratio(q, visible) + interaction_softmax(q, visible))


def distance_mask(d_leader, d_leader_prev, params: EnvParams):
    """1_d[k]: 1 if the prober-leader distance did not grow since k-1, else mask_factor (1/4)."""
    return jnp.where(d_leader <= d_leader_prev, 1.0, params.mask_factor)


def mli_reward(q, visible, leader, d_leader, d_leader_prev, params: EnvParams):
    """paper eq. mli_rew: r_MLI = 1_d (N_vis Q_L - 1), in [-1, N_vis - 1] before the mask.

    A hidden leader has Q_L = 0, so r_MLI = -1_d. With `mli_mask` "gains" (beyond the paper) the mask scales only
    a positive N_vis Q_L - 1: under the paper's mask, moving away from the leader quarters a penalty.
    """
    q_leader = interaction_mixture(q, visible)[leader]
    n_visible = jnp.sum(visible.astype(jnp.float32))
    mask = distance_mask(d_leader, d_leader_prev, params)
    if params.mli_mask == "gains":
        mask = jnp.where(n_visible * q_leader - 1.0 > 0.0, mask, 1.0)
    return mask * (n_visible * q_leader - 1.0)


def leader_distance_penalty(p_p, p_leader):
    """paper eq. ld_rew: r_LD = ||p_p - p_L||"""
    return safe_norm(p_p - p_leader)


def action_smoothing_penalty(v_cmd_prev, v_cmd):
    """paper eq. as_rew: r_AS = ||v_p[k-1] - v_p[k]|| on the commanded local-frame velocities"""
    return safe_norm(v_cmd_prev - v_cmd)


def total_reward(r_mli, r_ld, r_as, params: EnvParams):
    """paper eq. reward_total: r_total = 2 r_MLI - 0.05 r_LD - 0.05 r_AS (weights from params)"""
    return params.w_mli * r_mli - params.w_ld * r_ld - params.w_as * r_as
