"""The observation graph: NRP, IO edges, graph-level features, masking and noise."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from isli.env import make_params, observe, reset, step_env
from isli.env import observation as O

P = make_params()


def _graph(p, p_prev, p_p, theta_p, q, visible, params=P, k=5):
    return O.build_graph(jnp.asarray(p, jnp.float32), jnp.asarray(p_prev, jnp.float32), jnp.asarray(p_p, jnp.float32),
                         jnp.float32(theta_p), jnp.asarray(q, jnp.int32), jnp.asarray(visible, bool), k, params)


def test_nrp_is_the_offset_in_the_prober_frame_over_term_dist():
    p = np.array([[3.0, 4.0], [0.0, 0.0]])
    g = _graph(p, p, [0.0, 0.0], np.pi / 2, [0, 0], [True, True])
    # the prober faces +y: world (3, 4) is 4 m ahead and 3 m to its right -> (4, -3) / 10
    np.testing.assert_allclose(np.asarray(g.nodes[0]), [0.4, -0.3], atol=1e-6)
    np.testing.assert_allclose(np.asarray(g.nodes[2]), [0.0, 0.0])  # the prober's own row


def test_nrp_at_a_one_metre_scale_is_the_offset_itself():
    p = np.array([[3.0, 4.0], [0.1, 0.05]])
    g = _graph(p, p, [0.0, 0.0], np.pi / 2, [0, 0], [True, True], params=make_params({"nrp_scale": 1.0}))
    # as above, by hand: (4, -3) and (0.05, -0.1) m in the prober frame, divided by 1 m
    np.testing.assert_allclose(np.asarray(g.nodes[:2]), [[4.0, -3.0], [0.05, -0.1]], atol=1e-6)


def test_edge_features_are_exactly_one_plus_the_ratio():
    q = np.array([1, 2, 3, 0])
    g = _graph(np.zeros((4, 2)), np.zeros((4, 2)), [1.0, 1.0], 0.0, q, [True] * 4)
    e = np.asarray(g.edges)
    np.testing.assert_array_equal(e[:4, 4], (1 + q / 6).astype(np.float32))
    np.testing.assert_array_equal(e[:4, :4], np.ones((4, 4)))  # swarm-swarm and self edges
    np.testing.assert_array_equal(e[4], [0, 0, 0, 0, 1])  # no prober -> swarm edges, prober self edge
    assert np.asarray(g.node_mask).all()


def test_zero_interactions_give_edge_feature_one():
    g = _graph(np.zeros((4, 2)), np.zeros((4, 2)), [0.0, 0.0], 0.0, [0, 0, 0, 0], [True] * 4)
    np.testing.assert_array_equal(np.asarray(g.edges[:4, 4]), np.ones(4))
    for leaf in jax.tree_util.tree_leaves(g):
        assert np.all(np.isfinite(np.asarray(leaf, np.float32)))


def test_translation_features_hand_values():
    # a square moving +x by 0.01 m per 0.05 s step: speed 0.2, no spread, full alignment, no rotation
    base = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    now = base + [0.01, 0.0]
    w = jnp.ones(4)
    args = (jnp.asarray(now, jnp.float32), jnp.asarray(base, jnp.float32), w, 0.05)
    assert float(O.mean_speed(*args, 0.0)) == pytest.approx(0.2, rel=1e-4)
    assert float(O.speed_variance(*args, 0.0)) == pytest.approx(0.0, abs=1e-8)
    assert float(O.centroid_speed(*args, 0.0)) == pytest.approx(0.2, rel=1e-4)
    assert float(O.swarm_direction(*args, 0.0)) == pytest.approx(0.0, abs=1e-6)
    assert float(O.swarm_direction(*args, np.pi / 2)) == pytest.approx(-0.5, abs=1e-6)  # +x is the prober's right
    assert float(O.directional_alignment(*args, 0.0)) == pytest.approx(1.0, abs=1e-6)
    assert float(O.alignment_variance(*args, 0.0)) == pytest.approx(0.0, abs=1e-8)
    assert float(O.angular_momentum(*args, 0.0)) == pytest.approx(0.0, abs=1e-6)
    assert float(O.rotational_tendency(*args, 0.0)) == pytest.approx(0.0, abs=1e-6)


def test_rotation_features_hand_values():
    # 8 agents on the unit circle turning CCW by 0.01 rad per step about their centroid (the origin)
    phi = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    prev = np.stack([np.cos(phi), np.sin(phi)], -1)
    now = np.stack([np.cos(phi + 0.01), np.sin(phi + 0.01)], -1)
    args = (jnp.asarray(now, jnp.float32), jnp.asarray(prev, jnp.float32), jnp.ones(8), 0.05)
    # (p_i - C_prev) x v_i = sin(0.01) / dt ; r_hat x v_hat = cos(0.005)
    assert float(O.angular_momentum(*args, 0.0)) == pytest.approx(np.sin(0.01) / 0.05, rel=1e-3)
    assert float(O.rotational_tendency(*args, 0.0)) == pytest.approx(np.cos(0.005), rel=1e-4)
    assert float(O.mean_speed(*args, 0.0)) == pytest.approx(2 * np.sin(0.005) / 0.05, rel=1e-3)
    assert float(O.centroid_speed(*args, 0.0)) == pytest.approx(0.0, abs=1e-4)
    # clockwise flips the sign
    args_cw = (jnp.asarray(prev, jnp.float32), jnp.asarray(now, jnp.float32), jnp.ones(8), 0.05)
    assert float(O.rotational_tendency(*args_cw, 0.0)) == pytest.approx(-np.cos(0.005), rel=1e-4)


def test_masked_agents_vanish_and_do_not_change_the_visible_features():
    rng = np.random.default_rng(0)
    n = 9
    p_prev = rng.normal(size=(n, 2))
    p = p_prev + rng.normal(scale=0.02, size=(n, 2))
    q = rng.integers(0, 20, n)
    vis = np.ones(n, bool)
    vis[[1, 6]] = False
    full = _graph(p, p_prev, [0.3, -0.2], 0.7, q, vis)
    sub = _graph(p[vis], p_prev[vis], [0.3, -0.2], 0.7, q[vis], np.ones(vis.sum(), bool))
    keep = np.r_[np.flatnonzero(vis), n]
    np.testing.assert_allclose(np.asarray(full.nodes)[keep], np.asarray(sub.nodes), atol=1e-6)
    np.testing.assert_allclose(np.asarray(full.edges)[np.ix_(keep, keep)], np.asarray(sub.edges), atol=1e-6)
    np.testing.assert_allclose(np.asarray(full.globals), np.asarray(sub.globals), atol=1e-5)
    # hidden rows are zero, and hidden rows/columns of the edges are zero
    assert not np.asarray(full.node_mask)[[1, 6]].any() and np.asarray(full.node_mask)[-1]
    np.testing.assert_array_equal(np.asarray(full.nodes)[[1, 6]], 0.0)
    e = np.asarray(full.edges)
    assert np.all(e[[1, 6], :] == 0) and np.all(e[:, [1, 6]] == 0)
    # the IO normalisation is over the visible agents only
    np.testing.assert_allclose(e[keep[:-1], n], 1 + q[vis] / q[vis].sum(), rtol=1e-6)


@pytest.fixture(scope="module")
def hide_run():
    params = make_params({"num_agents": 6, "hide_step": 3, "hide_agents": "1,4", "prober_dist_min": 0.2,
                          "prober_dist_max": 0.4})
    obs, st = reset(jax.random.PRNGKey(0), params)
    f = jax.jit(step_env)
    out = [obs]
    infos = []
    for t in range(5):
        obs, st, r, d, info = f(jax.random.PRNGKey(t), st, jnp.array([7, 6], jnp.int32), params)
        out.append(obs)
        infos.append((st, info))
    return params, out, infos


def test_hide_mask_applies_from_hide_step_on(hide_run):
    _, obs, _ = hide_run
    for k, o in enumerate(obs):
        mask = np.asarray(o.node_mask)
        assert float(o.k) == k
        if k < 3:
            assert mask.all()
        else:
            assert mask.tolist() == [True, False, True, True, False, True, True]
            assert np.all(np.asarray(o.nodes)[[1, 4]] == 0)


def test_hidden_agents_drop_out_of_the_reward_normalisation(hide_run):
    from isli.env import reward as R

    params, _, infos = hide_run
    st, info = infos[-1]  # k = 5 >= hide_step
    vis = np.array([True, False, True, True, False, True])
    q = np.asarray(st.q)
    mix = np.asarray(R.interaction_mixture(jnp.asarray(q), jnp.asarray(vis)))
    assert mix[~vis].sum() == 0 and mix.sum() == pytest.approx(1.0, rel=1e-6)
    base = 4 * mix[int(st.leader)] - 1  # N_visible = 4
    # the distance mask: 1 if the prober-leader distance did not grow over this step, else 1/4
    closer = float(st.d_leader_prev) <= float(infos[-2][0].d_leader_prev)
    assert float(info["r_mli"]) == pytest.approx(base if closer else base / 4, rel=1e-5)


def test_sensing_radius_hides_far_agents():
    params = make_params({"sensing_radius": 2.0, "num_agents": 3})
    p = np.array([[1.0, 0.0], [3.0, 0.0], [0.0, 1.9]])
    vis = O.visible_agents(jnp.asarray(p, jnp.float32), jnp.zeros(2), 0, params)
    assert np.asarray(vis).tolist() == [True, False, True]


def test_observation_noise_perturbs_only_what_the_prober_sees():
    params = make_params({"obs_noise_std": 0.05})
    obs0, st0 = reset(jax.random.PRNGKey(1), make_params())
    obs1, st1 = reset(jax.random.PRNGKey(1), params)
    np.testing.assert_array_equal(np.asarray(st0.p), np.asarray(st1.p))  # the physics is untouched
    diff = np.asarray(obs1.nodes - obs0.nodes)[:-1] * float(params.term_dist)
    assert 0.01 < diff.std() < 0.1
    np.testing.assert_array_equal(np.asarray(st0.p_obs), np.asarray(st0.p))  # std 0: exact
    obs2, _ = reset(jax.random.PRNGKey(1), params)
    np.testing.assert_array_equal(np.asarray(obs1.nodes), np.asarray(obs2.nodes))  # same key, same noise


def test_no_nan_for_degenerate_states():
    """Fuzz: coincident agents, prober on an agent, zero and huge counts, all hidden."""
    params = make_params({"num_agents": 6})
    _, st = reset(jax.random.PRNGKey(0), params)
    rng = np.random.default_rng(0)
    f = jax.jit(step_env)
    obs_f = jax.jit(observe)
    cases = []
    for c in range(24):
        kind = c % 4
        p = rng.normal(scale=[1e-3, 0.5, 2.0, 0.0][kind], size=(6, 2))
        p_p = p[rng.integers(6)] if kind in (0, 3) else rng.normal(size=2)
        q = [np.zeros(6), rng.integers(0, 5000, 6), np.zeros(6), np.full(6, 4000)][kind].astype(np.int32)
        cases.append(st.replace(p=jnp.asarray(p, jnp.float32), p_obs=jnp.asarray(p, jnp.float32),
                                p_obs_prev=jnp.asarray(p, jnp.float32), p_p=jnp.asarray(p_p, jnp.float32),
                                q=jnp.asarray(q), theta=jnp.asarray(rng.uniform(-4, 4, 6), jnp.float32)))
    hidden = params.replace(hide_step=0, hide_mask=jnp.ones(6, bool))
    for s in cases:
        for prm in (params, hidden):
            for tree in (obs_f(s, prm), f(jax.random.PRNGKey(0), s, jnp.array([0, 12], jnp.int32), prm)):
                for leaf in jax.tree_util.tree_leaves(tree):
                    assert np.all(np.isfinite(np.asarray(leaf, np.float64)))
