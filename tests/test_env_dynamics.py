"""isli/env/dynamics.py: the leader's control laws (boid, boid_arrive, the paper's, mixed episodes), the Euler
substeps and the default parameters, against values worked out by hand."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from isli.env import EnvParams, make_params, reset, step_env
from isli.env import dynamics as D
from isli.env import energy as E

P = make_params({"leader_rule": "boid"})  # set C, boid leader (whose terms these check): w_al 2.3, w_sep 1, w_coh 2, d_al 1.8, d_sep 0.5, alpha 3, w_L 12, w_F 1


def test_boid_rule_caps_pi_before_adding_the_followers_pull():
    e, integ = jnp.array([10.0, 0.0]), jnp.zeros(2)
    p_bar, p_l = jnp.array([1.0, 0.0]), jnp.zeros(2)
    # K_p e = (5, 0) -> capped at v_max 0.3, then + K_La (p_bar - p_L) = 0.75
    np.testing.assert_allclose(np.asarray(D.leader_velocity_boid(e, integ, p_bar, p_l, P)), [1.05, 0.0], rtol=1e-6)
    # the literal paper law clips the sum: K_La has no effect 10 m from the goal
    np.testing.assert_allclose(np.asarray(D.leader_velocity_paper(e, integ, p_bar, p_l, P)), [0.3, 0.0], rtol=1e-6)
    no_pull = P.replace(K_La=0.0)
    np.testing.assert_allclose(np.asarray(D.leader_velocity_paper(e, integ, p_bar, p_l, no_pull)), [0.3, 0.0], rtol=1e-6)
    # near the goal the PI term is small and both add the pull unclipped
    e_small = jnp.array([0.2, 0.0])
    pb = jnp.array([0.0, 0.1])
    np.testing.assert_allclose(np.asarray(D.leader_velocity_paper(e_small, integ, pb, p_l, P)), [0.1, 0.075], rtol=1e-5)


def test_anti_windup_bounds_the_integral_term():
    integ = jnp.array([100.0, 0.0])
    out = D.integrate_error(integ, jnp.array([10.0, 0.0]), 0.0125, P)
    assert float(P.K_i * jnp.linalg.norm(out)) == pytest.approx(0.3, rel=1e-6)  # |K_i int e| <= v_max
    paper = P.replace(leader_rule="paper")
    out = D.integrate_error(integ, jnp.array([10.0, 0.0]), 0.0125, paper)
    assert float(out[0]) == pytest.approx(100.125)  # the literal law has no anti-windup


def test_paper_rule_leader_moves_by_the_control_law():
    params = make_params({"leader_rule": "paper", "num_agents": 3})
    x, y = jnp.array([0.0, 1.0, 1.0]), jnp.array([0.0, 0.0, 1.0])
    il = jnp.array([True, False, False])
    goal = jnp.array([10.0, 0.0])
    far_prober = jnp.array([50.0, 50.0])
    x1, y1, th1, _, _ = D.swarm_substep(x, y, jnp.zeros(3), far_prober, jnp.zeros(2), jnp.zeros(2), goal, il, params, 0.1)
    # v_L = clip((5,0) + 0.75 ((1, 0.5) - 0), 0.3), moved for 0.1 s; the leader faces v_L
    v = np.array([5.75, 0.375])
    v = v / np.linalg.norm(v) * 0.3
    np.testing.assert_allclose([float(x1[0]), float(y1[0])], 0.1 * v, rtol=1e-5)
    assert float(th1[0]) == pytest.approx(np.arctan2(v[1], v[0]), rel=1e-5)


def test_boid_arrive_leader_cruises_at_its_commands_speed():
    assert float(D.leader_cruise_speed(jnp.array([0.3, 0.4]), P)) == pytest.approx(0.3)  # |v_L| 0.5, capped at v_max
    assert float(D.leader_cruise_speed(jnp.array([0.06, 0.08]), P)) == pytest.approx(0.1)
    # leader at the origin facing +x, goal 0.2 m ahead, followers 5 m away on either side (no pair term reaches):
    # v_L = clip(K_p e, v_max) + K_La (p_bar - p_L) = (0.5 * 0.2, 0) + 0 = (0.1, 0) m/s
    x, y = jnp.array([0.0, 0.0, 0.0]), jnp.array([0.0, 5.0, -5.0])
    il = jnp.array([True, False, False])
    goal, far_prober = jnp.array([0.2, 0.0]), jnp.array([50.0, 50.0])
    moved = {}
    for rule in ("boid", "boid_arrive"):
        params = make_params({"leader_rule": rule, "num_agents": 3})
        x1, y1, _, _, _ = D.swarm_substep(x, y, jnp.zeros(3), far_prober, jnp.zeros(2), jnp.zeros(2), goal, il,
                                          params, 0.1)
        moved[rule] = (float(x1[0]), float(y1[0]))
        np.testing.assert_allclose(np.asarray(x1[1:]), 0.1 * 0.3, rtol=1e-5)  # followers cruise at v_max either way
    assert moved["boid"] == pytest.approx((0.03, 0.0), abs=1e-7)  # 0.1 s at v_max = 0.3 m/s
    assert moved["boid_arrive"] == pytest.approx((0.01, 0.0), abs=1e-7)  # 0.1 s at |v_L| = 0.1 m/s


def test_a_mixed_episode_moves_its_leader_by_one_law_and_every_follower_alike():
    # the boid_arrive_share aid: the setting of test_boid_arrive_leader_cruises_at_its_commands_speed, where the paper's
    # law moves the leader at clip(K_p e + K_La (p_bar - p_L), v_max) = clip((0.1, 0), 0.3) = 0.1 m/s along +x and the
    # boid_arrive leader cruises at |v_L| = 0.1 m/s along its heading +x: both 0.01 m in 0.1 s; facing -y instead, the
    # boid_arrive leader moves 0.01 m along -y (its heading is turned only by the goal torque, within the step),
    # while the paper's leader still moves along +x and faces it
    mixed = make_params({"num_agents": 3, "boid_arrive_share": 0.5})
    assert mixed.leader_mixture and not make_params({"num_agents": 3}).leader_mixture
    x, y = jnp.array([0.0, 0.0, 0.0]), jnp.array([0.0, 5.0, -5.0])
    il = jnp.array([True, False, False])
    goal, far_prober = jnp.array([0.2, 0.0]), jnp.array([50.0, 50.0])
    facing_down = jnp.array([-np.pi / 2, 0.0, 0.0])
    moved = {}
    for boid in (False, True):
        x1, y1, th1, _, _ = D.swarm_substep(x, y, facing_down, far_prober, jnp.zeros(2), jnp.zeros(2), goal, il, mixed,
                                            0.1, jnp.asarray(boid))
        moved[boid] = (float(x1[0]), float(y1[0]), float(th1[0]))
        np.testing.assert_allclose(np.asarray(x1[1:]), 0.1 * 0.3, rtol=1e-5)  # followers cruise at v_max either way
    assert moved[False] == pytest.approx((0.01, 0.0, 0.0), abs=1e-7)
    assert moved[True][:2] == pytest.approx((0.0, -0.01), abs=1e-7) and moved[True][2] != pytest.approx(0.0)


def test_a_mixed_episode_is_the_pure_law_it_draws():
    # on a random state, bit for bit: a paper episode of the mixture is the paper rule, a boid one the boid_arrive rule
    rng = np.random.default_rng(0)
    x, y, th = (jnp.asarray(rng.normal(size=7)) for _ in range(3))
    state = (x, y, th, jnp.array([0.4, 0.1]), jnp.array([0.5, -0.2]), jnp.array([0.1, 0.2]), jnp.array([6.0, 3.0]),
             jnp.arange(7) == 2)
    mixed = make_params({"num_agents": 7, "boid_arrive_share": 0.5})
    for rule, boid in (("paper", False), ("boid_arrive", True)):
        pure = D.swarm_substep(*state, make_params({"num_agents": 7, "leader_rule": rule}), 0.0125)
        mix = D.swarm_substep(*state, mixed, 0.0125, jnp.asarray(boid))
        for a, b in zip(pure, mix):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_euler_substeps_follow_the_dynamics():
    # one substep: p += h (-dE/dp + v_max n + f), theta += h (-dE/dtheta), for the boid leader's swarm
    params = make_params({"num_agents": 4, "leader_rule": "boid"})
    rng = np.random.default_rng(1)
    x, y = (jnp.asarray(v, jnp.float32) for v in rng.uniform(-0.4, 0.4, (2, 4)))
    th = jnp.asarray(rng.uniform(-3, 3, 4), jnp.float32)
    il = jnp.arange(4) == 2
    goal, integ, p_p = jnp.array([8.0, 3.0]), jnp.array([0.5, 0.1]), jnp.array([9.0, 9.0])
    v_l = D.leader_velocity_boid(goal - jnp.array([x[2], y[2]]), integ, D.followers_mean(x, y, il),
                                 jnp.array([x[2], y[2]]), params)
    u, s = D.goal_steering(v_l, params)
    gx, gy, gt = E.energy_gradients(x, y, th, il, u, s, params)
    h = 0.0125
    x1, y1, th1, _, _ = D.swarm_substep(x, y, th, p_p, integ, jnp.zeros(2), goal, il, params, h)
    np.testing.assert_allclose(np.asarray(x1), np.asarray(x + h * (-gx + 0.3 * jnp.cos(th))), rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(np.asarray(y1), np.asarray(y + h * (-gy + 0.3 * jnp.sin(th))), rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(np.asarray(th1), np.asarray(th - h * gt), rtol=1e-6, atol=1e-7)


def test_params_defaults_are_set_c_with_the_papers_leader_and_ending():
    p = EnvParams()
    assert (p.num_agents, p.num_substeps, p.leader_rule, p.goal_tol) == (15, 4, "paper", 0.0)
    assert (p.w_coh, p.w_al, p.w_sep, p.d_coh, p.d_al, p.d_sep, p.alpha, p.w_L) == (2.0, 2.3, 1.0, 2.2, 1.8, 0.5, 3.0, 12.0)
    assert (p.K_p, p.K_i, p.K_La, p.w_goal, p.r_p, p.push_cap, p.dt, p.max_steps) == (0.5, 0.1, 0.75, 9.0, 0.15, 0.5,
                                                                                         0.05, 2000)
    leaves = jax.tree_util.tree_leaves(make_params())
    assert all(not isinstance(v, str) for v in leaves)  # static fields are not traced leaves


def test_boid_arrive_leaders_mix_only_into_the_papers_law():
    with pytest.raises(ValueError, match="boid_arrive_share = 0.5 is invalid: must be 0 with leader_rule=boid"):
        make_params({"boid_arrive_share": 0.5, "leader_rule": "boid"})


def test_an_episodes_leader_law_is_drawn_at_reset_on_its_own_stream():
    keys = jax.random.split(jax.random.PRNGKey(0), 4000)
    states = {}
    for share in (0.0, 0.3, 1.0):
        states[share] = jax.vmap(reset, in_axes=(0, None))(keys, make_params({"boid_arrive_share": share}))[1]
    assert not states[0.0].boid_leader.any() and states[1.0].boid_leader.all()
    assert float(states[0.3].boid_leader.mean()) == pytest.approx(0.3, abs=0.03)  # 4000 draws: 3.5 sigma is 0.025
    np.testing.assert_array_equal(states[0.3].p, states[0.0].p)  # the spawn is that of an env without the aid


@jax.jit
def THIRTY_STEPS(key, state, action, params):
    """30 steps of one action, step k's key folded from `key` and k: one compiled program per env program."""
    def one(state, k):
        return step_env(jax.random.fold_in(key, k), state, action, params)[1], None

    return jax.lax.scan(one, state, jnp.arange(30))[0]


def test_a_boid_episode_of_the_mixture_steps_as_the_boid_arrive_env():
    # the state's draw reaches the dynamics: at share 1 every episode is the boid_arrive env's, at share 0 the paper's
    # (another compiled program, so equal up to its last bits, not bit for bit)
    key = jax.random.PRNGKey(4)
    action = jnp.array([9, 3])
    runs = {}
    for name, cfg in (("mixed_boid", {"boid_arrive_share": 1.0}), ("arrive", {"leader_rule": "boid_arrive"}),
                      ("mixed_paper", {"boid_arrive_share": 1e-9}), ("paper", {})):
        params = make_params({"num_agents": 6, **cfg})
        _, state = jax.jit(reset)(key, params)
        runs[name] = np.asarray(THIRTY_STEPS(key, state, action, params).p)
    np.testing.assert_allclose(runs["mixed_boid"], runs["arrive"], atol=1e-5)
    np.testing.assert_allclose(runs["mixed_paper"], runs["paper"], atol=1e-5)
    assert np.abs(runs["arrive"] - runs["paper"]).max() > 1e-3  # the two laws part within 30 steps
