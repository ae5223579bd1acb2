"""Oracle probers, the identifiability measures (isli.evaluate.identifiability) and what set C allows.

The bounds below are the issue's: at set C (N = 19, v = 0.3) an oracle's leader share >= 0.8 and its
argmax-q accuracy >= 95%; under the paper's push (set A) its share <= 0.5. 32 episodes each (100 s).
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from isli import env as isli_env
from isli.estimator.metrics import argmax_correct, leader_share
from isli.evaluate.identifiability import cohens_d, contact_fraction, final_counts
from isli.evaluate.rollout import evaluate_policy
from isli.probers.policy import scripted_policy
from test_baselines import _obs

SET_A = {"r_p": 0.3, "push_cap": None}
EPISODES = 32


def _oracle_run(kind, contact, n=19, **options):
    params = isli_env.make_params({"num_agents": n, **contact})
    policy = scripted_policy(kind, params, **options)
    return evaluate_policy(policy, None, params, [0.3], EPISODES, jax.random.PRNGKey(11), batch_size=EPISODES)


@pytest.mark.parametrize("kind", ["oracle_pursuit", "oracle_station"])
def test_at_set_c_an_oracle_names_the_leader(kind):
    q, lead = final_counts(_oracle_run(kind, {}))
    assert leader_share(q, lead).mean() >= 0.8
    assert argmax_correct(q, lead).mean() >= 0.95


def test_under_the_papers_push_the_oracle_share_stays_at_or_below_one_half():
    q, lead = final_counts(_oracle_run("oracle_pursuit", SET_A))
    share = leader_share(q, lead).mean()
    assert 0.0 < share <= 0.5  # it does touch the leader, but the 1/d recoil throws it off


def test_the_motion_chaser_now_targets_the_leader():
    # it locked onto its first pick under the old 20% switching margin (0.14 share, 19% argmax here)
    q, lead = final_counts(_oracle_run("motion_chaser", {}))
    assert leader_share(q, lead).mean() >= 0.5 and argmax_correct(q, lead).mean() >= 0.6
    q, lead = final_counts(_oracle_run("motion_chaser", {}, switch_ratio=0.8))
    assert leader_share(q, lead).mean() < 0.35  # the old margin, kept reachable, still fails


def test_an_oracle_aimed_at_a_follower_touches_that_follower():
    r = _oracle_run("oracle_station", {}, n=6, aim_follower=True)
    q, lead = final_counts(r)
    follower = (lead + 1) % 6
    assert (q.argmax(-1) == follower).mean() >= 0.9 and leader_share(q, lead).mean() < 0.2


def test_oracle_actions_by_hand():
    params = isli_env.make_params({"num_agents": 3})  # r_p 0.15: the station point is 0.09 m short of the target
    key = jax.random.split(jax.random.PRNGKey(0), 1)
    rel = np.array([[2.0, 0.0], [0.0, 2.0], [0.0, -0.5]])
    leader = jnp.array([1])
    pursuit = scripted_policy("oracle_pursuit", params)
    _, action = pursuit.act(None, pursuit.init_carry(1), _obs(rel, [True] * 3), jnp.ones(1, bool), key, leader)
    assert action.tolist() == [[6, 12]]  # full speed (+0.3 m/s) along +y, toward agent 1
    station = scripted_policy("oracle_station", params)
    near = np.array([[2.0, 0.0], [0.1, 0.0], [0.0, -0.5]])  # leader 0.1 m ahead: error 0.01 m, v = 10/s x 0.01
    _, action = station.act(None, station.init_carry(1), _obs(near, [True] * 3), jnp.ones(1, bool), key, leader)
    assert action.tolist() == [[8, 6]]  # 0.1 m/s forward = 2 steps of 0.05 above the zero action 6
    _, action = station.act(None, station.init_carry(1), _obs(rel, [True] * 3), jnp.ones(1, bool), key,
                            jnp.array([2]))
    assert action.tolist() == [[6, 0]]  # 0.41 m off: saturated at -0.3 m/s along y
    with pytest.raises(ValueError, match="reads the true leader"):
        pursuit.act(None, pursuit.init_carry(1), _obs(rel, [True] * 3), jnp.ones(1, bool), key)


def test_share_argmax_and_effect_size_by_hand():
    q = np.array([[0, 0, 0], [1, 3, 0], [2, 2, 0], [5, 1, 1]], float)
    lead = np.array([0, 1, 0, 1])
    np.testing.assert_allclose(leader_share(q, lead), [0.0, 0.75, 0.5, 1 / 7])
    np.testing.assert_allclose(argmax_correct(q, lead), [0.0, 1.0, 0.5, 0.0])
    # d = (2 - 0) / pooled sd; both samples have variance 1 -> d = 2
    assert cohens_d([1.0, 2.0, 3.0], [-1.0, 0.0, 1.0]) == pytest.approx(2.0)
    assert np.isnan(cohens_d([1.0], [0.0, 1.0]))


def test_contact_fraction_counts_live_steps_with_a_touch():
    class R:  # the two fields contact_fraction reads, one seed, one speed, one episode of 4 steps
        counts = np.array([0, 1, 1, 3])[None, None, None, :, None]  # cumulative: touches at steps 1 and 3
        alive = np.array([True, True, True, False])[None, None, None, :]
    assert contact_fraction(R)[0] == pytest.approx(1 / 3)  # step 3 is after the episode ended
