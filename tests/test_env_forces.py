"""The hand-derived forces equal jax.grad of the paper's energy (the reference path) to 1e-5."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from isli.env import make_params
from isli.env import energy as En
from isli.env.geometry import DENSE_PAIRS_ABOVE


def _both(params, x, y, theta, leader, u_goal, scale):
    x, y, theta = (jnp.asarray(v, jnp.float32) for v in (x, y, theta))
    il = jnp.arange(x.shape[0]) == leader
    args = (x, y, theta, il, jnp.asarray(u_goal, jnp.float32), jnp.float32(scale), params)
    return jax.jit(En.energy_gradients_by_hand)(*args), jax.jit(En.energy_gradients)(*args)


def _assert_equal(by_hand, autodiff):
    for a, b in zip(by_hand, autodiff):
        a, b = np.asarray(a), np.asarray(b)
        assert np.all(np.isfinite(a))
        np.testing.assert_allclose(a, b, atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("n", [2, 6, 19, DENSE_PAIRS_ABOVE + 2])
@pytest.mark.parametrize("rule", ["boid", "paper"])
def test_forces_by_hand_equal_autodiff_on_random_states(n, rule):
    params = make_params({"num_agents": n, "leader_rule": rule})
    rng = np.random.default_rng(n)
    for trial in range(5):
        spread = 0.3 + 0.5 * trial  # from crowded (every well active) to spread out
        x, y = rng.normal(0, spread, n), rng.normal(0, spread, n)
        theta = rng.uniform(-np.pi, np.pi, n)
        u = rng.normal(size=2)
        _assert_equal(*_both(params, x, y, theta, trial % n, u / np.linalg.norm(u), rng.uniform()))


def test_forces_by_hand_equal_autodiff_on_adversarial_states():
    params = make_params({"num_agents": 6})
    d_sep, d_al, d_coh = float(params.d_sep), float(params.d_al), float(params.d_coh)
    cases = [
        # two coincident agents (d = 0), one at exactly d_sep, one at exactly d_al, one at exactly d_coh
        (np.array([0.0, 0.0, d_sep, 0.0, d_al, d_coh]), np.array([0.0, 0.0, 0.0, d_al, 0.0, 0.0])),
        # every agent on one spot
        (np.zeros(6), np.zeros(6)),
        # a line at spacing just inside and outside the separation radius
        (np.arange(6) * (d_sep - 1e-4), np.zeros(6)),
        (np.arange(6) * (d_sep + 1e-4), np.zeros(6)),
        # far apart: no well is active
        (np.arange(6) * 10.0, np.zeros(6)),
    ]
    headings = [np.zeros(6), np.array([0.0, np.pi, 0.0, np.pi, 0.0, np.pi]), np.linspace(-np.pi, np.pi, 6)]
    for x, y in cases:
        for theta in headings:
            for leader in (0, 3):
                _assert_equal(*_both(params, x, y, theta, leader, (0.0, 1.0), 1.0))
                _assert_equal(*_both(params, x, y, theta, leader, (0.0, 0.0), 0.0))  # a still leader: u = 0


def test_separation_force_by_hand_worked_out():
    # two agents 0.25 m apart on x: z = 1 - 0.25/0.5 = 0.5, dE/dd = -w_sep z^2 / d_sep = -0.5,
    # so dE/dx_0 = -0.5 * (x_0 - x_1)/d = +0.5 for x_0 - x_1 = -0.25 (agent 0 is pushed to -x)
    params = make_params({"num_agents": 2})
    (gx, gy, _), _ = _both(params, [0.0, 0.25], [0.0, 0.0], [0.0, 0.0], 0, (1.0, 0.0), 0.0)
    np.testing.assert_allclose(np.asarray(gx), [0.5, -0.5], rtol=1e-6)
    np.testing.assert_allclose(np.asarray(gy), [0.0, 0.0], atol=1e-7)


def test_the_env_runs_the_same_on_either_force_path():
    from isli.env import reset, step_env

    for n in (6, 15):
        traj = {}
        for path in ("by_hand", "autodiff"):
            params = make_params({"num_agents": n, "forces": path})
            _, st = jax.jit(reset)(jax.random.PRNGKey(2), params)
            step = jax.jit(step_env)
            for t in range(50):
                _, st, _, _, _ = step(jax.random.PRNGKey(t), st, jnp.array([t % 13, 12 - t % 13]), params)
            traj[path] = np.asarray(st.p)
        np.testing.assert_allclose(traj["by_hand"], traj["autodiff"], atol=1e-4)


def test_a_bad_force_path_is_rejected_in_one_line():
    with pytest.raises(ValueError, match=r"env.forces = 'numeric' is invalid: must be one of \('by_hand', 'autodiff'\)"):
        make_params({"forces": "numeric"})


def test_the_force_path_names_a_config_may_hold_are_the_force_paths():
    from isli.env.energy import FORCE_PATHS
    from isli.env.fields import FORCE_PATH_NAMES

    assert tuple(FORCE_PATHS) == FORCE_PATH_NAMES
