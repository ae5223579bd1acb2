"""Scripted probers: one pure per-episode `act` each, and the registry that names them.

Every behaviour reads one episode's observation (prober frame) and returns its next carry and its
action (2,) int32; `isli.evaluate.rollout.Policy` vmaps it over the batch. Oracles also read the true
leader index (privileged: no observation carries it); they bound what interaction can reveal.

* random: uniform random actions.
* passive: a ghost (interaction radius 0) that holds `standoff` m from the visible centroid.
* scripted_sweep: drives to the visible agents in turn, moving on after a touch or `dwell_steps`.
* motion_chaser: drives to the agent a motion cue marks as the leader (smallest nearest-neighbour
  distance, averaged over the steps it was seen); it switches when another agent's mean falls
  below `switch_ratio` times its target's.
* oracle_pursuit: drives straight at the true leader at full speed.
* oracle_station: holds `station_fraction` r_p from the true leader (station-keeping).
* oracle_intercept: heads for where the true leader will be when a prober at full speed can reach it (on
  the flock's course, at most `intercept_horizon_s` ahead), and keeps station as oracle_station within
  INTERCEPT_NEAR of it. Chasing from behind loses a flock that is faster than the prober.
* With `aim_follower`, the oracles aim at agent (leader + 1) mod N instead: a uniformly drawn
  follower, the control of the push-response test (isli.evaluate.identifiability).
"""
from __future__ import annotations

from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp

from isli.env.types import NUM_ACTIONS, Graph

ZERO_ACTION = (NUM_ACTIONS - 1) // 2  # the action index of zero velocity
STATION_FRACTION = 0.6  # oracle_station holds this fraction of r_p from its target (docs/design.md "The contact model": 0.6 r_p)
STATION_GAIN = 10.0  # 1/s, oracle_station's proportional gain: a lag of 0.03 m behind a target at 0.3 m/s
INTERCEPT_NEAR = 1.0  # m, oracle_intercept keeps station (no lead) within this of its target: about the flock's radius
INTERCEPT_HORIZON_S = 20.0  # s, oracle_intercept's longest lead: a v 0.5 flock reaches its goal 8-15 m away in 16-30 s


def velocity_to_action(v_local, prober_v_max: float = 0.3):
    """The inverse of env.action_to_velocity: the nearest action indices (2,) for a local velocity (m/s)."""
    a = jnp.round(v_local / (prober_v_max / ZERO_ACTION)) + ZERO_ACTION
    return jnp.clip(a, 0, NUM_ACTIONS - 1).astype(jnp.int32)


def relative_positions(policy, obs: Graph):
    """Visible agents' positions relative to the prober in its frame (N, 2) m, and visibility (N,)."""
    return obs.nodes[:-1] * policy.nrp_scale, obs.node_mask[:-1]


def drive_toward(goal, active, speed):
    """Local velocity (2,) of norm `speed` toward `goal` (2,), 0 where not active or already there."""
    d = jnp.linalg.norm(goal)
    return jnp.where(active & (d > 1e-6), goal / jnp.maximum(d, 1e-6), 0.0) * speed


# ------------------------------------------------------------------------------------------- behaviours
def act_random(policy, carry, obs, first, key, leader):
    return carry, jax.random.randint(key, (2,), 0, NUM_ACTIONS, jnp.int32)


def act_passive(policy, carry, obs, first, key, leader):
    rel, vis = relative_positions(policy, obs)
    if not policy.follow:
        return carry, jnp.full((2,), ZERO_ACTION, jnp.int32)
    w = vis.astype(jnp.float32)
    centre = jnp.sum(rel * w[:, None], 0) / jnp.maximum(w.sum(), 1.0)
    speed = jnp.clip(jnp.linalg.norm(centre) - policy.standoff, 0.0, policy.prober_v_max)
    return carry, velocity_to_action(drive_toward(centre, w.sum() > 0, speed), policy.prober_v_max)


def act_sweep(policy, carry, obs, first, key, leader):
    target, timer = carry
    rel, vis = relative_positions(policy, obs)
    n = rel.shape[0]
    target = jnp.where(first, -1, target)
    timer = jnp.where(first, 0, timer)
    dist = jnp.linalg.norm(rel, axis=-1)
    safe_t = jnp.clip(target, 0, n - 1)
    touched = (target >= 0) & (dist[safe_t] <= 0.9 * policy.r_p)
    lost = (target < 0) | ~vis[safe_t]
    switch = lost | touched | (timer >= policy.dwell_steps)
    order = jnp.where(vis, (jnp.arange(n) - target - 1) % n, n)  # the next visible agent, cyclically
    nxt = jnp.where(vis.any(), jnp.argmin(order), -1).astype(jnp.int32)
    target = jnp.where(switch, nxt, target)
    timer = jnp.where(switch, 0, timer + 1)
    v = drive_toward(rel[jnp.clip(target, 0, n - 1)], target >= 0, policy.prober_v_max)
    return (target, timer), velocity_to_action(v, policy.prober_v_max)


def nearest_neighbour_distances(rel, vis):
    """Each visible agent's distance to its nearest visible neighbour (N,); inf when it has none."""
    n = rel.shape[0]
    pair = jnp.linalg.norm(rel[:, None] - rel[None], axis=-1)
    pair = jnp.where(vis[:, None] & vis[None] & ~jnp.eye(n, dtype=bool), pair, jnp.inf)
    return pair.min(axis=1)


def act_chase(policy, carry, obs, first, key, leader):
    target, nn_sum, seen = carry
    rel, vis = relative_positions(policy, obs)
    n = rel.shape[0]
    nn_sum, seen = jnp.where(first, 0.0, nn_sum), jnp.where(first, 0.0, seen)
    nn = nearest_neighbour_distances(rel, vis)
    counted = vis & jnp.isfinite(nn)  # an agent alone in view has no neighbour to measure
    nn_sum = nn_sum + jnp.where(counted, nn, 0.0)
    seen = seen + counted.astype(jnp.float32)
    score = jnp.where(vis & (seen > 0), nn_sum / jnp.maximum(seen, 1.0), jnp.inf)
    best = jnp.argmin(score).astype(jnp.int32)
    safe_t = jnp.clip(target, 0, n - 1)
    keep = ~first & (target >= 0) & vis[safe_t] & ~(score[best] < policy.switch_ratio * score[safe_t])
    target = jnp.where(keep, target, jnp.where(vis.any(), best, -1))
    v = drive_toward(rel[jnp.clip(target, 0, n - 1)], target >= 0, policy.prober_v_max)
    return (target, nn_sum, seen), velocity_to_action(v, policy.prober_v_max)


def oracle_target(policy, leader, n: int):
    """The agent an oracle aims at: the leader, or with aim_follower the follower (leader + 1) mod N."""
    return (leader + 1) % n if policy.aim_follower else leader


def act_oracle_pursuit(policy, carry, obs, first, key, leader):
    rel, vis = relative_positions(policy, obs)
    t = oracle_target(policy, leader, rel.shape[0])
    return carry, velocity_to_action(drive_toward(rel[t], vis[t], policy.prober_v_max), policy.prober_v_max)


def station_velocity(offset, standoff, gain, prober_v_max):
    """Proportional control onto the point `standoff` m short of a target at `offset` (2,) m, on the line
    to it: gain * error, scaled down to norm <= prober_v_max. Local frame, m/s (2,)."""
    d = jnp.linalg.norm(offset)
    v = gain * offset * (1.0 - standoff / jnp.maximum(d, 1e-6))
    speed = jnp.linalg.norm(v)
    return jnp.where(speed > prober_v_max, v * prober_v_max / jnp.maximum(speed, 1e-9), v)


def flock_velocity(obs: Graph):
    """The swarm centroid's velocity (2,) m/s in the prober frame, from the graph-level features swarm
    direction (angle / pi) and centroid speed (isli.env.observation)."""
    angle, speed = jnp.pi * obs.globals[2], obs.globals[3]
    return speed * jnp.stack([jnp.cos(angle), jnp.sin(angle)])


def intercept_time(offset, velocity, speed, horizon):
    """The earliest t in (0, horizon] s at which a prober moving at `speed` m/s meets a target now at `offset`
    (2,) m that moves at `velocity` (2,) m/s: the smallest positive root of |offset + velocity t| = speed t,
    that is (v.v - s^2) t^2 + 2 (o.v) t + o.o = 0; `horizon` when no root is positive or below it."""
    a = jnp.dot(velocity, velocity) - speed**2
    b = 2.0 * jnp.dot(offset, velocity)
    c = jnp.dot(offset, offset)
    disc = b * b - 4.0 * a * c
    root = jnp.sqrt(jnp.maximum(disc, 0.0))
    linear = jnp.abs(a) < 1e-9  # equal speeds: b t + c = 0
    safe_a = jnp.where(linear, 1.0, a)
    roots = jnp.stack([(-b - root) / (2.0 * safe_a), (-b + root) / (2.0 * safe_a)])
    roots = jnp.where(linear, jnp.stack([-c / jnp.where(b == 0, -1e-9, b)] * 2), roots)
    ok = (roots > 0) & (roots <= horizon) & ((disc >= 0) | linear)
    return jnp.min(jnp.where(ok, roots, horizon))


def intercept_velocity(offset, v_flock, standoff, gain, prober_v_max, horizon):
    """oracle_intercept's control (2,) m/s for a target at `offset` (2,) m in a flock moving at `v_flock` (2,) m/s:
    station keeping (`station_velocity`) onto where the target will be after `intercept_time`, or onto the
    target itself within INTERCEPT_NEAR, where the centroid's velocity is not the target's (a flock mills at
    its goal). Local frame."""
    far = jnp.linalg.norm(offset) > INTERCEPT_NEAR
    lead = jnp.where(far, intercept_time(offset, v_flock, prober_v_max, horizon), 0.0)
    return station_velocity(offset + v_flock * lead, standoff, gain, prober_v_max)


def act_oracle_intercept(policy, carry, obs, first, key, leader):
    rel, vis = relative_positions(policy, obs)
    t = oracle_target(policy, leader, rel.shape[0])
    v = intercept_velocity(rel[t], flock_velocity(obs), policy.station_fraction * policy.r_p, policy.station_gain,
                           policy.prober_v_max, policy.intercept_horizon_s)
    return carry, velocity_to_action(jnp.where(vis[t], v, 0.0), policy.prober_v_max)


def act_oracle_station(policy, carry, obs, first, key, leader):
    rel, vis = relative_positions(policy, obs)
    t = oracle_target(policy, leader, rel.shape[0])
    v = station_velocity(rel[t], policy.station_fraction * policy.r_p, policy.station_gain, policy.prober_v_max)
    return carry, velocity_to_action(jnp.where(vis[t], v, 0.0), policy.prober_v_max)


# ------------------------------------------------------------------------------------------- registry
def _no_carry(policy, batch: int, num_agents: int):
    return jnp.zeros((batch,), jnp.int32)


def _sweep_carry(policy, batch: int, num_agents: int):
    return jnp.full((batch,), -1, jnp.int32), jnp.zeros((batch,), jnp.int32)


def _chase_carry(policy, batch: int, num_agents: int):
    if num_agents < 1:
        raise ValueError(f"the motion_chaser's carry needs num_agents >= 1, got {num_agents}")
    zeros = jnp.zeros((batch, num_agents), jnp.float32)
    return jnp.full((batch,), -1, jnp.int32), zeros, zeros


class Behaviour(NamedTuple):
    """A scripted prober: its per-episode act, its batched initial carry, and what it may read."""

    act: Callable[..., Any]
    init_carry: Callable[..., Any]
    ghost: bool = False  # its interaction radius is 0: it never touches the swarm
    oracle: bool = False  # it reads the true leader


BEHAVIOURS = {
    "random": Behaviour(act_random, _no_carry),
    "passive": Behaviour(act_passive, _no_carry, ghost=True),
    "scripted_sweep": Behaviour(act_sweep, _sweep_carry),
    "motion_chaser": Behaviour(act_chase, _chase_carry),
    "oracle_pursuit": Behaviour(act_oracle_pursuit, _no_carry, oracle=True),
    "oracle_station": Behaviour(act_oracle_station, _no_carry, oracle=True),
    "oracle_intercept": Behaviour(act_oracle_intercept, _no_carry, oracle=True),
}
SCRIPTED_KINDS = tuple(BEHAVIOURS)
ORACLE_KINDS = tuple(k for k, b in BEHAVIOURS.items() if b.oracle)
