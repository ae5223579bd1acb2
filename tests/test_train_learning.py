"""The learning test: a short PPO run must beat a random prober on the same evaluation seeds.

It trains two DS probers (vmapped seeds) at N=6, set A, for 300k env steps (about a minute on 2 cores) and
compares their mean per-step reward, acting on their argmax action as the evaluation's learned prober does
(`eval.baselines.greedy`), with uniform random actions over the same 32 episodes. The argmax, because the
sampled policy still carries 4-5 nats of entropy after 300k steps and how much of the skill it shows depends on
the host's numerics. Whether a given seed has learned by 300k steps depends on them too, so the test asks it of
the better seed. Measured on two 2-core hosts:
  - "Intel(R) Xeon(R) Processor @ 2.00GHz", AVX-512 (2026-12-17): random -0.111 per step, the two seeds on their
    argmax -0.023 and -0.033 (sampled: -0.173 and -0.136), the untrained network on its argmax -0.165;
  - "AMD EPYC", AVX2 (2026-12-18, commit 0ef5671): random -0.111, the two seeds -0.061 and -0.112 (the second no
    better than random, though its own training reward rose from -0.102 to +0.055 over the run), and with four
    vmapped seeds -0.014, -0.107, -0.056 and -0.108. Every seed ended closer to the leader than random actions
    (2.15-2.89 m against 2.98 m).
The test asks the better seed for a margin of 0.03 per step over random, and the seeds' mean for a smaller
distance to the leader. With learning broken (ppo.lr=1e-9; ppo.lr=0 is refused) the network stays at its
initialisation and both checks fail: the better seed -0.094 per step against random's -0.111, 3.07 m from the
leader against 2.98 m (AMD EPYC host).
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import pytest

from conftest import compose_typed
from isli import env as isli_env
from isli.probers.policy import learned_policy
from isli.train.ppo import make_train
from isli.train.setup import seed_keys

MARGIN = 0.03  # per-step reward the trained prober must gain over random
EVAL_EPISODES = 32
OVERRIDES = [  # the plain paper PPO in set A at N = 6, as measured when written (the former cpu preset, no aids)
    "+arch=ds", "preset=cpu_n6", "num_seeds=2", "logger=none", "progress=false", "env.num_agents=6", "env.max_steps=400",
    "ppo.num_envs=32", "ppo.num_steps=64", "ppo.total_timesteps=300000", "ppo.lr=1e-3",
    # the boid leader of those measurements: under the paper's leader law (the default env since) the same run gains
    # 0.027 per step over random (-0.075 against -0.102, 2026-12-17, same host), inside this test's noise margin
    "env.leader_rule=boid",
]


def rollout(setup, params, key, random_actions: bool):
    """Mean per-step reward and prober-leader distance over EVAL_EPISODES full episodes, on the network's argmax
    action (or uniform random actions)."""
    steps = setup.env_params.max_steps
    greedy = learned_policy(setup.net, setup.env_params, greedy=True)  # the evaluation's learned prober
    k_reset, k_run = jax.random.split(key)
    obs, state = jax.vmap(isli_env.reset, in_axes=(0, None))(jax.random.split(k_reset, EVAL_EPISODES), setup.env_params)
    carry = setup.net.initialize_carry(EVAL_EPISODES)
    reset = jnp.ones((EVAL_EPISODES,), bool)

    def body(loop, key_t):
        obs, state, carry, reset = loop
        k_act, k_env = jax.random.split(key_t)
        carry, action = greedy.act(params, carry, obs, reset, jax.random.split(k_act, EVAL_EPISODES))
        if random_actions:
            action = jax.random.randint(k_act, action.shape, 0, isli_env.NUM_ACTIONS)
        step = jax.vmap(isli_env.step, in_axes=(0, 0, 0, None))
        obs, state, reward, done, info = step(jax.random.split(k_env, EVAL_EPISODES), state, action, setup.env_params)
        return (obs, state, carry, done), (reward, info["r_ld"])

    _, (reward, r_ld) = jax.lax.scan(body, (obs, state, carry, reset), jax.random.split(k_run, steps))
    return float(reward.mean()), float(r_ld.mean())


@pytest.mark.slow
def test_a_short_training_beats_a_random_prober():
    cfg = compose_typed(OVERRIDES)
    setup, init, chunk = make_train(cfg)
    runners, _ = chunk(init(seed_keys(0, 2)), setup.num_updates)
    key = jax.random.PRNGKey(1234)  # the same evaluation episodes for both probers
    # two seeds: one seed's outcome after 300k steps moves with float-level changes (XLA's fusions on the host's
    # vector width), by more than the margin; the better of two has learned on every host measured
    trained = [rollout(setup, jax.tree_util.tree_map(lambda x: x[s], runners.train_state.params), key, False)
               for s in range(2)]
    best_reward = max(reward for reward, _ in trained)
    trained_dist = sum(dist for _, dist in trained) / 2
    params = jax.tree_util.tree_map(lambda x: x[0], runners.train_state.params)
    random_reward, random_dist = rollout(setup, params, key, random_actions=True)
    print(f"trained {[round(r, 4) for r, _ in trained]}/step at {trained_dist:.2f} m; "
          f"random {random_reward:.4f}/step at {random_dist:.2f} m")
    assert best_reward > random_reward + MARGIN
    assert trained_dist < random_dist
