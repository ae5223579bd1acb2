"""The JAX step agrees with the independent NumPy reference (tests/reference_numpy.py) over 100 steps.

Tolerances (float32 JAX vs float64 NumPy, 400 Euler substeps): positions, headings and the
prober within 2e-4 (m, rad), rewards within 2e-4, node features within 1e-4, graph-level
features within 1e-3, interaction counts and termination flags exactly. Observed errors are
about 1e-5.
"""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from isli.env import make_params, reset, step_env
from reference_numpy import RefState, ref_observation, ref_step

STEP_ENV = jax.jit(step_env)


def _to_ref(st):
    f64 = lambda x: np.asarray(x, np.float64)  # noqa: E731
    return RefState(p=f64(st.p), theta=f64(st.theta), p_p=f64(st.p_p), theta_p=float(st.theta_p), integ=f64(st.integ),
                    goal=f64(st.goal), leader=int(st.leader), q=np.asarray(st.q, np.int64), v_cmd=f64(st.v_cmd),
                    d_leader_prev=float(st.d_leader_prev), p_obs=f64(st.p), k=int(st.k))


@pytest.mark.parametrize("rule,n,contact", [("boid", 15, {}), ("paper", 6, {}),
                                            ("boid", 15, {"r_p": 0.3, "push_cap": None})])
def test_jax_step_matches_the_numpy_reference_for_100_steps(rule, n, contact):
    params = make_params({"leader_rule": rule, "num_agents": n, **contact})
    _, st = jax.jit(reset)(jax.random.PRNGKey(3), params)
    # start the prober 0.1 m from an agent so that it pushes agents and counts interactions
    p_p = st.p[0] + jnp.array([0.1, 0.0])
    st = st.replace(p_p=p_p, d_leader_prev=jnp.linalg.norm(p_p - st.p[st.leader]))
    ref = _to_ref(st)
    worst = dict(p=0.0, theta=0.0, p_p=0.0, r=0.0, nodes=0.0, glob=0.0)
    for t in range(100):
        action = np.array([t % 13, (3 * t + 5) % 13])
        p_prev = ref.p.copy()
        obs, st, r, done, info = STEP_ENV(jax.random.PRNGKey(t), st, jnp.asarray(action, jnp.int32), params)
        ref, out = ref_step(ref, action, params, rule)
        nodes, edges, glob = ref_observation(ref.p, p_prev, ref.p_p, ref.theta_p, ref.q, params, float(params.dt))
        dth = np.angle(np.exp(1j * (np.asarray(st.theta, np.float64) - ref.theta)))
        worst["p"] = max(worst["p"], np.abs(np.asarray(st.p) - ref.p).max())
        worst["theta"] = max(worst["theta"], np.abs(dth).max())
        worst["p_p"] = max(worst["p_p"], np.abs(np.asarray(st.p_p) - ref.p_p).max())
        worst["r"] = max(worst["r"], abs(float(r) - out["reward"]), abs(float(info["r_mli"]) - out["r_mli"]))
        worst["nodes"] = max(worst["nodes"], np.abs(np.asarray(obs.nodes) - nodes).max())
        worst["glob"] = max(worst["glob"], np.abs(np.asarray(obs.globals) - glob).max())
        np.testing.assert_array_equal(np.asarray(st.q), ref.q)
        np.testing.assert_allclose(np.asarray(obs.edges), edges, atol=1e-6)
        assert bool(info["terminated"]) == out["terminated"] and bool(info["truncated"]) == out["truncated"]
    assert ref.q.sum() > 0, "the test should exercise the interaction force"
    tol = dict(p=2e-4, theta=2e-4, p_p=2e-4, r=2e-4, nodes=1e-4, glob=1e-3)
    assert all(worst[k] < tol[k] for k in tol), worst
