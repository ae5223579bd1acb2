"""Energies, forces and the leader controller against values worked out by hand."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from isli.env import EnvParams, make_params
from isli.env import contact as C
from isli.env import dynamics as D
from isli.env import energy as E
from isli.env import geometry as G

P = make_params({"leader_rule": "boid"})  # set C, boid leader (whose terms these check): w_al 2.3, w_sep 1, w_coh 2, d_al 1.8, d_sep 0.5, alpha 3, w_L 12, w_F 1


SET_A = {"r_p": 0.3, "push_cap": None}  # the paper's unbounded 1/d push (docs/design.md set A)


def _energy(params, x, y, theta, leader=0, u_goal=(1.0, 0.0), scale=0.0):
    x, y, theta = (jnp.asarray(v, jnp.float32) for v in (x, y, theta))
    il = jnp.arange(x.shape[0]) == leader
    return E.total_energy(x, y, theta, il, jnp.asarray(u_goal, jnp.float32), jnp.float32(scale), params)


def _grads(params, x, y, theta, leader=0, u_goal=(1.0, 0.0), scale=0.0):
    x, y, theta = (jnp.asarray(v, jnp.float32) for v in (x, y, theta))
    il = jnp.arange(x.shape[0]) == leader
    return E.energy_gradients(x, y, theta, il, jnp.asarray(u_goal, jnp.float32), jnp.float32(scale), params)


# ------------------------------------------------------------------------------ alignment
def test_alignment_zero_for_parallel_and_grows_as_headings_turn_apart():
    # d = 0.9 = d_al / 2: (1 - 0.5)^3 / 3 * 2.3 = 0.0958333 times (1 - cos)^2
    d = jnp.float32(0.9)
    assert float(E.align_pair_energy(d, jnp.float32(1.0), P)) == 0.0
    assert float(E.align_pair_energy(d, jnp.float32(0.0), P)) == pytest.approx(2.3 / 3 * 0.125, rel=1e-5)
    assert float(E.align_pair_energy(d, jnp.float32(-1.0), P)) == pytest.approx(2.3 / 3 * 0.125 * 4, rel=1e-5)
    angles = np.linspace(0, np.pi, 7)
    e = [float(E.align_pair_energy(d, jnp.cos(jnp.float32(a)), P)) for a in angles]
    assert np.all(np.diff(e) > 0)
    # zero at and beyond d_al
    assert float(E.align_pair_energy(jnp.float32(1.8), jnp.float32(-1.0), P)) == 0.0
    assert float(E.align_pair_energy(jnp.float32(2.5), jnp.float32(-1.0), P)) == 0.0


def test_alignment_in_total_energy_counts_each_pair_once():
    params = P.replace(w_coh=0.0, w_sep=0.0, w_goal=0.0)
    e = _energy(params, [0.0, 0.9], [0.0, 0.0], [0.0, np.pi / 2])
    assert float(e) == pytest.approx(2.3 / 3 * 0.125, rel=1e-5)


# ------------------------------------------------------------------------------ separation
def test_separation_zero_beyond_d_sep_and_hand_value_inside():
    assert float(E.separate_pair_energy(jnp.float32(0.5), P)) == 0.0
    assert float(E.separate_pair_energy(jnp.float32(0.8), P)) == 0.0
    # d = 0.25: 1/3 (1 - 0.5)^3 = 0.0416667
    assert float(E.separate_pair_energy(jnp.float32(0.25), P)) == pytest.approx(0.125 / 3, rel=1e-5)


def test_separation_force_hand_value():
    # -dE/dp_i = (w_sep / d_sep) (1 - d/d_sep)^(alpha-1) (p_i - p_j)/d = 2 * 0.25 = 0.5, away from j
    params = P.replace(w_coh=0.0, w_al=0.0, w_goal=0.0)
    gx, gy, _ = _grads(params, [0.0, 0.25], [0.0, 0.0], [0.0, 0.0])
    np.testing.assert_allclose(-np.asarray(gx), [-0.5, 0.5], rtol=1e-5)
    np.testing.assert_allclose(np.asarray(gy), [0.0, 0.0], atol=1e-7)


def test_coincident_agents_have_finite_forces():
    gx, gy, gt = _grads(P, [1.0, 1.0, 1.0], [2.0, 2.0, 2.0], [0.0, 1.0, 2.0])
    for g in (gx, gy, gt):
        assert np.all(np.isfinite(np.asarray(g)))


# ------------------------------------------------------------------------------ stop-gradients
def test_cohesion_and_alignment_do_not_push_positions():
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-1.5, 1.5, (2, 15))
    theta = rng.uniform(-np.pi, np.pi, 15)
    params = P.replace(w_sep=0.0)  # only cohesion, alignment and the goal energy remain
    gx, gy, gt = _grads(params, x, y, theta, leader=3, scale=1.0)
    assert np.all(np.asarray(gx) == 0.0) and np.all(np.asarray(gy) == 0.0)
    assert np.abs(np.asarray(gt)).max() > 1e-2  # but they do turn the agents


# ------------------------------------------------------------------------------ cohesion
def test_cohesion_displacement_hand_value():
    # leader L=0 at (0,0), A at (1,0), B at (1,1); d_AB = 1 < d_coh; the leader is not in N_i.
    x = jnp.array([0.0, 1.0, 1.0])
    y = jnp.array([0.0, 0.0, 1.0])
    il = jnp.array([True, False, False])
    tx, ty = E.cohesion_displacement(x, y, *G.pairwise(x, y), il, P)
    # A: (w_F (p_B - p_A) + w_L (p_L - p_A)) / (w_F + w_L) = ((0,1) + 12 (-1,0)) / 13
    # B: ((0,-1) + 12 (-1,-1)) / 13
    np.testing.assert_allclose(np.asarray(tx)[1:], [-12 / 13, -12 / 13], rtol=1e-6)
    np.testing.assert_allclose(np.asarray(ty)[1:], [1 / 13, -1.0], rtol=1e-6)


def test_cohesion_energy_hand_value():
    assert float(E.cohere_agent_energy(jnp.float32(1.0), P)) == 0.0
    assert float(E.cohere_agent_energy(jnp.float32(0.0), P)) == pytest.approx(1.0)  # 0.5 * 2 * 1
    assert float(E.cohere_agent_energy(jnp.float32(-1.0), P)) == pytest.approx(4.0)


def test_lone_follower_turns_toward_the_leader():
    # leader at the origin, follower 2 m along +x (beyond d_al, so no alignment), heading +y.
    # u = (-1, 0); dE/dtheta = -w_coh (1 - u.n) (u.n_perp) = -2 at theta = pi/2, so theta_dot = +2.
    params = P.replace(w_goal=0.0)
    _, _, gt = _grads(params, [0.0, 2.0], [0.0, 0.0], [0.0, np.pi / 2], leader=0)
    assert float(-gt[1]) == pytest.approx(2.0, rel=1e-5)
    # integrated, the follower's heading turns monotonically toward pi (pointing at the leader)
    x, y = jnp.array([0.0, 2.0]), jnp.array([0.0, 0.0])
    il = jnp.array([True, False])

    @jax.jit
    def turn(theta):
        def body(theta, _):
            _, _, g = E.energy_gradients(x, y, theta, il, jnp.zeros(2), jnp.float32(0.0), params)
            theta = theta - 0.0125 * g
            return theta, theta[1]
        return jax.lax.scan(body, theta, None, length=400)[1]

    path = np.asarray(turn(jnp.array([0.0, np.pi / 2])))
    gap = np.pi - path
    assert np.all(np.diff(gap) < 0) and np.all(gap > 0)
    assert gap[-1] < 0.35  # (1 - cos)^2 is flat at its minimum, so the last stretch is slow


# ------------------------------------------------------------------------------ boid leader's goal energy
def test_goal_heading_energy_and_torque_scale():
    assert float(E.goal_heading_energy(jnp.float32(0.0), jnp.float32(0.5), P)) == pytest.approx(0.5 * 9 * 0.5)
    u, s = D.goal_steering(jnp.array([0.15, 0.0]), P)
    np.testing.assert_allclose(np.asarray(u), [1.0, 0.0])
    assert float(s) == pytest.approx(0.5)
    _, s = D.goal_steering(jnp.array([1.05, 0.0]), P)
    assert float(s) == 1.0
    # in the total energy only the leader feels it: leader 0 faces +y, u = +x, scale 1
    params = P.replace(w_al=0.0, w_coh=0.0, w_sep=0.0)
    e = _energy(params, [0.0, 5.0], [0.0, 0.0], [np.pi / 2, np.pi / 2], leader=0, scale=1.0)
    assert float(e) == pytest.approx(4.5, rel=1e-6)


# ------------------------------------------------------------------------------ leader controller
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


# ------------------------------------------------------------------------------ interaction force
def test_interaction_force_is_one_over_d_inside_r_p_and_zero_outside():
    p_p = jnp.array([1.0, 1.0])
    x = jnp.array([1.2, 1.0, 1.0, 1.31, 1.0])
    y = jnp.array([1.0, 0.9, 1.3, 1.0, 1.0])  # d = 0.2, 0.1, 0.3 (edge, inside), 0.31 (outside), 0 (coincident)
    fx, fy = C.interaction_force(x, y, p_p, 0.3)
    mag = np.hypot(np.asarray(fx), np.asarray(fy))
    np.testing.assert_allclose(mag, [5.0, 10.0, 1 / 0.3, 0.0, 0.0], rtol=1e-4)
    # directed away from the prober
    assert float(fx[0]) > 0 and float(fy[1]) < 0 and float(fy[2]) > 0
    assert np.asarray(C.count_interactions(x, y, p_p, 0.3)).tolist() == [1, 1, 1, 0, 1]  # d <= r_p counts


def test_prober_recoil_is_minus_the_sum_of_the_forces():
    params = make_params({"num_agents": 3, **SET_A})
    x, y = jnp.array([0.2, 0.0, 5.0]), jnp.array([0.0, 0.1, 5.0])
    p_p = jnp.zeros(2)
    v_p = jnp.array([0.1, -0.2])
    il = jnp.array([False, False, True])
    fx, fy = C.interaction_force(x, y, p_p, params.r_p)
    _, _, _, p_p1, _ = D.swarm_substep(x, y, jnp.zeros(3), p_p, jnp.zeros(2), v_p, jnp.array([20.0, 0.0]), il,
                                       params, 0.01)
    expected = 0.01 * (np.asarray(v_p) - np.array([float(fx.sum()), float(fy.sum())]))
    np.testing.assert_allclose(np.asarray(p_p1), expected, rtol=1e-5)
    np.testing.assert_allclose(expected, 0.01 * (np.array([0.1, -0.2]) - np.array([5.0, 10.0])), rtol=1e-5)


def test_every_agent_including_the_leader_feels_the_push():
    params = make_params({"num_agents": 2, **SET_A})
    x, y = jnp.array([0.2, 3.0]), jnp.array([0.0, 3.0])
    il = jnp.array([True, False])
    args = (jnp.zeros(2), jnp.zeros(2), jnp.array([20.0, 0.0]), il, params, 0.01)
    near = D.swarm_substep(x, y, jnp.zeros(2), jnp.zeros(2), *args)
    far = D.swarm_substep(x, y, jnp.zeros(2), jnp.array([-50.0, 0.0]), *args)
    assert float(near[0][0] - far[0][0]) == pytest.approx(0.01 * 5.0, rel=1e-4)  # the leader pushed by 1/d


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


def test_dense_pair_layout_matches_the_flat_one(monkeypatch):
    rng = np.random.default_rng(2)
    x, y = (jnp.asarray(v, jnp.float32) for v in rng.uniform(-1.0, 1.0, (2, 8)))
    theta = jnp.asarray(rng.uniform(-3, 3, 8), jnp.float32)
    params = make_params({"num_agents": 8})
    flat = _grads(params, x, y, theta, leader=5, scale=0.7)
    e_flat = _energy(params, x, y, theta, leader=5, scale=0.7)
    monkeypatch.setattr(G, "DENSE_PAIRS_ABOVE", 4)
    assert G.pair_weights(8).shape == (8, 8)
    dense = _grads(params, x, y, theta, leader=5, scale=0.7)
    assert float(_energy(params, x, y, theta, leader=5, scale=0.7)) == pytest.approx(float(e_flat), rel=1e-5)
    for a, b in zip(flat, dense):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-4, atol=1e-6)


def test_push_cap_bounds_each_push_and_the_recoil_by_hand():
    # set C: r_p 0.15, push_cap 0.5, v_max 0.3 -> the push is at most 0.15 m/s
    params = make_params({"num_agents": 3})
    assert (params.r_p, params.push_cap) == (0.15, 0.5)
    # agent 0 at 0.1 m on +x: 1/d = 10 m/s -> capped to 0.15 m/s along +x
    # agent 1 at 0.12 m on +y: 1/0.12 = 8.33 m/s -> capped to 0.15 m/s along +y; agent 2 is out of reach
    x, y = jnp.array([0.1, 0.0, 3.0]), jnp.array([0.0, 0.12, 3.0])
    fx, fy, recoil = C.push_forces(x, y, jnp.zeros(2), params)
    np.testing.assert_allclose(np.asarray(fx), [0.15, 0.0, 0.0], atol=1e-7)
    np.testing.assert_allclose(np.asarray(fy), [0.0, 0.15, 0.0], atol=1e-7)
    # recoil = the sum (0.15, 0.15), norm 0.212 > 0.15 -> scaled to 0.15 / sqrt(2) each
    np.testing.assert_allclose(np.asarray(recoil), [0.15 / np.sqrt(2)] * 2, rtol=1e-6)
    # a push below the cap is the paper's 1/d: an agent at 0.1 m with v_max 0.3 and cap 40 -> 10 m/s
    loose = make_params({"num_agents": 3, "push_cap": 40.0})
    fx, _, _ = C.push_forces(x, y, jnp.zeros(2), loose)
    assert float(fx[0]) == pytest.approx(10.0, rel=1e-6)


def test_an_infinite_push_cap_is_the_papers_push_bit_for_bit():
    params = make_params({"num_agents": 3, **SET_A})
    x, y = jnp.array([0.2, 0.0, 5.0]), jnp.array([0.0, 0.1, 5.0])
    fx0, fy0 = C.interaction_force(x, y, jnp.zeros(2), params.r_p)
    fx, fy, recoil = C.push_forces(x, y, jnp.zeros(2), params)
    assert np.array_equal(np.asarray(fx), np.asarray(fx0)) and np.array_equal(np.asarray(fy), np.asarray(fy0))
    assert np.array_equal(np.asarray(recoil), np.array([float(fx0.sum()), float(fy0.sum())], np.float32))


@pytest.mark.parametrize("bad", [0.0, -0.5, "x"])
def test_a_bad_push_cap_is_rejected_in_one_line(bad):
    with pytest.raises(ValueError, match=r"env.push_cap = .* (must be > 0, or null|must be a number)"):
        make_params({"push_cap": bad})
