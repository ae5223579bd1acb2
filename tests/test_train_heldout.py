"""The held-out identification probe of a training run (isli/train/heldout.py): scored as the evaluation
scores (greedy actions, argmax q at each episode's first end), logged without touching what is learned."""
from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from conftest import compose_train, compose_typed
from eval_fixtures import initial_params
from isli import env as isli_env
from isli.probers.registry import make_policy
from isli.runs.record import RunRecord
from isli.train.heldout import HELDOUT_KEY, make_heldout, probe_due, scores_at_end
from isli.train.job import run_training
from isli.train.setup import make_setup, seed_keys


def test_a_probe_is_due_when_a_chunk_crosses_a_multiple_or_training_ends():
    assert [probe_due(done, 2, 4, 10) for done in (2, 4, 6, 8, 10)] == [False, True, False, True, True]
    assert probe_due(5, 3, 4, 10) and not probe_due(7, 2, 4, 10)  # chunk 2..5 holds update 4; 5..7 holds none
    assert not any(probe_due(done, 2, 0, 10) for done in (2, 4, 10))  # 0: off


def test_each_episode_is_scored_on_its_final_counts():
    """Hand-worked: (S=1, B=3, K=2, N=3) counts, frozen after each episode's end; the leaders 0, 1 and 2."""
    from types import SimpleNamespace

    counts = jnp.array([[[[1, 0, 0], [3, 1, 0]], [[2, 1, 0], [2, 2, 0]], [[0, 0, 0], [0, 0, 0]]]], jnp.int32)
    batch = SimpleNamespace(counts=counts, leader=jnp.array([[0, 1, 2]], jnp.int32))
    scores = jax.device_get(scores_at_end(batch))
    # argmax q: 1 (leader alone at the max), 1/2 (tied with one other), 0 (no interaction); shares 3/4, 1/2, 0
    np.testing.assert_allclose(scores["heldout_argmax_q"], [(1 + 0.5 + 0) / 3], rtol=1e-6)
    np.testing.assert_allclose(scores["heldout_leader_share"], [(0.75 + 0.5 + 0) / 3], rtol=1e-6)


def _stepper(setup, env_params):
    """The greedy learned prober and one jitted step of it and the env, compiled once for every seed's parameters."""
    policy = make_policy("learned", env_params, net=setup.net, greedy=True)

    @jax.jit
    def step(params, keys, carry, obs, state, first, k):
        step_keys = jax.vmap(lambda e: jax.random.fold_in(e, k))(keys)
        carry, action = policy.act(params, carry, obs, first, step_keys)
        return (carry, *jax.vmap(isli_env.step_env, in_axes=(0, 0, 0, None))(step_keys, state, action, env_params))

    return policy, step


RESET_ALL = jax.jit(jax.vmap(isli_env.reset, in_axes=(0, None)))


def _by_hand(stepper, params, keys, env_params):
    """The probe's score, step by step from Python: greedy actions, each episode scored at its first end."""
    policy, step = stepper
    obs, state = RESET_ALL(keys, env_params)
    carry, first = policy.init_carry(len(keys)), jnp.ones((len(keys),), bool)
    hit, share = np.zeros(len(keys)), np.zeros(len(keys))
    ended = np.zeros(len(keys), bool)
    for k in range(int(env_params.max_steps)):
        carry, obs, state, _, done, info = step(params, keys, carry, obs, state, first, k)
        first = jnp.zeros_like(first)
        for e in np.flatnonzero(np.asarray(done) & ~ended):
            hit[e], share[e] = float(info["argmax_correct"][e]), float(info["leader_share"][e])
        ended |= np.asarray(done)
    return hit.mean(), share.mean()


def test_the_probe_scores_what_a_step_by_step_rollout_scores(tmp_path):
    cfg = compose_typed(["+arch=ds", "preset=smoke", "logger=none", f"output_root={tmp_path}", "env.max_steps=32",
                         "env.r_p=0.6", "env.prober_dist_min=0.3", "env.prober_dist_max=0.5"])  # contact happens
    setup = make_setup(cfg)
    keys = jax.random.split(jax.random.fold_in(jax.random.PRNGKey(0), HELDOUT_KEY), 6)
    env_params = setup.env_params.replace(num_agents=4, v_max=0.3, hide_mask=None)
    # two seeds' initial networks: the claim holds for any parameters, so none are trained
    obs, _ = RESET_ALL(keys, env_params)
    seeds_params = initial_params(setup.net, seed_keys(0, 2), obs)
    scores = jax.device_get(make_heldout(setup, 0, 4, 0.3, 6)(seeds_params))
    stepper = _stepper(setup, env_params)
    for s in range(2):
        params = jax.tree_util.tree_map(lambda x: x[s], seeds_params)
        hit, share = _by_hand(stepper, params, keys, env_params)
        # float32 sums of tie shares (1/3 of a hit) against numpy's float64 mean: equal to the last bit or two
        np.testing.assert_allclose(scores["heldout_argmax_q"][s], hit, rtol=1e-6)
        np.testing.assert_allclose(scores["heldout_leader_share"][s], share, rtol=1e-6)
    assert np.any(scores["heldout_leader_share"] > 0)  # the check above is not all zeros


def test_a_run_with_the_probe_logs_it_and_learns_exactly_what_it_learns_without(tmp_path):
    base = ["+arch=ds", "preset=smoke", "logger=none", "progress=false"]
    plain = run_training(compose_train([*base, f"output_root={tmp_path / 'plain'}"]))
    probed = run_training(compose_train([*base, f"output_root={tmp_path / 'probed'}", "train.heldout_every_updates=2",
                                         "train.heldout_episodes=3", "train.heldout_num_agents=5"]))
    assert plain["run_id"] == probed["run_id"]  # the probe is not part of the run's identity
    a = RunRecord(Path(tmp_path / "plain" / "runs" / plain["run_id"])).read_metrics()
    b = RunRecord(Path(tmp_path / "probed" / "runs" / probed["run_id"])).read_metrics()
    for col in ("loss_total", "loss_value", "entropy", "reward", "episode_return"):
        np.testing.assert_array_equal(a[col].to_numpy(), b[col].to_numpy())
    probes = b.dropna(subset=["heldout_argmax_q"])
    assert sorted(probes["update"].unique()) == [1, 3]  # smoke: 4 updates in chunks of 2
    assert probes["heldout_argmax_q"].between(0, 1).all() and probes["heldout_leader_share"].between(0, 1).all()
    assert (probes["heldout_s"] > 0).all() and "heldout_argmax_q" not in a.columns
