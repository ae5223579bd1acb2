"""reset / step_env / step: the gymnax-style pure functions of the iSLI environment.

`step_env` is the raw physics of one policy step; `step` adds one auto-reset: where the episode
ends it returns the next episode's first observation and state, with the terminal step's
reward, done and info. Nothing is hidden in globals; every shape is static (N from params).
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from isli.env import dynamics, observation, reward
from isli.env.contact import count_interactions
from isli.env.geometry import safe_norm, wrap_angle
from isli.env.params import EnvParams, EnvState
from isli.env.types import NUM_ACTIONS

_HALF = (NUM_ACTIONS - 1) // 2  # action index of zero velocity (6)


def action_to_velocity(action, prober_v_max=0.3):
    """Map action indices (2,) in 0..12 to a local-frame velocity (a - 6) * prober_v_max / 6 (m/s).

    prober_v_max = 0.3 gives -0.3 .. 0.3 m/s in steps of 0.05 (paper, "Action space").
    A concrete (non-traced) action outside 0..12 raises ValueError; under jit/vmap the value
    cannot be inspected, so it is clipped into 0..12 instead.
    """
    if not isinstance(action, jax.core.Tracer):
        a = np.asarray(action)
        bad = a.size > 0 and (
            not np.all(np.isfinite(a)) or np.any(a != np.round(a)) or a.min() < 0 or a.max() > NUM_ACTIONS - 1
        )
        if bad:
            raise ValueError(
                f"action {a.tolist()} out of range: each component must be an integer in 0..{NUM_ACTIONS - 1}"
            )
    a = jnp.clip(jnp.asarray(action).astype(jnp.int32), 0, NUM_ACTIONS - 1)
    return (a - _HALF).astype(jnp.float32) * (prober_v_max / _HALF)


def _leader_position(p, is_leader):
    return jnp.sum(jnp.where(is_leader[:, None], p, 0.0), axis=0)


def spawn_radius(params: EnvParams):
    """Swarm spawn disc radius: spawn_radius * sqrt(N / spawn_ref_agents) (constant density)."""
    return params.spawn_radius * jnp.sqrt(params.num_agents / params.spawn_ref_agents)


def _reset_state(key, params: EnvParams) -> EnvState:
    """Draw a fresh episode's state (see `reset`)."""
    n = params.num_agents
    k_uniform, k_noise = jax.random.split(key)
    u = jax.random.uniform(k_uniform, (3 * n + 5,))  # one draw serves every spawn quantity
    u_r, u_phi, u_head, u_g = u[:n], u[n : 2 * n], u[2 * n : 3 * n], u[3 * n :]
    radius = spawn_radius(params) * jnp.sqrt(u_r)  # uniform over the disc
    phi = 2.0 * jnp.pi * u_phi
    p = radius[:, None] * jnp.stack([jnp.cos(phi), jnp.sin(phi)], axis=-1)
    goal_bearing = jnp.pi * (2.0 * u_g[0] - 1.0)
    goal_dist = params.goal_dist_min + (params.goal_dist_max - params.goal_dist_min) * u_g[1]
    goal = goal_dist * jnp.stack([jnp.cos(goal_bearing), jnp.sin(goal_bearing)])
    theta = wrap_angle(goal_bearing + (2.0 * u_head - 1.0) * params.spawn_heading_spread)
    prober_bearing = wrap_angle(goal_bearing + (2.0 * u_g[2] - 1.0) * params.prober_bearing_spread)
    prober_dist = params.prober_dist_min + (params.prober_dist_max - params.prober_dist_min) * u_g[3]
    p_p = prober_dist * jnp.stack([jnp.cos(prober_bearing), jnp.sin(prober_bearing)])
    theta_p = wrap_angle(prober_bearing + jnp.pi)
    leader = jnp.minimum(jnp.floor(u_g[4] * n), n - 1).astype(jnp.int32)
    p_obs = observation.observed_positions(k_noise, p, params)
    is_leader = jnp.arange(n) == leader
    state = EnvState(
        p=p,
        theta=theta,
        p_p=p_p,
        theta_p=theta_p,
        v_cmd=jnp.zeros(2, jnp.float32),
        goal=goal,
        leader=leader,
        integ=jnp.zeros(2, jnp.float32),
        q=jnp.zeros(n, jnp.int32),
        p_obs=p_obs,
        p_obs_prev=p_obs,
        d_leader_prev=safe_norm(p_p - _leader_position(p, is_leader)),
        k=jnp.zeros((), jnp.int32),
        ep_return=jnp.zeros((), jnp.float32),
        ep_length=jnp.zeros((), jnp.int32),
        # its own stream (fold_in), so the spawn draws above are those of an env without the aid
        boid_leader=jax.random.uniform(jax.random.fold_in(key, 1)) < params.boid_arrive_share,
    )
    return state


def reset(key, params: EnvParams):
    """Start an episode: swarm in a disc at the origin, goal 8-15 m away, prober 3-5 m away.

    Headings are the goal bearing +- spawn_heading_spread (uniform), so the flock starts moving
    roughly goalward and no agent, the leader included, stands out by an initial U-turn.
    The prober faces the swarm centre. The leader index is uniform over the N agents.
    Returns (obs: Graph, state: EnvState).
    """
    state = _reset_state(key, params)
    return observation.observe(state, params), state


def _step_state(key, state: EnvState, action, params: EnvParams):
    """One policy step of raw physics without the observation: (None, state, reward, done, info)."""
    n = params.num_agents
    is_leader = jnp.arange(n) == state.leader
    v_cmd = action_to_velocity(action, params.prober_v_max)
    p, theta, p_p, theta_p, integ = dynamics.integrate_policy_step(
        state.p, state.theta, state.p_p, state.theta_p, state.integ, v_cmd, state.goal, is_leader, params,
        state.boid_leader,
    )
    q = state.q + count_interactions(p[:, 0], p[:, 1], p_p, params.r_p)  # once per policy step, at its end
    k = state.k + 1
    visible = observation.visible_agents(p, p_p, k, params)
    p_obs = observation.observed_positions(key, p, params)

    d_leader = safe_norm(p_p - _leader_position(p, is_leader))
    r_mli = reward.mli_reward(q, visible, state.leader, d_leader, state.d_leader_prev, params)
    r_ld = reward.leader_distance_penalty(p_p, _leader_position(p, is_leader))
    r_as = reward.action_smoothing_penalty(state.v_cmd, v_cmd)
    r = reward.total_reward(r_mli, r_ld, r_as, params)

    terminated, truncated, reached_goal, prober_lost = _episode_end(p, p_p, state.goal, k, params)
    done = terminated | truncated
    ep_return = state.ep_return + r
    ep_length = state.ep_length + 1
    new_state = EnvState(
        p=p,
        theta=theta,
        p_p=p_p,
        theta_p=theta_p,
        v_cmd=v_cmd,
        goal=state.goal,
        leader=state.leader,
        integ=integ,
        q=q,
        p_obs=p_obs,
        p_obs_prev=state.p_obs,
        d_leader_prev=d_leader,
        k=k,
        ep_return=ep_return,
        ep_length=ep_length,
        boid_leader=state.boid_leader,
    )
    info = {
        "terminated": terminated,
        "truncated": truncated,
        "reached_goal": reached_goal,
        "prober_lost": prober_lost,
        "leader": state.leader,
        "q": q,
        "r_mli": r_mli,
        "r_ld": r_ld,
        "r_as": r_as,
        "episode_return": ep_return,
        "episode_length": ep_length,
        **identification(q, state.leader),
    }
    return None, new_state, r, done, info


def _episode_end(p, p_p, goal, k, params: EnvParams):
    """(terminated, truncated, reached_goal, prober_lost) after step k: the prober left past term_dist, or the
    time limit K = max_steps, as in the paper; with goal_tol > 0 also the flock centre within goal_tol of the goal
    (an option: a flock that outruns the prober would otherwise end the episode before any contact)."""
    centroid = jnp.mean(p, axis=0)
    prober_lost = safe_norm(p_p - centroid) > params.term_dist
    # With the option on, the flock arriving ends the task for good (no later reward exists), so it is a
    # true termination, not a time limit: PPO must not bootstrap through it.
    reached_goal = (params.goal_tol > 0) & (safe_norm(centroid - goal) <= params.goal_tol)
    terminated = prober_lost | reached_goal
    truncated = (k >= params.max_steps) & ~terminated
    return terminated, truncated, reached_goal, prober_lost


def identification(q, leader) -> dict:
    """The leader's share of the interactions q (N,) (0 before any), and the estimator-free identification:
    the most-touched agent is the leader (ties split evenly; 0 before any interaction)."""
    q_total = jnp.sum(q)
    return {
        "leader_share": jnp.where(q_total > 0, q[leader] / jnp.maximum(q_total, 1), 0.0).astype(jnp.float32),
        "argmax_correct": jnp.where(q[leader] == jnp.max(q), 1.0 / jnp.sum(q == jnp.max(q)), 0.0) * (q_total > 0),
    }


def step_env(key, state: EnvState, action, params: EnvParams):
    """One policy step of raw physics (no auto-reset). action: (2,) int32 in 0..12.

    Returns (obs, state, reward, done, info); see `step` for info's keys.
    """
    _, new_state, r, done, info = _step_state(key, state, action, params)
    return observation.observe(new_state, params), new_state, r, done, info


def step(key, state: EnvState, action, params: EnvParams):
    """One policy step with auto-reset: (obs, state, reward, done, info).

    done = terminated | truncated. info: terminated, truncated, reached_goal, prober_lost (bool),
    leader (int32), q (N,) int32 cumulative interactions, r_mli, r_ld, r_as, and, valid where
    done, episode_return, episode_length, leader_share = q_L / sum q (0 with no interactions),
    argmax_correct = 1 / (number of agents tied at max q) if the leader is among them, else 0 (0 with
    no interactions);
    final_obs, the observation of the step's own end state (before any reset), for bootstrapping
    the value where an episode is truncated. Where done, obs/state are the next episode's first.
    """
    key_step, key_reset = jax.random.split(key)
    _, state_st, r, done, info = _step_state(key_step, state, action, params)
    state_re = _reset_state(key_reset, params)
    final_obs = observation.observe(state_st, params)
    state = jax.tree_util.tree_map(lambda a, b: jnp.where(done, a, b), state_re, state_st)
    obs = jax.tree_util.tree_map(lambda a, b: jnp.where(done, a, b), observation.observe(state_re, params), final_obs)
    return obs, state, r, done, {**info, "final_obs": final_obs}


__all__ = ["action_to_velocity", "identification", "reset", "step", "step_env"]
