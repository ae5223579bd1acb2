"""Privileged training signals: labels that read the true leader while training, never while acting.

The auxiliary leader head (ppo.leader_coef) regresses `leader_offset`; the imitation loss
(ppo.imitation_coef) is a cross-entropy to `teacher_action`, the action of the oracle that
ppo.imitation_teacher names (isli.probers.scripted). The evaluated prober sees only its observation.
"""
from __future__ import annotations

import jax.numpy as jnp

from isli.env.geometry import rotate
from isli.probers.scripted import (INTERCEPT_HORIZON_S, STATION_FRACTION, STATION_GAIN, flock_velocity,
                                   intercept_velocity, station_velocity, velocity_to_action)


def leader_offset(state):
    """(p_L - p_p) in the prober frame (2,), m: the leader where `obs` shows it, before NRP scaling."""
    return rotate(state.p[state.leader] - state.p_p, -state.theta_p)


def station_teacher(env_params, offset, obs):
    """oracle_station's control (2,) m/s for a leader at `offset` (2,) m (its default standoff and gain)."""
    return station_velocity(offset, STATION_FRACTION * env_params.r_p, STATION_GAIN, env_params.prober_v_max)


def intercept_teacher(env_params, offset, obs):
    """oracle_intercept's control (2,) m/s for a leader at `offset` (2,) m in the flock that `obs` shows moving."""
    return intercept_velocity(offset, flock_velocity(obs), STATION_FRACTION * env_params.r_p, STATION_GAIN,
                              env_params.prober_v_max, INTERCEPT_HORIZON_S)


TEACHERS = {"oracle_station": station_teacher, "oracle_intercept": intercept_teacher}
"""The oracles whose action ppo.imitation_teacher may name (isli.config.TEACHER_NAMES lists the same keys)."""


def teacher_action(env_params, teacher: str, offset, obs):
    """The oracle `teacher`'s action (2,) int32 for a leader at `offset` (2,) m, seen in one env's `obs`: the label
    of the imitation loss."""
    return velocity_to_action(TEACHERS[teacher](env_params, offset, obs), env_params.prober_v_max)


def leader_loss(guess, target):
    """Mean squared error (T, B, 2) -> () of the leader-position guess, in m^2 (beyond the paper:
    privileged supervision while training only; the evaluated prober sees its observation alone)."""
    return jnp.mean(jnp.sum(jnp.square(guess - target), axis=-1))
