"""Training aids that the evaluation never sees: the curriculum's schedule and the auxiliary leader loss."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import compose_train, compose_typed
from isli import env as isli_env
from isli.train.curriculum import curriculum_params, imitation_weight, validate_curriculum
from isli.train.privileged import leader_loss, leader_offset
from isli.train.setup import make_setup


def test_the_curriculum_fades_linearly_into_the_evaluated_env():
    env = isli_env.make_params({"num_agents": 6})  # set C: r_p 0.15, w_ld 0.05
    cur = validate_curriculum({"fade_fraction": 0.5, "r_p": 0.3, "w_ld": 0.5, "prober_dist_min": None})
    assert cur == (0.5, (("r_p", 0.3), ("w_ld", 0.5)))
    # 100 updates, fade over 50: 0.3 at 0, 0.225 at 25, 0.15 from 50 on
    for update, r_p, w_ld in ((0, 0.3, 0.5), (25, 0.225, 0.275), (50, 0.15, 0.05), (99, 0.15, 0.05)):
        p = curriculum_params(cur, env, jnp.int32(update), 100)
        assert float(p.r_p) == pytest.approx(r_p, rel=1e-6) and float(p.w_ld) == pytest.approx(w_ld, rel=1e-6)
    assert curriculum_params(None, env, jnp.int32(0), 100) is env
    assert validate_curriculum({"fade_fraction": 0.5, "r_p": None}) is None  # no aid at all


def test_the_imitation_weight_fades_linearly_to_zero_or_stays_the_constant():
    fading = compose_typed(["+arch=ds", "preset=smoke", "ppo.imitation_coef=2.0", "ppo.imitation_fade=0.5"]).ppo
    # coef 2, 100 updates, fade over 50: 2 at 0, 1 at 25, 0.04 at 49, 0 from 50 on
    for update, weight in ((0, 2.0), (25, 1.0), (49, 0.04), (50, 0.0), (99, 0.0)):
        assert float(imitation_weight(fading, jnp.int32(update), 100)) == pytest.approx(weight, rel=1e-6, abs=1e-7)
    constant = compose_typed(["+arch=ds", "preset=smoke", "ppo.imitation_coef=2.0"]).ppo
    weight = imitation_weight(constant, jnp.int32(70), 100)
    assert isinstance(weight, float) and weight == 2.0  # the python constant: the program is the one without a fade


def test_the_boid_arrive_share_fades_to_the_papers_law_in_a_mixed_program():
    env = isli_env.make_params({"num_agents": 6})
    cur = validate_curriculum({"fade_fraction": 0.5, "boid_arrive_share": 1.0})
    for update, share in ((0, 1.0), (25, 0.5), (50, 0.0), (99, 0.0)):
        p = curriculum_params(cur, env, jnp.int32(update), 100)
        assert float(p.boid_arrive_share) == pytest.approx(share) and p.leader_mixture  # one program for all updates
    assert not env.leader_mixture  # the evaluated env compiles the pure law


@pytest.mark.parametrize("bad,match", [({"fade_fraction": 0.0, "r_p": 0.3}, "fade_fraction=0.0 must lie in"),
                                       ({"boid_arrive_share": 2.0}, r"boid_arrive_share=2.0 must be a probability"),
                                       ({"r_p": -1.0}, r"curriculum.r_p=-1.0 must be > 0"),
                                       ({"v_max": 0.5}, "not a curriculum field; allowed: r_p, w_ld")])
def test_a_bad_curriculum_is_rejected_in_one_line(bad, match):
    with pytest.raises(ValueError, match=match):
        validate_curriculum(bad)
    with pytest.raises(ValueError, match="boid_arrive_share=1.0 needs env.leader_rule=paper, not 'boid'"):
        validate_curriculum({"boid_arrive_share": 1.0}, "boid")


def test_the_speed_mixture_spreads_the_envs_over_its_range_by_the_golden_ratio():
    from types import SimpleNamespace

    from isli.train.curriculum import speed_mixture

    # frac(i phi), phi = 0.6180340: 0, 0.6180, 0.2361, 0.8541 -> 0.3 + 0.2 x each
    np.testing.assert_allclose(speed_mixture(SimpleNamespace(v_max_mix=[0.3, 0.5]), 4),
                               [0.3, 0.42360680, 0.34721360, 0.47082039], rtol=1e-6)
    spread = speed_mixture(SimpleNamespace(v_max_mix=[0.23, 0.5]), 64)
    assert spread.dtype == np.float32 and 0.23 <= spread.min() and spread.max() < 0.5
    assert abs(float(np.median(spread[:16])) - 0.365) < 0.03  # any block of envs spans the range
    assert speed_mixture(SimpleNamespace(v_max_mix=None), 4) is None
    assert make_setup(compose_typed(["+arch=ds", "preset=smoke"])).speeds is None  # the default: no mixture


@pytest.mark.parametrize("mix,match", [
    ("[0.5,0.3]", r"must be \[lo, hi\] m/s with 0 < lo <= hi < inf"), ("[0.3]", "with 0 < lo <= hi < inf"),
    ("[0,0.5]", "with 0 < lo <= hi < inf"), ("[0.3,inf]", "with 0 < lo <= hi < inf"),
    ("[0.35,0.5]", "must hold env.v_max=0.3, the speed that the checkpoint selection and the evaluation read")])
def test_a_bad_speed_mixture_is_one_line(mix, match):
    with pytest.raises(ValueError, match=match) as err:
        make_setup(compose_typed(["+arch=ds", "preset=smoke", f"curriculum.v_max_mix={mix}"]))
    assert str(err.value).startswith("curriculum.v_max_mix=") and "\n" not in str(err.value)


def test_each_training_env_steps_at_its_own_speed():
    from isli.train.ppo import env_step, init_runner

    setup = make_setup(compose_typed(["+arch=ds", "preset=smoke", "curriculum.v_max_mix=[0.2,0.6]"]))
    runner = init_runner(setup, jax.random.PRNGKey(0))
    stepped, transition = env_step(setup, setup.env_params, runner, None)
    _, _, k_env = jax.random.split(runner.key, 3)  # env_step's own split: the same key per env
    keys = jax.random.split(k_env, setup.ppo.num_envs)
    for i in (1, 2):  # env i of the batch is one env stepped alone at v_max = speeds[i], and not at env.v_max
        state = jax.tree_util.tree_map(lambda x: x[i], runner.env_state)
        alone = [isli_env.step(keys[i], state, transition.action[i], setup.env_params.replace(v_max=v))[1].p
                 for v in (float(setup.speeds[i]), float(setup.env_params.v_max))]
        np.testing.assert_allclose(stepped.env_state.p[i], alone[0], rtol=1e-5, atol=1e-6)
        assert np.abs(np.asarray(alone[1]) - np.asarray(alone[0])).max() > 1e-4


def test_the_default_preset_trains_at_the_papers_point_with_the_contact_curriculum():
    cfg = compose_train(["+arch=tgr"])
    assert (cfg.env.num_agents, cfg.env.v_max, cfg.env.r_p, cfg.env.push_cap) == (15, 0.3, 0.15, 0.5)
    assert cfg.curriculum.r_p == 0.3 and cfg.curriculum.fade_fraction == 0.5
    assert compose_train(["+arch=tgr", "curriculum=none"]).curriculum.r_p is None


def test_leader_offset_and_loss_by_hand():
    params = isli_env.make_params({"num_agents": 3})
    _, st = isli_env.reset(jax.random.PRNGKey(0), params)
    # leader 1 at (1, 2), prober at (1, 1) heading +y: the leader is 1 m straight ahead -> (1, 0) in its frame
    st = st.replace(p=jnp.array([[0.0, 0.0], [1.0, 2.0], [3.0, 3.0]]), leader=jnp.int32(1),
                    p_p=jnp.array([1.0, 1.0]), theta_p=jnp.float32(np.pi / 2))
    np.testing.assert_allclose(np.asarray(leader_offset(st)), [1.0, 0.0], atol=1e-6)
    guess, target = jnp.zeros((2, 1, 2)), jnp.array([[[3.0, 4.0]], [[0.0, 1.0]]])
    assert float(leader_loss(guess, target)) == pytest.approx((25.0 + 1.0) / 2)


def test_the_leader_loss_needs_its_head_and_trains_it():
    with pytest.raises(ValueError, match="ppo.leader_coef=1.0 needs model.leader_head=true"):
        make_setup(compose_typed(["+arch=ds", "preset=smoke", "ppo.leader_coef=1.0"]))
    with pytest.raises(ValueError, match="ppo.leader_coef=-1.0 must be >= 0"):
        make_setup(compose_typed(["+arch=ds", "preset=smoke", "ppo.leader_coef=-1.0"]))
    from isli.train.ppo import make_train
    from isli.train.setup import seed_keys

    cfg = compose_typed(["+arch=ds", "preset=smoke", "model.leader_head=true", "ppo.leader_coef=1.0"])
    setup, init, chunk = make_train(cfg)
    runners = init(seed_keys(0, 1))
    _, metrics = chunk(runners, 4)
    loss = np.asarray(metrics["loss_leader"])[0]
    assert np.all(np.isfinite(loss)) and loss[-1] < loss[0]  # the head learns where the leader is


def test_the_teacher_is_the_station_keeping_oracle_by_hand():
    from isli.train.privileged import teacher_action

    params = isli_env.make_params({"num_agents": 3})  # r_p 0.15: the station point is 0.09 m short of the leader
    still = _graph_moving(3, direction=0.0, speed=0.0)
    act = lambda x, y: teacher_action(params, "oracle_station", jnp.array([x, y]), still).tolist()  # noqa: E731
    assert act(1.0, 0.0) == [12, 6]  # far ahead: full speed forward
    assert act(0.0, -2.0) == [6, 0]  # far to the right: full speed right
    assert act(0.05, 0.0) == [0, 6]  # closer than the station point: backs off, 10/s x -0.04 m clipped to -0.3
    assert act(0.1, 0.0) == [8, 6]  # 0.01 m beyond it: 0.1 m/s forward


def test_the_teachers_are_named_once():
    from isli.config import TEACHER_NAMES
    from isli.train.privileged import TEACHERS

    assert TEACHER_NAMES == tuple(TEACHERS)
    with pytest.raises(ValueError, match="ppo.imitation_teacher='oracle_psychic' is unknown; allowed: oracle_station"):
        make_setup(compose_typed(["+arch=ds", "preset=smoke", "ppo.imitation_teacher=oracle_psychic"]))


def _graph_moving(n, direction, speed):
    """An observation whose only content is the flock's motion: swarm direction (angle / pi) and centroid speed."""
    from isli.env.types import Graph

    return Graph(nodes=jnp.zeros((n + 1, 2)), node_mask=jnp.ones(n + 1, bool), edges=jnp.ones((n + 1, n + 1)),
                 globals=jnp.zeros(8).at[2].set(direction).at[3].set(speed), k=jnp.zeros(()))


def test_the_intercepting_teacher_leads_a_far_leader_and_keeps_station_near_it():
    from isli.train.privileged import teacher_action

    params = isli_env.make_params({"num_agents": 3})
    across = _graph_moving(3, direction=0.5, speed=0.3)  # the flock moves along +y at 0.3 m/s
    act = lambda x, y, obs: teacher_action(params, "oracle_intercept", jnp.array([x, y]), obs).tolist()  # noqa: E731
    # equal speed across the line of sight: never caught, so it aims 20 s ahead, at (4, 6) m: 0.3 m/s x (4, 6) / |(4, 6)|
    assert act(4.0, 0.0, across) == [9, 11]  # (0.166, 0.250) m/s: 3 and 5 steps of 0.05 above the zero action 6
    assert act(0.1, 0.0, across) == [8, 6]  # within 1 m: the station-keeping oracle's action


def test_imitation_needs_a_nonnegative_weight_and_lowers_its_loss():
    with pytest.raises(ValueError, match="ppo.imitation_coef=-1.0 must be >= 0"):
        make_setup(compose_typed(["+arch=ds", "preset=smoke", "ppo.imitation_coef=-1.0"]))
    from isli.train.ppo import make_train
    from isli.train.setup import seed_keys

    # the claim is PPO's (the term pulls the policy toward its teacher), so the env is one where 4 smoke updates show
    # it: under the boid leader the loss falls by > 0.05; under the paper's leader (the default) the teacher's labels
    # move from update to update as much as the policy does (5.115, 5.075, 5.091, 5.087 nats)
    losses = {}
    for coef in (0.0, 1.0):
        cfg = compose_typed(["+arch=ds", "preset=smoke", f"ppo.imitation_coef={coef}", "ppo.lr=3e-3",
                             "env.leader_rule=boid"])
        _, init, chunk = make_train(cfg)
        _, metrics = chunk(init(seed_keys(0, 1)), 4)
        losses[coef] = np.asarray(metrics["loss_imitation"])[0]
    assert np.all(losses[0.0] == 0.0)  # the paper's PPO skips the term (nothing is computed)
    loss = losses[1.0]
    assert np.all(np.isfinite(loss)) and loss[-1] < loss[0] - 0.05  # the policy moves toward the teacher


def test_each_update_weighs_its_imitation_loss_by_the_faded_weight():
    from isli.train.ppo import make_train
    from isli.train.setup import seed_keys

    # smoke: 4 updates, fade 0.5 of them, so the weights are 1, 0.5, 0, 0; the loss terms are means over the update's
    # minibatches, and the total is linear in them, so what the total holds beyond the other terms is weight x loss
    setup, init, chunk = make_train(compose_typed(["+arch=ds", "preset=smoke", "ppo.imitation_coef=1.0",
                                                   "ppo.imitation_fade=0.5"]))
    _, m = chunk(init(seed_keys(0, 1)), 4)
    m = {k: np.asarray(v)[0] for k, v in m.items()}
    np.testing.assert_allclose(m["imitation_weight"], [1.0, 0.5, 0.0, 0.0], atol=1e-7)
    ppo = setup.ppo
    others = (m["loss_actor"] + ppo.vf_coef * m["loss_value"] - ppo.ent_coef * m["entropy"]
              + ppo.leader_coef * m["loss_leader"])
    assert np.all(m["loss_imitation"] > 1.0)  # the term is computed at every update, weighted or not
    np.testing.assert_allclose(m["loss_total"] - others, m["imitation_weight"] * m["loss_imitation"], atol=2e-4)


def test_staggered_starts_put_the_envs_out_of_phase():
    from isli.train.ppo import init_runner, make_train, staggered_steps
    from isli.train.setup import seed_keys

    k = np.asarray(staggered_steps(jax.random.PRNGKey(0), 256, 40))
    assert k.dtype == np.int32 and k.min() >= 0 and k.max() < 40 and len(np.unique(k)) > 30
    base = ["+arch=ds", "preset=smoke", "env.max_steps=40"]
    setup = make_setup(compose_typed(base))
    assert np.all(np.asarray(init_runner(setup, jax.random.PRNGKey(1)).env_state.k) == 0)  # the paper: all at 0
    cfg = compose_typed([*base, "ppo.stagger_starts=true"])
    setup, init, chunk = make_train(cfg)
    runner = init(seed_keys(0, 1))
    k0 = np.asarray(runner.env_state.k[0])
    assert len(np.unique(k0)) > 1 and k0.max() < 40
    runner, _ = chunk(runner, 1)
    # each env's first episode ends after 40 - k0 steps (or earlier), so the counters no longer agree
    assert len(np.unique(np.asarray(runner.env_state.k[0]))) > 1


def test_the_reward_scale_multiplies_what_ppo_learns_from_and_nothing_else():
    from isli.train.ppo import make_train
    from isli.train.setup import seed_keys

    base = ["+arch=ds", "preset=smoke", "ppo.bootstrap_truncation=false", "ppo.bootstrap_lost=false"]
    outs = []
    for scale in (1.0, 0.25):
        setup, init, chunk = make_train(compose_typed([*base, f"ppo.reward_scale={scale}"]))
        runner = init(seed_keys(0, 1))
        from isli.train.ppo import env_step
        one = jax.jit(jax.vmap(lambda r: env_step(setup, setup.env_params, r, None)))
        _, transition = one(runner)
        outs.append(transition)
    # the same first step (same keys, same initial parameters): the learner's reward is the env's x 0.25,
    # while the logged reward terms are untouched
    np.testing.assert_allclose(np.asarray(outs[1].reward), 0.25 * np.asarray(outs[0].reward), rtol=1e-6)
    np.testing.assert_array_equal(np.asarray(outs[1].info["r_ld"]), np.asarray(outs[0].info["r_ld"]))
