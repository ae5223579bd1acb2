"""ppo.teacher_drive: the imitation teacher acts in the first envs, and nothing PPO learns from or logs reads them."""
from __future__ import annotations

import dataclasses
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import compose_typed
from isli.config import validate_ppo

AIDED = ["+arch=ds", "preset=smoke", "ppo.imitation_coef=1.0", "ppo.leader_coef=1.0", "model.leader_head=true"]
DRIVEN = 4  # of the smoke preset's 8 envs at teacher_drive 0.5


def rollout(share: float):
    """One smoke rollout of T = 16 steps from seed 0's initial state: (setup, params, first carry, traj, adv, targets)."""
    from isli.train.ppo import compute_gae, env_step, make_train
    from isli.train.policy import value_of
    from isli.train.setup import seed_keys

    setup, init, _ = make_train(compose_typed([*AIDED, f"ppo.teacher_drive={share}"]))
    runner = jax.tree_util.tree_map(lambda x: x[0], init(seed_keys(0, 1)))

    @jax.jit
    def collect(runner):
        end, traj = jax.lax.scan(partial(env_step, setup, setup.env_params), runner, None, setup.ppo.num_steps)
        last = value_of(setup, end.train_state.params, end.carry, end.obs, end.reset)
        return traj, *compute_gae(setup, traj, last)

    traj, adv, targets = collect(runner)
    return setup, runner.train_state.params, runner.carry, traj, adv, targets


@pytest.fixture(scope="module")
def rollouts():
    return rollout(0.0), rollout(0.5)


def envs(tree, columns, axis=1):
    return jax.tree_util.tree_map(lambda x: jnp.take(x, jnp.asarray(columns), axis=axis), tree)


@pytest.mark.parametrize("share,match", [
    (-0.1, r"ppo.teacher_drive=-0.1 must lie in \[0, 1\)"), (1.0, r"ppo.teacher_drive=1.0 must lie in \[0, 1\)"),
    (float("nan"), r"ppo.teacher_drive=nan must lie in"),
    (0.01, r"ppo.teacher_drive=0.01 drives 0 of ppo.num_envs=8 envs; allowed: a share that drives at least one")])
def test_a_bad_teacher_drive_is_rejected_in_one_line(share, match):
    ppo = compose_typed(AIDED).ppo
    with pytest.raises(ValueError, match=match):
        validate_ppo(dataclasses.replace(ppo, teacher_drive=share))
    with pytest.raises(ValueError, match=r"teacher_drive=0.5 needs ppo.imitation_coef > 0 or ppo.leader_coef > 0"):
        validate_ppo(dataclasses.replace(ppo, teacher_drive=0.5, imitation_coef=0.0, leader_coef=0.0))


def test_the_teacher_acts_in_the_driven_envs_and_the_policy_in_the_others(rollouts):
    (_, _, _, free, _, _), (setup, _, _, aided, _, _) = rollouts
    assert setup.driven_envs == DRIVEN
    np.testing.assert_array_equal(np.asarray(aided.driven[0]), np.arange(8) < DRIVEN)
    # the driven envs executed the teacher's action; the first step's own envs, the policy's draw from the same state
    np.testing.assert_array_equal(np.asarray(aided.action[:, :DRIVEN]), np.asarray(aided.teacher_action[:, :DRIVEN]))
    np.testing.assert_array_equal(np.asarray(aided.action[0, DRIVEN:]), np.asarray(free.action[0, DRIVEN:]))
    assert not np.array_equal(np.asarray(free.action[:, :DRIVEN]), np.asarray(free.teacher_action[:, :DRIVEN]))
    assert not np.asarray(free.driven).any()


def test_the_ppo_losses_read_only_the_policys_own_envs(rollouts):
    from isli.train.ppo import ppo_loss

    (free_setup, *_), (setup, params, carry, traj, adv, targets) = rollouts
    # one compiled loss per setup (and batch shape) instead of the op-by-op evaluation of four
    aided_loss, free_loss = jax.jit(partial(ppo_loss, setup)), jax.jit(partial(ppo_loss, free_setup))
    own = np.arange(DRIVEN, 8)
    _, aided = aided_loss(params, carry, traj, adv, targets)
    # the same envs alone, with no env driven: the PPO terms are equal, the supervised ones read every env
    _, alone = free_loss(params, envs(carry, own, axis=0), envs(traj, own), adv[:, own], targets[:, own])
    for name in ("loss_actor", "loss_value", "entropy", "approx_kl", "clip_frac"):
        np.testing.assert_allclose(float(aided[name]), float(alone[name]), rtol=2e-5, atol=1e-7, err_msg=name)
    # what the driven envs' advantages, values and log-probs say moves no PPO term; their teacher labels do count
    poisoned = traj._replace(value=traj.value.at[:, :DRIVEN].add(50.0), log_prob=traj.log_prob.at[:, :DRIVEN].add(3.0),
                             teacher_action=traj.teacher_action.at[:, :DRIVEN].set(0))
    _, moved = aided_loss(params, carry, poisoned, adv.at[:, :DRIVEN].add(100.0), targets.at[:, :DRIVEN].add(9.0))
    for name in ("loss_actor", "loss_value", "entropy", "approx_kl", "clip_frac", "loss_leader"):
        np.testing.assert_allclose(float(moved[name]), float(aided[name]), rtol=2e-5, atol=1e-7, err_msg=name)
    assert float(moved["loss_imitation"]) != float(aided["loss_imitation"])
    # the supervised terms average over every env: half the driven envs', half the own envs'
    driven = np.arange(DRIVEN)
    _, teacher_only = free_loss(params, envs(carry, driven, axis=0), envs(traj, driven), adv[:, driven],
                               targets[:, driven])
    for name in ("loss_imitation", "loss_leader"):
        np.testing.assert_allclose(float(aided[name]), (float(alone[name]) + float(teacher_only[name])) / 2,
                                   rtol=2e-5, err_msg=name)


def test_the_logged_metrics_read_only_the_policys_own_envs(rollouts):
    from isli.train.ppo import update_metrics
    from isli.train.setup import LOSS_METRICS

    (free_setup, *_), (setup, _, _, traj, _, _) = rollouts
    # every env ends an episode at the last step, the driven envs with a perfect score
    done = jnp.zeros_like(traj.done).at[-1].set(True)
    info = dict(traj.info, leader_share=jnp.where(jnp.arange(8) < DRIVEN, 1.0, 0.25) * done,
                argmax_correct=jnp.where(jnp.arange(8) < DRIVEN, 1.0, 0.0) * done)
    traj = traj._replace(done=done, info=info)
    stats = {name: jnp.zeros(()) for name in LOSS_METRICS}
    logged = update_metrics(setup, traj, stats)
    assert float(logged["episodes_done"]) == 4.0
    assert float(logged["leader_share"]) == pytest.approx(0.25) and float(logged["argmax_correct"]) == 0.0
    own = np.arange(DRIVEN, 8)
    alone = update_metrics(free_setup, envs(traj, own), stats)
    for name in ("reward", "r_mli", "r_ld", "episode_return"):
        np.testing.assert_allclose(float(logged[name]), float(alone[name]), rtol=1e-6, err_msg=name)
