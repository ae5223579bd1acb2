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
from isli.probers.scripted import intercept_time
from test_probers_scripted import _obs

SET_A = {"r_p": 0.3, "push_cap": None}
EPISODES = 32


def _oracle_run(kind, contact, n=19, **options):
    params = isli_env.make_params({"num_agents": n, **contact})
    policy = scripted_policy(kind, params, **options)
    return evaluate_policy(policy, None, params, [0.3], EPISODES, jax.random.PRNGKey(11), batch_size=EPISODES)


BOID = {"leader_rule": "boid"}


@pytest.mark.parametrize("kind, leader", [("oracle_intercept", {}), ("oracle_pursuit", BOID), ("oracle_station", BOID)])
def test_at_set_c_an_oracle_names_the_leader(kind, leader):
    # the paper's leader law (the default) steers at v_max toward its goal and overshoots it, so only the oracle that
    # leads it keeps up (N = 19, v 0.3, 64 episodes: intercept 98.4%, station 87.5%, pursuit 84.4%); the boid leader
    # turns and is caught by all three (100%)
    q, lead = final_counts(_oracle_run(kind, leader))
    assert leader_share(q, lead).mean() >= 0.8
    assert argmax_correct(q, lead).mean() >= 0.95


def test_under_the_papers_push_the_oracle_share_stays_at_or_below_one_half():
    q, lead = final_counts(_oracle_run("oracle_pursuit", SET_A))
    share = leader_share(q, lead).mean()
    assert 0.0 < share <= 0.5  # it does touch the leader, but the 1/d recoil throws it off


def test_the_motion_chaser_now_targets_the_leader():
    # its cue, the smallest nearest-neighbour distance, is the boid leader's (the followers crowd it); the paper's
    # leader runs ahead of them instead (motion chaser 0% at N = 19, v 0.3). It locked onto its first pick under
    # the old 20% switching margin (0.14 share, 19% argmax here)
    q, lead = final_counts(_oracle_run("motion_chaser", BOID))
    assert leader_share(q, lead).mean() >= 0.5 and argmax_correct(q, lead).mean() >= 0.6
    q, lead = final_counts(_oracle_run("motion_chaser", BOID, switch_ratio=0.8))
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


def test_intercept_time_by_hand():
    s, h = 0.3, 20.0
    # closing at 0.4 m/s from 3 m: 3 - 0.4 t = 0.3 t -> t = 3 / 0.7 (the other root, 30 s, is later)
    assert float(intercept_time(jnp.array([3.0, 0.0]), jnp.array([-0.4, 0.0]), s, h)) == pytest.approx(3 / 0.7, rel=1e-5)
    assert float(intercept_time(jnp.array([3.0, 0.0]), jnp.zeros(2), s, h)) == pytest.approx(10.0, rel=1e-5)  # still
    # equal speeds, head on: 3 - 0.3 t = 0.3 t -> 5 s (the quadratic's t^2 term vanishes)
    assert float(intercept_time(jnp.array([3.0, 0.0]), jnp.array([-0.3, 0.0]), s, h)) == pytest.approx(5.0, rel=1e-5)
    # faster and moving away, or equal speed across the line of sight: never caught -> the horizon
    assert float(intercept_time(jnp.array([3.0, 0.0]), jnp.array([0.5, 0.0]), s, h)) == h
    assert float(intercept_time(jnp.array([0.0, 4.0]), jnp.array([0.3, 0.0]), s, h)) == h
    assert float(intercept_time(jnp.array([30.0, 0.0]), jnp.zeros(2), s, h)) == h  # 100 s away: past the horizon


def test_the_intercepting_oracle_leads_a_far_leader_and_keeps_station_near_it():
    params = isli_env.make_params({"num_agents": 3})
    key = jax.random.split(jax.random.PRNGKey(0), 1)
    oracle = scripted_policy("oracle_intercept", params)
    leader = jnp.array([0])
    far = _obs(np.array([[4.0, 0.0], [5.0, 1.0], [5.0, -1.0]]), [True] * 3)
    # the flock moves along +y at 0.3 m/s (swarm direction 0.5 pi, centroid speed 0.3): never caught at equal
    # speed across the line of sight, so it aims the horizon ahead, at (4, 0) + 20 s x (0, 0.3) = (4, 6) m:
    # 0.3 m/s x (4, 6) / |(4, 6)| = (0.166, 0.250) m/s -> 3 and 5 steps of 0.05 m/s above the zero action 6
    far = far.replace(globals=far.globals.at[0, 2].set(0.5).at[0, 3].set(0.3))
    _, action = oracle.act(None, oracle.init_carry(1), far, jnp.ones(1, bool), key, leader)
    assert action.tolist() == [[9, 11]]
    pursuit = scripted_policy("oracle_pursuit", params)
    _, chase = pursuit.act(None, pursuit.init_carry(1), far, jnp.ones(1, bool), key, leader)
    assert chase.tolist() == [[12, 6]]  # the pursuit oracle heads at where the leader is
    near = far.replace(nodes=far.nodes.at[0, 0].set(jnp.array([0.01, 0.0])))  # leader 0.1 m ahead: within 1 m
    _, action = oracle.act(None, oracle.init_carry(1), near, jnp.ones(1, bool), key, leader)
    assert action.tolist() == [[8, 6]]  # oracle_station's action at the same offset (test_oracle_actions_by_hand)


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
