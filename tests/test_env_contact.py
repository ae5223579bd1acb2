"""isli/env/contact.py: the prober's push on the agents (eq. force_model), its recoil and the push cap, against
values worked out by hand."""
import jax.numpy as jnp
import numpy as np
import pytest

from isli.env import contact as C
from isli.env import dynamics as D
from isli.env import make_params

SET_A = {"r_p": 0.3, "push_cap": None}  # the paper's unbounded 1/d push (docs/design.md set A)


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
