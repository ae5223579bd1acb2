"""The reference probers: they run through the same rollout and estimator, the passive ghost measures
chance, the sweep visits agents in turn, and the motion classifier is scored on held-out episodes only."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from behaviour_pin import check_pinned
from conftest import compose_eval
from eval_fixtures import EPISODE_STEPS
from isli import env as isli_env
from isli.probers.motion import MotionClassifier, motion_features
from isli.probers.registry import make_policy, rollout_prober
from isli.evaluate.config import register_eval_configs, typed_eval
from isli.env.types import Graph
from isli.evaluate.rollout import evaluate_policy
from isli.probers.policy import Policy, scripted_policy

register_eval_configs()



N = 6
SMALL = (f"eval.env.max_steps={EPISODE_STEPS}", "eval.num_agents=[6]", "eval.v_max=[0.3]", "eval.episodes=4",
         "eval.estimator.fit_num_agents=[6]",
         "eval.estimator.fit_episodes=4", "progress=false")


def test_every_baseline_runs_through_the_same_estimator(trained):
    from isli.evaluate.source import load_source, resolve_run
    from isli.evaluate.cli import run_evaluation
    from isli.evaluate.loop import SPLIT_TEST, Evaluation
    from isli.runs.record import RunRecord

    root, run_path = trained
    cfg = compose_eval(["+experiment=baselines", f"run={run_path.name}", f"output_root={root}", *SMALL,
                        "eval.env_settings=[isli,sensing_radius]"])
    summary = run_evaluation(cfg, log=lambda *_: None)
    assert summary["status"] == "completed" and summary["experiment"] == "baselines"
    record = RunRecord(root / "evals" / summary["run_id"])
    episodes = record.read_table("episodes.parquet")
    probers = ["learned", "oracle_station", "oracle_pursuit", "oracle_intercept", "random", "passive",
               "motion_classifier", "scripted_sweep", "motion_chaser"]
    counts = episodes.groupby(["prober", "env_setting", "seed"]).size()
    for prober in probers:
        for setting in ("isli", "sensing_radius"):
            seeds = [0, 1] if prober == "learned" else [0]
            assert [counts[(prober, setting, s)] for s in seeds] == [4] * len(seeds), (prober, setting)
    # the same episodes for every prober: the same leaders
    leaders = episodes[episodes["seed"] == 0].pivot_table(index=["env_setting", "episode"], columns="prober",
                                                           values="leader")
    assert (leaders.nunique(axis=1) == 1).all()
    passive = episodes[episodes["prober"] == "passive"]
    np.testing.assert_allclose(passive["confidence"], 1.0 / N)  # no interaction: a uniform posterior
    assert (passive["leader_share"] == 0).all()
    assert (episodes["prediction"].between(0, N - 1)).all()
    table = record.read_table("accuracy.parquet")
    assert set(table["prober"]) == set(probers) and {"ci_low", "ci_high", "chance"} <= set(table.columns)
    assert [c["prober"] for c in summary["conditions"]][:len(probers)] == probers
    assert list(record.path.glob("likelihood-random-isli-ar1-seed0.npz"))
    keys = ["prober", "env_setting", "seed", "episode"]
    pinned = episodes.sort_values(keys)
    check_pinned("smoke_baselines", {  # every prober's episodes and table as before the package move
        **{f"episodes.{c}": pinned[c] for c in ("leader", "prediction", "confidence", "leader_share", "episode_return",
                                                 "confidence_recursive")},
        **{f"accuracy.{c}": table.sort_values(["prober", "env_setting"])[c] for c in ("accuracy", "ci_low", "ci_high")}})
    assert list(record.path.glob("likelihood-scripted_sweep-sensing_radius-ar1-seed0.npz"))

    # the motion classifier was trained on calibration episodes, never on the test episodes
    source = load_source(resolve_run(run_path.name, root))
    evaluation = Evaluation(source, typed_eval(cfg.eval), RunRecord(root / "scratch"), log=lambda *_: None)
    mc = evaluation.motion_classifier("isli", 1)
    ro, *_ = evaluation.rollouts("passive", "isli", N, [0.3], 4, SPLIT_TEST, 1, observed=True)
    test_ids = evaluation._ids(SPLIT_TEST, N, ro)
    assert mc.train_ids and not mc.train_ids.intersection(test_ids)
    calib = sorted(mc.train_ids)[:2]
    f, ok = evaluation._motion(ro)
    with pytest.raises(ValueError, match="held-out"):
        mc.predict(f[:2], ok[:2], calib)


def test_passive_prober_never_interacts_and_scores_chance(trained):
    from isli.estimator.batch import posterior_to_end
    from isli.estimator.kde import KDELikelihood
    from isli.estimator.posterior import identify

    params = isli_env.make_params({"num_agents": N, "max_steps": EPISODE_STEPS})
    policy = make_policy("passive", params)
    out = evaluate_policy(policy, None, params, [0.3], 160, jax.random.PRNGKey(11), batch_size=4)
    assert (out.counts == 0).all(), "the ghost touched an agent"
    flat = KDELikelihood.from_table(np.zeros(1), np.array([0.0, 1.0]), np.zeros((1, 2)), EPISODE_STEPS)
    prop = out.proportions[0, 0]
    post = posterior_to_end(flat, prop, out.visible[0, 0], out.length[0, 0], mode="recursive")
    np.testing.assert_allclose(post, 1.0 / N)
    pred = identify(post).prediction
    acc = float(np.mean(pred == out.leader[0, 0]))
    sigma = np.sqrt((1 / N) * (1 - 1 / N) / 160)
    assert abs(acc - 1 / N) < 3 * sigma, acc  # chance, within 3 standard errors


def _obs(rel, visible):
    """A Graph with agents at prober-frame positions rel (N, 2) m (NRP scale 10 m)."""
    n = rel.shape[0]
    nodes = jnp.concatenate([jnp.asarray(rel) / 10.0, jnp.zeros((1, 2))])
    mask = jnp.concatenate([jnp.asarray(visible), jnp.ones(1, bool)])
    return Graph(nodes=nodes[None], node_mask=mask[None], edges=jnp.ones((1, n + 1, n + 1)),
                 globals=jnp.zeros((1, 8)), k=jnp.zeros((1,)))


def test_scripted_sweep_visits_the_visible_agents_in_turn():
    params = isli_env.make_params({"num_agents": 3})
    policy = make_policy("scripted_sweep", params, sweep_dwell_s=1.0)  # 20 policy steps per agent at most
    rel = np.array([[2.0, 0.0], [0.0, 2.0], [-2.0, 0.0]])
    key = jax.random.split(jax.random.PRNGKey(0), 1)
    carry = policy.init_carry(1)
    carry, action = policy.act(None, carry, _obs(rel, [True, True, True]), jnp.ones(1, bool), key)
    assert int(carry[0][0]) == 0 and action.tolist() == [[12, 6]]  # full speed toward agent 0 (+x)
    near = rel.copy()
    near[0] = [0.1, 0.0]  # agent 0 touched: on to agent 1
    carry, action = policy.act(None, carry, _obs(near, [True, True, True]), jnp.zeros(1, bool), key)
    assert int(carry[0][0]) == 1 and action.tolist() == [[6, 12]]
    carry, action = policy.act(None, carry, _obs(rel, [True, False, True]), jnp.zeros(1, bool), key)
    assert int(carry[0][0]) == 2 and action.tolist() == [[0, 6]]  # agent 1 vanished: skipped
    for _ in range(21):  # dwell time (20 policy steps) over: back to the first visible agent
        carry, _ = policy.act(None, carry, _obs(rel, [True, True, True]), jnp.zeros(1, bool), key)
    assert int(carry[0][0]) == 0


def test_motion_chaser_drives_to_the_smallest_mean_nearest_neighbour_distance():
    params = isli_env.make_params({"num_agents": 3})
    key = jax.random.split(jax.random.PRNGKey(0), 1)
    # frame 1: agents 0 and 1 are 0.5 m apart, agent 2 is 1.5 m from agent 1 (NN: 0.5, 0.5, 1.5)
    frame1 = np.array([[0.0, 2.0], [0.5, 2.0], [2.0, 2.0]])
    # frame 2: agents 1 and 2 are 0.2 m apart, agent 0 is 2.8 m away (NN: 2.8, 0.2, 0.2)
    frame2 = np.array([[3.0, 2.0], [0.0, 2.0], [0.2, 2.0]])
    everyone = [True, True, True]
    # means after both frames: agent 0 1.65, agent 1 0.35, agent 2 0.85
    for ratio, target_after in ((0.8, 1), (0.1, 0)):
        policy = scripted_policy("motion_chaser", params, switch_ratio=ratio)
        carry = policy.init_carry(1, 3)
        carry, action = policy.act(None, carry, _obs(frame1, everyone), jnp.ones(1, bool), key)
        assert int(carry[0][0]) == 0 and action.tolist() == [[6, 12]]  # tie 0/1: the lower index, +y at full speed
        carry, action = policy.act(None, carry, _obs(frame2, everyone), jnp.zeros(1, bool), key)
        np.testing.assert_allclose(np.asarray(carry[1][0] / carry[2][0]), [1.65, 0.35, 0.85], rtol=1e-5)
        assert int(carry[0][0]) == target_after  # 0.35 < 0.8 x 1.65 switches; below 0.1 x 1.65 it would not
    carry, action = policy.act(None, carry, _obs(frame2, [False, True, True]), jnp.zeros(1, bool), key)
    assert int(carry[0][0]) == 1 and action.tolist() == [[6, 12]]  # its target vanished: the best visible one
    with pytest.raises(ValueError, match="num_agents"):
        policy.init_carry(1)


def test_passive_follower_keeps_its_standoff():
    params = isli_env.make_params({"num_agents": 2})
    policy = make_policy("passive", params, passive_standoff=1.0)
    key = jax.random.split(jax.random.PRNGKey(0), 1)
    far = np.array([[3.0, 0.0], [3.0, 0.2]])
    _, action = policy.act(None, policy.init_carry(1), _obs(far, [True, True]), jnp.ones(1, bool), key)
    assert action.tolist() == [[12, 6]]  # toward the centroid at full speed
    close = np.array([[1.0, 0.0], [1.0, 0.0]])
    _, action = policy.act(None, policy.init_carry(1), _obs(close, [True, True]), jnp.ones(1, bool), key)
    assert action.tolist() == [[6, 6]]  # at the standoff: still
    still = make_policy("passive", params, passive_follow=False)
    _, action = still.act(None, still.init_carry(1), _obs(far, [True, True]), jnp.ones(1, bool), key)
    assert action.tolist() == [[6, 6]]


def _synthetic_swarm(rng, episodes, n=6, k=200, dt=0.05, lead_offset=0.6):
    """Agents moving together along a random heading; the leader is ahead by lead_offset m."""
    heading = rng.uniform(-np.pi, np.pi, episodes)
    u = np.stack([np.cos(heading), np.sin(heading)], -1)  # (E, 2)
    t = np.arange(k) * dt
    base = rng.normal(0, 0.2, (episodes, 1, n, 2)) + 0.3 * t[None, :, None, None] * u[:, None, None, :]
    leaders = rng.integers(0, n, episodes)
    base[np.arange(episodes), :, leaders] += lead_offset * u[:, None, :]
    noise = rng.normal(0, 0.02, (episodes, k, n, 2))
    return base + noise, np.ones((episodes, k, n), bool), np.ones((episodes, k), bool), leaders


def test_motion_classifier_learns_an_obvious_leader_and_refuses_its_training_episodes():
    rng = np.random.default_rng(0)
    obs, vis, alive, lead = _synthetic_swarm(rng, 120)
    feats, ok = motion_features(obs, vis, alive, stride=10)
    assert feats.shape == (120, 6, 8) and ok.all()
    train, test = np.arange(80), np.arange(80, 120)
    mc = MotionClassifier().fit(feats[train], ok[train], lead[train], [("fit", int(e)) for e in train])
    pred, conf, prob = mc.predict(feats[test], ok[test], [("test", int(e)) for e in test])
    assert np.mean(pred == lead[test]) > 0.9
    np.testing.assert_allclose(prob.sum(-1), 1.0)
    assert ((conf >= 1 / 6) & (conf <= 1)).all()
    with pytest.raises(ValueError, match="held-out"):
        mc.predict(feats[:5], ok[:5], [("fit", e) for e in range(5)])
    # an agent never seen has no features and can never be predicted
    vis_some = vis.copy()
    vis_some[:, :, 0] = False
    f2, ok2 = motion_features(obs[test], vis_some[test], alive[test])
    assert not ok2[:, 0].any()
    assert (mc.predict(f2, ok2, [("test2", int(e)) for e in test])[0] != 0).all()


def test_unknown_prober_is_refused_with_the_choices():
    params = isli_env.make_params({"num_agents": 3})
    with pytest.raises(ValueError, match="oracle.*allowed.*scripted_sweep"):
        make_policy("oracle", params)
    assert rollout_prober("motion_classifier") == "passive"


def test_every_prober_name_is_a_registered_kind_or_watches_one():
    """names.py lists what an eval config may name without importing JAX; it must match the registry."""
    from isli.probers.names import ORACLES, PROBERS, WATCHES
    from isli.probers.policy import KINDS

    assert set(PROBERS) == set(KINDS) | set(WATCHES)
    assert ORACLES == tuple(k for k, kind in KINDS.items() if kind.oracle)  # the probers the oracle bound takes
    assert all(watched in KINDS and watcher not in KINDS for watcher, watched in WATCHES.items())
    assert [k for k, kind in KINDS.items() if kind.seeded] == ["learned", "learned_head"]  # the trained network's


def test_the_leader_head_prober_keeps_station_on_the_heads_guess():
    """learned_head: the network's leader head (its guess of the leader's offset) drives oracle_station's
    controller; a network without the head is refused in one line."""
    import jax
    import jax.numpy as jnp

    from isli.models import make_actor_critic
    from isli.models.config import ArchConfig, ModelConfig
    from isli.probers.policy import learned_policy
    from isli.probers.scripted import station_velocity, velocity_to_action

    params_env = isli_env.make_params({"num_agents": 4})
    small = dict(d_model=8, n_layers=1, ssm_size=4, hidden=8, gat_heads=2, t2v_dim=2, head_hidden=8, head_layers=1)
    with pytest.raises(ValueError, match="reads the network's leader head"):
        make_policy("learned_head", params_env, net=make_actor_critic(ArchConfig("ds"), ModelConfig(**small)))
    net = make_actor_critic(ArchConfig("ds"), ModelConfig(**small, leader_head=True))
    policy = learned_policy(net, params_env, kind="learned_head")
    # each piece jitted: one compile apiece instead of the network's ops evaluated one by one
    obs, _ = jax.jit(jax.vmap(isli_env.reset, in_axes=(0, None)))(jax.random.split(jax.random.PRNGKey(0), 3),
                                                                  params_env)
    first = jnp.ones((3,), bool)
    seq = jax.tree_util.tree_map(lambda x: x[None], obs)
    params = jax.jit(net.init)(jax.random.PRNGKey(1), net.initialize_carry(3), seq, first[None])
    _, action = jax.jit(policy.act)(params, net.initialize_carry(3), obs, first,
                                    jax.random.split(jax.random.PRNGKey(2), 3))
    (_, _), sown = jax.jit(lambda *a: net.apply(*a, mutable=["intermediates"]))(params, net.initialize_carry(3), seq,
                                                                                first[None])
    guess = sown["intermediates"]["leader_guess"][0][0]
    want = [velocity_to_action(station_velocity(g, 0.6 * policy.r_p, policy.station_gain, policy.prober_v_max),
                               policy.prober_v_max) for g in guess]
    np.testing.assert_array_equal(np.asarray(action), np.asarray(want))


def test_the_greedy_learned_prober_takes_the_argmax_action_and_the_evaluation_defaults_to_it():
    """eval.baselines.greedy (default true): the learned prober acts on the argmax of its logits per axis;
    false samples them as in training (with a random network the two differ)."""
    import jax
    import jax.numpy as jnp

    from isli.evaluate.schema import BaselineConfig
    from isli.models import make_actor_critic
    from isli.models.config import ArchConfig, ModelConfig

    assert BaselineConfig().greedy is True
    params_env = isli_env.make_params({"num_agents": 4})
    small = dict(d_model=8, n_layers=1, ssm_size=4, hidden=8, gat_heads=2, t2v_dim=2, head_hidden=8, head_layers=1)
    net = make_actor_critic(ArchConfig("ds"), ModelConfig(**small))
    # each piece jitted: one compile apiece instead of the network's ops evaluated one by one
    obs, _ = jax.jit(jax.vmap(isli_env.reset, in_axes=(0, None)))(jax.random.split(jax.random.PRNGKey(0), 16),
                                                                  params_env)
    first = jnp.ones((16,), bool)
    seq = jax.tree_util.tree_map(lambda x: x[None], obs)
    params = jax.jit(net.init)(jax.random.PRNGKey(1), net.initialize_carry(16), seq, first[None])
    _, (logits, _) = jax.jit(net.apply)(params, net.initialize_carry(16), seq, first[None])
    keys = jax.random.split(jax.random.PRNGKey(2), 16)
    greedy = make_policy("learned", params_env, net=net, greedy=True)
    _, action = jax.jit(greedy.act)(params, net.initialize_carry(16), obs, first, keys)
    np.testing.assert_array_equal(np.asarray(action), np.argmax(np.asarray(logits[0]), axis=-1))
    sampled = make_policy("learned", params_env, net=net, greedy=False)
    _, drawn = jax.jit(sampled.act)(params, net.initialize_carry(16), obs, first, keys)
    assert np.any(np.asarray(drawn) != np.asarray(action))


@pytest.mark.parametrize("nrp_scale", [10.0, 1.0])
def test_a_scripted_prober_reads_the_observation_in_metres_at_any_nrp_scale(nrp_scale):
    from isli.env.geometry import rotate
    from isli.probers.scripted import relative_positions

    params = isli_env.make_params({"num_agents": 6, "nrp_scale": nrp_scale})
    obs, state = isli_env.reset(jax.random.PRNGKey(3), params)
    rel, visible = relative_positions(scripted_policy("oracle_station", params), obs)
    truth = rotate(state.p - state.p_p, -state.theta_p)  # set C observes positions without noise
    assert bool(visible.all())
    np.testing.assert_allclose(np.asarray(rel), np.asarray(truth), rtol=1e-5, atol=1e-5)


def test_a_prober_takes_its_radius_speed_and_nrp_divisor_from_the_env_it_is_built_for():
    params = isli_env.make_params({"num_agents": 6, "r_p": 0.2, "prober_v_max": 0.25, "nrp_scale": 2.0})
    policy = scripted_policy("oracle_station", params)
    assert (policy.r_p, policy.prober_v_max, policy.nrp_scale) == pytest.approx((0.2, 0.25, 2.0))
    with pytest.raises(TypeError):
        Policy("oracle_station")  # no second home of r_p: the env's values have no default here
