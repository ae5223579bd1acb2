"""Swarm physics: the leader controller and the Euler integration of paper eq. (flock_dynamics).

The energy lives in `isli.env.energy`, the prober's contact in `isli.env.contact`, the vector
helpers and the pair layout in `isli.env.geometry`.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

from isli.env.contact import push_forces
from isli.env.energy import FORCE_PATHS
from isli.env.fields import BOID_RULES
from isli.env.geometry import clip_norm, leader_position, rotate, safe_div, safe_norm, safe_unit, wrap_angle
from isli.env.params import EnvParams


# --------------------------------------------------------------------------- leader controller
def followers_mean(x, y, is_leader):
    """p_bar_alpha = mean of the followers' positions (2,) (paper, after the leader law)."""
    w = (~is_leader).astype(x.dtype)
    inv = 1.0 / jnp.maximum(jnp.sum(w), 1.0)
    return jnp.stack([jnp.sum(w * x) * inv, jnp.sum(w * y) * inv])


def leader_pi(error, integ, params: EnvParams):
    """PI part of the leader law K_p e + K_i int(e), e = p_G - p_L; paper eq. (leader law). (2,)."""
    return params.K_p * error + params.K_i * integ


def leader_attraction(p_bar, p_leader, params: EnvParams):
    """K_La (p_bar_alpha - p_L), the leader's pull toward its followers' mean. (2,)."""
    return params.K_La * (p_bar - p_leader)


def leader_velocity_paper(error, integ, p_bar, p_leader, params: EnvParams):
    """The literal paper law, clipped to v_max: clip(K_p e + K_i int e + K_La (p_bar - p_L), v_max)."""
    return clip_norm(leader_pi(error, integ, params) + leader_attraction(p_bar, p_leader, params), params.v_max)


def leader_velocity_boid(error, integ, p_bar, p_leader, params: EnvParams):
    """The boid leaders' command: clip(K_p e + K_i int e, v_max) + K_La (p_bar - p_L) (cap before K_La)."""
    return clip_norm(leader_pi(error, integ, params), params.v_max) + leader_attraction(p_bar, p_leader, params)


def leader_cruise_speed(v_leader, params: EnvParams):
    """min(|v_L|, v_max) (): the `boid_arrive` leader's self-propulsion speed (m/s). It slows as its command v_L
    shrinks near the goal, as the paper's law does, where the `boid` leader cruises at v_max and orbits the goal
    (the paper has no boid leader; this carries its velocity law's magnitude over to the boid)."""
    return jnp.minimum(safe_norm(v_leader), params.v_max)


def integrate_error(integ, error, dt, params: EnvParams, boid_episode=False):
    """int(e) += e dt; the boid rules (and a mixture's `boid_episode`) add anti-windup |K_i int(e)| <= v_max (the
    paper law has none)."""
    integ = integ + error * dt
    if params.leader_rule in BOID_RULES or params.leader_mixture:
        limit = safe_div(params.v_max, params.K_i)
        capped = jnp.where(params.K_i > 0, clip_norm(integ, limit), integ)
        integ = capped if params.leader_rule in BOID_RULES else jnp.where(boid_episode, capped, integ)
    return integ


def goal_steering(v_leader, params: EnvParams):
    """u = v_L / |v_L| (2,) and the goal-torque scale min(|v_L| / v_max, 1) (docs/design.md)."""
    return safe_unit(v_leader), jnp.minimum(safe_div(safe_norm(v_leader), params.v_max), 1.0)


# --------------------------------------------------------------------------- integration
def leader_frame_and_push(x, y, p_p, goal, is_leader, params: EnvParams):
    """What every leader rule's substep starts from: p_L (2,), p_bar_alpha (2,), e = p_G - p_L (2,) and the push
    `contact.push_forces` (fx (N,), fy (N,), recoil (2,))."""
    p_leader = leader_position(x, y, is_leader)
    return p_leader, followers_mean(x, y, is_leader), goal - p_leader, push_forces(x, y, p_p, params)


def swarm_substep(x, y, theta, p_p, integ, v_prober, goal, is_leader, params: EnvParams, dt, boid_episode=False):
    """paper eq. flock_dynamics: one explicit-Euler substep of the flock dynamics for the swarm and the prober.

    dp_i/dt = -dE/dp_i + v_max n_i + f_pi ; dtheta_i/dt = -dE/dtheta_i (the `boid_arrive` leader cruises at
    `leader_cruise_speed` instead of v_max; the `paper` leader moves by its law plus f_pi and faces its velocity);
    dp_p/dt = v_p - sum_i f_pi (both capped by `contact.push_forces`). x, y, theta: (N,); p_p, integ, v_prober (world
    frame), goal: (2,). boid_episode: () bool, with `params.leader_mixture` this episode's leader is a `boid_arrive`
    one (`mixed_substep`). Returns (x, y, theta, p_p, integ).
    """
    if params.leader_mixture:
        return mixed_substep(x, y, theta, p_p, integ, v_prober, goal, is_leader, params, dt, boid_episode)
    p_leader, p_bar, error, (fx, fy, recoil) = leader_frame_and_push(x, y, p_p, goal, is_leader, params)
    if params.leader_rule in BOID_RULES:
        v_leader = leader_velocity_boid(error, integ, p_bar, p_leader, params)
        u_goal, goal_scale = goal_steering(v_leader, params)
        cruise = params.v_max
        if params.leader_rule == "boid_arrive":
            cruise = jnp.where(is_leader, leader_cruise_speed(v_leader, params), params.v_max)
    else:
        v_leader = leader_velocity_paper(error, integ, p_bar, p_leader, params)
        u_goal, goal_scale = jnp.zeros(2, x.dtype), jnp.zeros((), x.dtype)
        cruise = params.v_max
    gx, gy, gtheta = FORCE_PATHS[params.forces](x, y, theta, is_leader, u_goal, goal_scale, params)
    vx = -gx + cruise * jnp.cos(theta) + fx
    vy = -gy + cruise * jnp.sin(theta) + fy
    theta_dot = -gtheta
    if params.leader_rule == "paper":
        # the leader moves by its control law plus the interaction force; it faces its velocity
        vx = jnp.where(is_leader, v_leader[0] + fx, vx)
        vy = jnp.where(is_leader, v_leader[1] + fy, vy)
        moving = safe_norm(v_leader) > 0
        theta = jnp.where(is_leader & moving, jnp.arctan2(v_leader[1], v_leader[0]), theta)
        theta_dot = jnp.where(is_leader, 0.0, theta_dot)
    return (
        x + dt * vx,
        y + dt * vy,
        theta + dt * theta_dot,
        p_p + dt * (v_prober - recoil),
        integrate_error(integ, error, dt, params),
    )


def mixed_substep(x, y, theta, p_p, integ, v_prober, goal, is_leader, params: EnvParams, dt, boid_episode):
    """`swarm_substep` under the training aid `boid_arrive_share` (the `paper` rule): the leader moves by the paper's
    law, or in a `boid_episode` as a `boid_arrive` leader; every follower moves alike under both. A paper episode
    selects the paper law's values, never a blend: the goal energy turns only its leader, whose heading its law sets."""
    p_leader, p_bar, error, (fx, fy, recoil) = leader_frame_and_push(x, y, p_p, goal, is_leader, params)
    v_paper = leader_velocity_paper(error, integ, p_bar, p_leader, params)
    v_boid = leader_velocity_boid(error, integ, p_bar, p_leader, params)
    u_goal, goal_scale = goal_steering(v_boid, params)
    goal_scale = jnp.where(boid_episode, goal_scale, 0.0)
    cruise = jnp.where(is_leader & boid_episode, leader_cruise_speed(v_boid, params), params.v_max)
    gx, gy, gtheta = FORCE_PATHS[params.forces](x, y, theta, is_leader, u_goal, goal_scale, params)
    paper_leader = is_leader & ~boid_episode
    vx = jnp.where(paper_leader, v_paper[0] + fx, -gx + cruise * jnp.cos(theta) + fx)
    vy = jnp.where(paper_leader, v_paper[1] + fy, -gy + cruise * jnp.sin(theta) + fy)
    moving = safe_norm(v_paper) > 0
    theta = jnp.where(paper_leader & moving, jnp.arctan2(v_paper[1], v_paper[0]), theta)
    theta_dot = jnp.where(paper_leader, 0.0, -gtheta)
    return (
        x + dt * vx,
        y + dt * vy,
        theta + dt * theta_dot,
        p_p + dt * (v_prober - recoil),
        integrate_error(integ, error, dt, params, boid_episode),
    )


def prober_heading(theta_p, displacement):
    """theta_p = atan2(dy_p, dx_p) of the prober's motion over the step; kept when it did not move."""
    moved = safe_norm(displacement) > 1e-6
    return jnp.where(moved, jnp.arctan2(displacement[1], displacement[0]), theta_p)


def integrate_policy_step(p, theta, p_p, theta_p, integ, v_local, goal, is_leader, params: EnvParams,
                          boid_episode=False):
    """Advance one policy step dt by num_substeps Euler substeps (zero-order hold on the action).

    p: (N, 2); v_local: (2,) commanded prober velocity in its frame, rotated by the heading at
    the step's start; boid_episode: () bool (`swarm_substep`). Returns (p, theta, p_p, theta_p, integ).
    """
    v_world = rotate(v_local, theta_p)
    h = params.dt / params.num_substeps

    def body(carry, _):
        return swarm_substep(*carry, v_world, goal, is_leader, params, h, boid_episode), None

    carry = (p[:, 0], p[:, 1], theta, p_p, integ)
    (x, y, theta_new, p_p_new, integ_new), _ = jax.lax.scan(body, carry, None, length=params.num_substeps)
    theta_p_new = prober_heading(theta_p, p_p_new - p_p)
    return jnp.stack([x, y], axis=-1), wrap_angle(theta_new), p_p_new, theta_p_new, integ_new
