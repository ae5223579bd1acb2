"""isli/env/energy.py: the flock's energies and their gradients (alignment, separation, cohesion, the boid leader's
goal heading) against values worked out by hand, in both pair layouts."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from isli.env import dynamics as D
from isli.env import energy as E
from isli.env import geometry as G
from isli.env import make_params

P = make_params({"leader_rule": "boid"})  # set C, boid leader (whose terms these check): w_al 2.3, w_sep 1, w_coh 2, d_al 1.8, d_sep 0.5, alpha 3, w_L 12, w_F 1


def _energy(params, x, y, theta, leader=0, u_goal=(1.0, 0.0), scale=0.0):
    x, y, theta = (jnp.asarray(v, jnp.float32) for v in (x, y, theta))
    il = jnp.arange(x.shape[0]) == leader
    return E.total_energy(x, y, theta, il, jnp.asarray(u_goal, jnp.float32), jnp.float32(scale), params)


def _grads(params, x, y, theta, leader=0, u_goal=(1.0, 0.0), scale=0.0):
    x, y, theta = (jnp.asarray(v, jnp.float32) for v in (x, y, theta))
    il = jnp.arange(x.shape[0]) == leader
    return E.energy_gradients(x, y, theta, il, jnp.asarray(u_goal, jnp.float32), jnp.float32(scale), params)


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


def test_cohesion_and_alignment_do_not_push_positions():
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-1.5, 1.5, (2, 15))
    theta = rng.uniform(-np.pi, np.pi, 15)
    params = P.replace(w_sep=0.0)  # only cohesion, alignment and the goal energy remain
    gx, gy, gt = _grads(params, x, y, theta, leader=3, scale=1.0)
    assert np.all(np.asarray(gx) == 0.0) and np.all(np.asarray(gy) == 0.0)
    assert np.abs(np.asarray(gt)).max() > 1e-2  # but they do turn the agents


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
