"""Reward terms (paper eqs. ratio, softmax, mixture, mli_rew, ld_rew, as_rew, reward_total) by hand."""
import jax.numpy as jnp
import numpy as np
import pytest

from isli.env import action_to_velocity, make_params
from isli.env import reward as R

P = make_params()
N = 15
ALL = jnp.ones(N, bool)


def test_action_smoothing_hand_value_from_the_paper():
    v0 = action_to_velocity(jnp.array([0, 0]))
    v1 = action_to_velocity(jnp.array([12, 12]))
    np.testing.assert_allclose(np.asarray(v0), [-0.3, -0.3], rtol=1e-6)
    np.testing.assert_allclose(np.asarray(v1), [0.3, 0.3], rtol=1e-6)
    assert float(R.action_smoothing_penalty(v0, v1)) == pytest.approx(0.8485, abs=1e-4)  # paper: 0.85
    assert float(R.action_smoothing_penalty(v1, v1)) == 0.0


def test_mli_reaches_n_minus_1_when_every_interaction_is_with_the_leader():
    q = jnp.zeros(N, jnp.int32).at[4].set(5000)  # thousands: the softmax must not overflow
    r = R.mli_reward(q, ALL, 4, 1.0, 1.0, P)
    assert float(r) == pytest.approx(N - 1, abs=1e-5)
    assert np.all(np.isfinite(np.asarray(R.interaction_softmax(q, ALL))))


def test_mli_bottoms_at_minus_one_and_the_mask_quarters_it():
    q = jnp.zeros(N, jnp.int32).at[0].set(3000)
    assert float(R.mli_reward(q, ALL, 4, 1.0, 1.0, P)) == pytest.approx(-1.0, abs=1e-6)
    q = jnp.zeros(N, jnp.int32).at[4].set(50)
    grew = R.mli_reward(q, ALL, 4, 2.0, 1.5, P)  # the prober-leader distance grew 1.5 -> 2.0
    same = R.mli_reward(q, ALL, 4, 1.5, 1.5, P)  # it did not grow
    assert float(same) == pytest.approx(N - 1, abs=1e-4)
    assert float(grew) == pytest.approx((N - 1) / 4, abs=1e-4)
    assert float(R.distance_mask(2.0, 1.5, P)) == 0.25 and float(R.distance_mask(1.0, 1.5, P)) == 1.0


def test_the_gains_mask_quarters_a_gain_and_never_a_penalty():
    gains = make_params({"mli_mask": "gains"})
    follower = jnp.zeros(N, jnp.int32).at[0].set(3000)  # every interaction with a follower: N Q_L - 1 = -1
    # moving away (1.5 -> 2.0 m): the paper's mask quarters the penalty to -0.25, "gains" leaves it at -1
    assert float(R.mli_reward(follower, ALL, 4, 2.0, 1.5, P)) == pytest.approx(-0.25, abs=1e-6)
    assert float(R.mli_reward(follower, ALL, 4, 2.0, 1.5, gains)) == pytest.approx(-1.0, abs=1e-6)
    leader = jnp.zeros(N, jnp.int32).at[4].set(50)  # a gain of N - 1 is quartered by both when moving away
    assert float(R.mli_reward(leader, ALL, 4, 2.0, 1.5, gains)) == pytest.approx((N - 1) / 4, abs=1e-4)
    assert float(R.mli_reward(leader, ALL, 4, 1.5, 1.5, gains)) == pytest.approx(N - 1, abs=1e-4)


def test_ratio_softmax_mixture_hand_values():
    q = jnp.array([3, 1, 0, 0], jnp.int32)
    vis = jnp.ones(4, bool)
    np.testing.assert_allclose(np.asarray(R.interaction_ratio(q, vis)), [0.75, 0.25, 0, 0], rtol=1e-6)
    e = np.exp([3.0, 1.0, 0.0, 0.0])
    np.testing.assert_allclose(np.asarray(R.interaction_softmax(q, vis)), e / e.sum(), rtol=1e-5)
    np.testing.assert_allclose(np.asarray(R.interaction_mixture(q, vis)), 0.5 * (np.array([0.75, 0.25, 0, 0]) + e / e.sum()),
                               rtol=1e-5)


def test_zero_interactions_give_the_uniform_ratio_and_zero_mli():
    q = jnp.zeros(N, jnp.int32)
    np.testing.assert_allclose(np.asarray(R.interaction_ratio(q, ALL)), np.full(N, 1 / N), rtol=1e-6)
    assert float(R.mli_reward(q, ALL, 2, 1.0, 1.0, P)) == pytest.approx(0.0, abs=1e-6)


def test_hidden_agents_leave_the_reward_normalisation():
    # 15 agents, 5 hidden: N becomes 10 and a hidden agent's huge count does not dilute the leader
    vis = jnp.arange(N) >= 5
    q = jnp.zeros(N, jnp.int32).at[7].set(3).at[8].set(1).at[0].set(100)  # agent 0 hidden
    ratio_l = 3 / 4
    e = np.exp(np.array([3.0, 1.0] + [0.0] * 8))
    soft_l = e[0] / e.sum()
    expect = 10 * 0.5 * (ratio_l + soft_l) - 1
    assert float(R.mli_reward(q, vis, 7, 1.0, 1.0, P)) == pytest.approx(expect, rel=1e-5)
    np.testing.assert_allclose(np.asarray(R.interaction_ratio(jnp.zeros(N, jnp.int32), vis))[5:], 0.1, rtol=1e-6)
    assert float(R.interaction_ratio(jnp.zeros(N, jnp.int32), vis)[0]) == 0.0
    # a hidden leader has Q_L = 0: the bottom, -1
    assert float(R.mli_reward(q, vis, 0, 1.0, 1.0, P)) == pytest.approx(-1.0)


def test_leader_distance_and_total_reward():
    assert float(R.leader_distance_penalty(jnp.array([3.0, 0.0]), jnp.array([0.0, 4.0]))) == pytest.approx(5.0)
    assert float(R.total_reward(2.0, 5.0, 0.8, P)) == pytest.approx(2 * 2.0 - 0.05 * 5.0 - 0.05 * 0.8)
