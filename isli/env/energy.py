"""The swarm's flocking energy E (paper eqs. align_energy, avoid_energy, com_disp, cohesion_energy)
and its gradients, by `jax.grad` (the reference) and derived by hand (the fast path, tested equal).

Stop-gradients make cohesion and alignment turn the agents without pushing them, so only
separation has a positional gradient.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

from isli.env.geometry import (_well, leader_position, pair_gather, pair_weights, pairwise, safe_div, safe_hypot,
                               to_agents)
from isli.env.fields import BOID_RULES
from isli.env.params import EnvParams

def align_pair_energy(dist, n_dot, params: EnvParams):
    """paper eq. align_energy: Alignment energy of a pair at distance dist with n_i . n_j = n_dot (broadcasts).

    paper eq. (align_energy): w_al/alpha (1 - d/d_al)^alpha (1 - n_i.n_j)^2 if d < d_al, else 0.
    """
    return params.w_al * _well(dist, params.d_al, params.alpha) * (1.0 - n_dot) ** 2


def separate_pair_energy(dist, params: EnvParams):
    """paper eq. avoid_energy: Separation energy of a pair at distance dist (broadcasts).

    paper eq. (avoid_energy): w_sep/alpha (1 - d/d_sep)^alpha if d < d_sep, else 0.
    """
    return params.w_sep * _well(dist, params.d_sep, params.alpha)


def cohesion_displacement(x, y, dx, dy, dist, is_leader, params: EnvParams):
    """paper eq. com_disp: Each agent's cohesion target Delta p_i as (tx, ty), each (N,), pointing TOWARD the group.

    paper eq. (com_disp) with the sign of docs/design.md ("Cohesion's sign"):
    Delta p_i = (w_F sum_{j in N_i} (p_j - p_i) + w_L (p_L - p_i)) / (w_F |N_i| + w_L),
    N_i = the followers j != i with d_ij < d_coh; the leader enters only through its w_L term.
    x, y: (N,); dx, dy, dist: over the pair slots (see `pairwise`); is_leader: (N,) bool.
    """
    n = x.shape[-1]
    close = pair_weights(n) * (dist < params.d_coh)
    # sum over every close j of (p_j - p_i): slot (i, j) adds -dx_ij to agent i and +dx_ij to j
    sum_x = to_agents(close * dx, -1.0, 1.0, n)
    sum_y = to_agents(close * dy, -1.0, 1.0, n)
    count = to_agents(close, 1.0, 1.0, n)
    # take the leader out of N_i (O(N)); it enters through the w_L term instead
    p_leader = leader_position(x, y, is_leader)
    lx, ly = p_leader[0] - x, p_leader[1] - y  # p_L - p_i
    close_l = ((lx * lx + ly * ly < params.d_coh ** 2) & ~is_leader).astype(x.dtype)
    sum_x, sum_y, count = sum_x - close_l * lx, sum_y - close_l * ly, count - close_l
    inv = safe_div(1.0, params.w_F * count + params.w_L)
    return (params.w_F * sum_x + params.w_L * lx) * inv, (params.w_F * sum_y + params.w_L * ly) * inv


def cohere_agent_energy(u_dot_n, params: EnvParams):
    """paper eq. cohesion_energy: Per-agent cohesion energy for u_dot_n = (Delta p_i / |Delta p_i|) . n_i (broadcasts).

    paper eq. (cohesion_energy): 0.5 w_coh (1 - u . n_i)^2.
    """
    return 0.5 * params.w_coh * (1.0 - u_dot_n) ** 2


def goal_heading_energy(u_dot_n, scale, params: EnvParams):
    """The boid leader's goal-steering energy (docs/design.md "The leader").

    scale * 0.5 w_goal (1 - u . n_L)^2, u the direction of v_L, scale = min(|v_L|/v_max, 1).
    """
    return scale * 0.5 * params.w_goal * (1.0 - u_dot_n) ** 2


def total_energy(x, y, theta, is_leader, u_goal, goal_scale, params: EnvParams):
    """E = E_align + E_separate + E_cohere (+ the boid leader's goal energy); a scalar.

    x, y, theta: (N,). Pair energies count each unordered pair once. Stop-gradients on
    Delta p_ij in alignment and on Delta p_i in cohesion (paper, "Cohesion", "Alignment"), so
    only separation has a positional gradient. u_goal: (2,) unit direction of v_L; goal_scale: ().
    """
    w = pair_weights(x.shape[-1])
    dx, dy, dist = pairwise(x, y)
    c, s = jnp.cos(theta), jnp.sin(theta)
    (c_i, c_j), (s_i, s_j) = pair_gather(c), pair_gather(s)
    n_dot = c_i * c_j + s_i * s_j  # n_i . n_j
    e_align = jnp.sum(w * align_pair_energy(jax.lax.stop_gradient(dist), n_dot, params))
    e_sep = jnp.sum(w * separate_pair_energy(dist, params))
    tx, ty = jax.lax.stop_gradient(cohesion_displacement(x, y, dx, dy, dist, is_leader, params))
    inv = safe_div(1.0, safe_hypot(tx, ty))
    e_coh_i = cohere_agent_energy((tx * c + ty * s) * inv, params)
    e_coh = jnp.sum(jnp.where(is_leader, 0.0, e_coh_i))  # the leader has no cohesion term
    if params.leader_rule in BOID_RULES or params.leader_mixture:  # zero for a paper-law leader (goal_scale 0)
        u_dot_n = jnp.where(is_leader, u_goal[0] * c + u_goal[1] * s, 1.0)
        e_goal = jnp.sum(goal_heading_energy(u_dot_n, goal_scale, params))
    else:  # paper law: the leader's velocity is the control law; no energy steers it
        e_goal = 0.0
    return e_align + e_sep + e_coh + e_goal


energy_gradients = jax.grad(total_energy, argnums=(0, 1, 2))
"""(dE/dx, dE/dy, dE/dtheta), each (N,), from one reverse pass over the summed energy."""


def _well_slope(dist, radius, alpha):
    """d/dd of `_well`: -(1 - d/radius)^(alpha - 1) / radius inside the radius, 0 outside."""
    z = 1.0 - dist / radius
    inside = z > 0
    return jnp.where(inside, -jnp.exp((alpha - 1.0) * jnp.log(jnp.where(inside, z, 1.0))), 0.0) / radius


def heading_torque(u_x, u_y, c, s, weight):
    """d/dtheta of 0.5 weight (1 - u . n)^2 with n = (c, s) and u held fixed: weight (1 - u.n)(u_x s - u_y c)."""
    return weight * (1.0 - (u_x * c + u_y * s)) * (u_x * s - u_y * c)


def energy_gradients_by_hand(x, y, theta, is_leader, u_goal, goal_scale, params: EnvParams):
    """(dE/dx, dE/dy, dE/dtheta), each (N,), derived by hand from `total_energy` (one forward pass).

    Separation, pair (i, j) at distance d: dE/dx_i = w_sep dwell/dd (x_i - x_j)/d, and minus that on j.
    Alignment: dE/dtheta_i = w_al well(d) 2 (1 - n_i.n_j) sin(theta_i - theta_j), minus that on j.
    Cohesion (followers) and the boid leader's goal energy: `heading_torque`. Cohesion and alignment
    have no positional gradient (their stop-gradients). Tested equal to `energy_gradients`.
    """
    n = x.shape[-1]
    w = pair_weights(n)
    dx, dy, dist = pairwise(x, y)
    c, s = jnp.cos(theta), jnp.sin(theta)
    (c_i, c_j), (s_i, s_j) = pair_gather(c), pair_gather(s)
    n_dot = c_i * c_j + s_i * s_j
    sin_ij = s_i * c_j - c_i * s_j  # sin(theta_i - theta_j)
    radial = w * params.w_sep * _well_slope(dist, params.d_sep, params.alpha) * safe_div(1.0, dist)
    gx = to_agents(radial * dx, 1.0, -1.0, n)
    gy = to_agents(radial * dy, 1.0, -1.0, n)
    turn = w * params.w_al * _well(dist, params.d_al, params.alpha) * 2.0 * (1.0 - n_dot) * sin_ij
    gtheta = to_agents(turn, 1.0, -1.0, n)
    tx, ty = cohesion_displacement(x, y, dx, dy, dist, is_leader, params)
    inv = safe_div(1.0, safe_hypot(tx, ty))
    gtheta = gtheta + jnp.where(is_leader, 0.0, heading_torque(tx * inv, ty * inv, c, s, params.w_coh))
    if params.leader_rule in BOID_RULES or params.leader_mixture:  # zero for a paper-law leader (goal_scale 0)
        goal = heading_torque(u_goal[0], u_goal[1], c, s, goal_scale * params.w_goal)
        gtheta = gtheta + jnp.where(is_leader, goal, 0.0)
    return gx, gy, gtheta


FORCE_PATHS = {"by_hand": energy_gradients_by_hand, "autodiff": energy_gradients}
"""How the swarm's forces -grad E are computed: `params.forces` names one."""
