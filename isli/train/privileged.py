"""Privileged training signals: labels that read the true leader while training, never while acting.

The auxiliary leader head (ppo.leader_coef) regresses `leader_offset`; the imitation loss
(ppo.imitation_coef) is a cross-entropy to `teacher_action`, the station-keeping oracle's action
(isli.probers.scripted). The evaluated prober sees only its observation.
"""
from __future__ import annotations

import jax.numpy as jnp

from isli.env.geometry import rotate
from isli.probers.scripted import STATION_FRACTION, STATION_GAIN, station_velocity, velocity_to_action


def leader_offset(state):
    """(p_L - p_p) in the prober frame (2,), m: the leader where `obs` shows it, before NRP scaling."""
    return rotate(state.p[state.leader] - state.p_p, -state.theta_p)


def teacher_action(env_params, offset):
    """The station-keeping oracle's action (2,) int32 for a leader at `offset` (2,) m: the label of the
    imitation loss (isli.probers.scripted.station_velocity with the oracle's default standoff and gain)."""
    v = station_velocity(offset, STATION_FRACTION * env_params.r_p, STATION_GAIN, env_params.prober_v_max)
    return velocity_to_action(v, env_params.prober_v_max)


def leader_loss(guess, target):
    """Mean squared error (T, B, 2) -> () of the leader-position guess, in m^2 (beyond the paper:
    privileged supervision while training only; the evaluated prober sees its observation alone)."""
    return jnp.mean(jnp.sum(jnp.square(guess - target), axis=-1))
