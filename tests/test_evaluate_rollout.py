"""isli.evaluate.rollout: episodes of a prober agree with stepping the env by hand, chunking changes none of
them, an action repeat holds each action and a disconnection hides the chosen agents.

Sizes are tiny (N = 6, 2 speeds, 2 episodes of EPISODE_STEPS steps), so the few rollout programs compile once.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from eval_fixtures import EPISODE_STEPS
from isli import env as isli_env
from isli.evaluate.rollout import episode_keys, evaluate_policy
from isli.probers.policy import scripted_policy
from isli.probers.program import episode_streams

K = EPISODE_STEPS  # steps per test episode
N = 6


def env_params(**kw):
    return isli_env.make_params({"num_agents": N, "max_steps": K, **kw})


def test_rollout_agrees_with_stepping_the_env_by_hand():
    params = env_params()
    policy = scripted_policy("random", params)
    key = jax.random.PRNGKey(3)
    out = evaluate_policy(policy, None, params, [0.3, 0.45], 2, key, batch_size=4)
    assert out.counts.shape == (1, 2, 2, K, N) and out.proportions.shape == (1, 2, 2, K, N)
    step, reset = jax.jit(isli_env.step_env), jax.jit(isli_env.reset)
    for vi, v in enumerate([0.3, 0.45]):
        for e in range(2):
            k_reset, _, k_env, k_pol = episode_streams(episode_keys(key, [e])[0])
            p = params.replace(v_max=jnp.float32(v))
            obs, state = reset(k_reset, p)
            assert int(state.leader) == out.leader[0, vi, e]
            ret = 0.0
            for t in range(8):
                action = jax.random.randint(jax.random.fold_in(k_pol, t), (2,), 0, isli_env.NUM_ACTIONS, jnp.int32)
                obs, state, reward, done, _ = step(jax.random.fold_in(k_env, t), state, action, p)
                ret += float(reward)
                np.testing.assert_array_equal(np.asarray(state.q), out.counts[0, vi, e, t])
                np.testing.assert_array_equal(np.asarray(obs.node_mask[:-1]), out.visible[0, vi, e, t])
                np.testing.assert_array_equal(np.asarray(action), out.actions[0, vi, e, t])
                assert not bool(done)
    # the same swarm for every speed index of an episode, different swarms for different episodes
    assert out.leader[0, 0, 0] == out.leader[0, 1, 0]


def test_chunking_does_not_change_episodes():
    params = env_params()
    policy = scripted_policy("random", params)
    key = jax.random.PRNGKey(5)
    whole = evaluate_policy(policy, None, params, [0.3], 4, key, batch_size=4)
    parts = [evaluate_policy(policy, None, params, [0.3], 2, key, first_episode=f, batch_size=4) for f in (0, 2)]
    np.testing.assert_array_equal(whole.counts, np.concatenate([p.counts for p in parts], axis=2))
    np.testing.assert_allclose(whole.returns, np.concatenate([p.returns for p in parts], axis=2), rtol=1e-6)


def test_action_repeat_holds_each_action_and_disconnection_hides_the_chosen_agents():
    params = env_params()
    policy = scripted_policy("random", params)
    hide = 9  # env step index from which the agents vanish
    out = evaluate_policy(policy, None, params, [0.3], 4, jax.random.PRNGKey(1), batch_size=4, action_repeat=4,
                          hide_step=hide, hide_followers=2)
    acts = out.actions[0, 0]  # (E, K, 2)
    blocks = acts.reshape(4, K // 4, 4, 2)
    assert (blocks == blocks[:, :, :1]).all(), "an action changed inside its 4-step hold"
    assert (blocks[:, 1:, 0] != blocks[:, :-1, 0]).any(axis=-1).all(), "actions never change between holds"
    hidden = out.hidden[0, 0]  # (E, N)
    assert (hidden.sum(-1) == 2).all()
    assert not hidden[np.arange(4), out.leader[0, 0]].any(), "the leader was hidden"
    vis = out.visible[0, 0]  # (E, K, N); row r is env step r + 1
    before, after = vis[:, : hide - 1], vis[:, hide - 1:]
    assert before.all(), "someone vanished before the hiding step"
    np.testing.assert_array_equal(after, np.broadcast_to(~hidden[:, None, :], after.shape))
    assert len({tuple(np.flatnonzero(h)) for h in hidden}) > 1, "the hidden followers are not drawn per episode"


def test_disconnection_recovery_time_definition():
    from isli.estimator.batch import recovery_times

    # the agents vanish from row 3 on (env step 4); row 2 holds the posterior just before
    p = np.array([[0.2, 0.93, 0.95, 0.40, 0.60, 0.95, 0.97],   # dips at the hiding, back above 0.9 two rows later
                  [0.2, 0.50, 0.60, 0.70, 0.30, 0.20, 0.10],   # 0.6 before; falls under it and never comes back
                  [0.2, 0.50, 0.95, 0.96, 0.97, 0.98, 0.99]])  # never below: recovery 0
    before, low, rec = recovery_times(p, np.array([7, 7, 7]), hide_row=3, dt=0.5)
    np.testing.assert_allclose(before, [0.95, 0.6, 0.95])
    np.testing.assert_allclose(low, [0.40, 0.1, 0.96])
    assert rec[0] == pytest.approx(1.0) and np.isinf(rec[1]) and rec[2] == 0.0
    _, _, short = recovery_times(p, np.array([3, 3, 3]), hide_row=3, dt=0.5)
    assert np.isnan(short).all()  # the episodes ended before the hiding
