"""The env's public API: shapes under jit/vmap, determinism, auto-reset, bookkeeping, config errors."""
import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from omegaconf import OmegaConf

import isli.env as E
from isli.env import EnvConfig, EnvParams, EnvState, Graph, action_to_velocity, make_params, reset, step, step_env

RESET, STEP, STEP_ENV = jax.jit(reset), jax.jit(step), jax.jit(step_env)  # one compile per N, shared
INFO_KEYS = {"terminated", "truncated", "reached_goal", "prober_lost", "leader", "q", "r_mli", "r_ld", "r_as",
             "episode_return", "episode_length", "leader_share", "argmax_correct", "final_obs"}


def test_public_names():
    for name in ("EnvParams", "EnvState", "Graph", "make_params", "reset", "step", "step_env", "observe",
                 "action_to_velocity", "NUM_ACTIONS"):
        assert hasattr(E, name)
    assert E.NUM_ACTIONS == 13


def _batched_step(params, batch):
    keys = jax.random.split(jax.random.PRNGKey(0), batch)
    obs, st = jax.jit(jax.vmap(reset, (0, None)))(keys, params)
    act = jnp.tile(jnp.array([3, 9], jnp.int32), (batch, 1))
    return obs, st, jax.jit(jax.vmap(step, (0, 0, 0, None)))(keys, st, act, params)


@pytest.mark.parametrize("n", [6, 15, 19])
def test_shapes_and_dtypes_under_jit_and_vmap(n):
    params = make_params({"num_agents": n})
    obs0, st, (obs, st2, r, done, info) = _batched_step(params, 3)
    for o in (obs0, obs, info["final_obs"]):
        assert isinstance(o, Graph)
        assert o.nodes.shape == (3, n + 1, 2) and o.nodes.dtype == jnp.float32
        assert o.node_mask.shape == (3, n + 1) and o.node_mask.dtype == jnp.bool_
        assert o.edges.shape == (3, n + 1, n + 1) and o.edges.dtype == jnp.float32
        assert o.globals.shape == (3, 8) and o.globals.dtype == jnp.float32
        assert o.k.shape == (3,) and o.k.dtype == jnp.float32
    assert isinstance(st2, EnvState) and st2.p.shape == (3, n, 2) and st2.q.dtype == jnp.int32
    assert r.shape == (3,) and r.dtype == jnp.float32 and done.shape == (3,) and done.dtype == jnp.bool_
    assert set(info) == INFO_KEYS and info["q"].shape == (3, n)
    for leaf in jax.tree_util.tree_leaves((obs, st2, r, info)):
        assert np.all(np.isfinite(np.asarray(leaf, np.float64)))


def test_vmap_of_vmap_over_seeds_and_envs():
    params = make_params({"num_agents": 6})
    keys = jax.random.split(jax.random.PRNGKey(0), 6).reshape(2, 3, 2)
    obs, st = jax.jit(jax.vmap(jax.vmap(reset, (0, None)), (0, None)))(keys, params)
    act = jnp.full((2, 3, 2), 6, jnp.int32)
    obs2, st2, r, d, info = jax.jit(jax.vmap(jax.vmap(step, (0, 0, 0, None)), (0, 0, 0, None)))(keys, st, act, params)
    assert obs2.edges.shape == (2, 3, 7, 7) and r.shape == (2, 3) and info["q"].shape == (2, 3, 6)
    # vmap equals a loop
    o1, s1, r1, _, _ = STEP(keys[1, 2], jax.tree_util.tree_map(lambda x: x[1, 2], st), act[1, 2], params)
    np.testing.assert_allclose(np.asarray(s1.p), np.asarray(st2.p[1, 2]), atol=1e-6)
    assert float(r1) == pytest.approx(float(r[1, 2]), abs=1e-5)


def _rollout(params, key, steps=30):
    obs, st = RESET(key, params)
    ps, rs = [], []
    for k in jax.random.split(key, steps):
        a = jax.random.randint(k, (2,), 0, 13)
        obs, st, r, d, info = STEP(k, st, a, params)
        ps.append(st.p)
        rs.append(r)
    return st, (jnp.stack(ps), jnp.stack(rs))


def test_same_key_same_trajectory_and_different_keys_differ():
    params = make_params({"num_agents": 6, "obs_noise_std": 0.01})
    _, (p_a, r_a) = _rollout(params, jax.random.PRNGKey(3))
    _, (p_b, r_b) = _rollout(params, jax.random.PRNGKey(3))
    _, (p_c, _) = _rollout(params, jax.random.PRNGKey(4))
    np.testing.assert_array_equal(np.asarray(p_a), np.asarray(p_b))
    np.testing.assert_array_equal(np.asarray(r_a), np.asarray(r_b))
    assert np.abs(np.asarray(p_a) - np.asarray(p_c)).max() > 0.1


def test_auto_reset_on_truncation_with_episode_bookkeeping():
    params = make_params({"num_agents": 6, "max_steps": 3})
    obs, st = RESET(jax.random.PRNGKey(0), params)
    f = STEP
    rewards = []
    for t in range(3):
        obs, st, r, done, info = f(jax.random.PRNGKey(10 + t), st, jnp.array([6, 6], jnp.int32), params)
        rewards.append(float(r))
        assert bool(done) == (t == 2)
    assert bool(info["truncated"]) and not bool(info["terminated"])
    assert int(info["episode_length"]) == 3
    assert float(info["episode_return"]) == pytest.approx(sum(rewards), rel=1e-5)
    assert float(info["final_obs"].k) == 3.0  # the terminal observation, for bootstrapping
    assert int(st.k) == 0 and float(obs.k) == 0.0 and int(st.ep_length) == 0 and float(st.ep_return) == 0.0
    assert int(st.q.sum()) == 0


def test_termination_when_the_prober_strays_and_when_the_flock_arrives():
    params = make_params({"num_agents": 6})
    assert float(params.goal_tol) == 0.0  # the paper: only the prober straying, or K steps, ends an episode
    _, st = RESET(jax.random.PRNGKey(0), params)
    lost = st.replace(p_p=st.p.mean(0) + jnp.array([12.0, 0.0]))
    _, _, _, done, info = STEP_ENV(jax.random.PRNGKey(1), lost, jnp.array([6, 6]), params)
    assert bool(done) and bool(info["terminated"]) and bool(info["prober_lost"]) and not bool(info["truncated"])
    arrived = st.replace(goal=st.p.mean(0))
    _, _, _, done, info = STEP_ENV(jax.random.PRNGKey(1), arrived, jnp.array([6, 6]), params)
    assert not bool(done) and not bool(info["reached_goal"])  # at its goal the flock goes on; so does the episode
    with_option = make_params({"num_agents": 6, "goal_tol": 1.0})  # the option: arrival ends the episode
    _, _, _, done, info = STEP_ENV(jax.random.PRNGKey(1), arrived, jnp.array([6, 6]), with_option)
    assert bool(done) and bool(info["terminated"]) and bool(info["reached_goal"]) and not bool(info["prober_lost"])
    _, _, _, done, info = STEP_ENV(jax.random.PRNGKey(1), st, jnp.array([6, 6]), with_option)
    assert not bool(done)


def test_leader_share_and_interaction_counts():
    params = make_params({"num_agents": 6, "max_steps": 1})
    _, st = RESET(jax.random.PRNGKey(0), params)
    leader = int(st.leader)
    st = st.replace(q=jnp.zeros(6, jnp.int32).at[leader].set(3).at[(leader + 1) % 6].set(1))
    _, _, _, done, info = STEP(jax.random.PRNGKey(1), st, jnp.array([6, 6]), params)
    assert bool(done)
    q = np.asarray(info["q"])
    assert float(info["leader_share"]) == pytest.approx(q[leader] / q.sum())
    _, st0 = RESET(jax.random.PRNGKey(0), params)
    _, _, _, _, info0 = STEP(jax.random.PRNGKey(1), st0, jnp.array([6, 6]), params)
    assert int(info0["q"].sum()) == 0  # spawned 3-5 m away, the prober touches no one in its first step
    assert float(info0["leader_share"]) == 0.0  # ... and a share of no interactions is 0, not 0/0


def test_the_leader_is_uniform_over_agents():
    params = make_params({"num_agents": 6})
    leaders = jax.jit(jax.vmap(lambda k: reset(k, params)[1].leader))(jax.random.split(jax.random.PRNGKey(0), 6000))
    counts = np.bincount(np.asarray(leaders), minlength=6)
    assert counts.min() > 850 and counts.max() < 1150  # 1000 +- 4.7 sigma


def test_spawn_geometry():
    params = make_params({"num_agents": 19})
    st = jax.jit(jax.vmap(lambda k: reset(k, params)[1]))(jax.random.split(jax.random.PRNGKey(0), 200))
    r = np.linalg.norm(np.asarray(st.p), axis=-1)
    assert r.max() <= 0.8 * np.sqrt(19 / 15) + 1e-6
    g = np.linalg.norm(np.asarray(st.goal), axis=-1)
    assert g.min() >= 8.0 and g.max() <= 15.0
    d = np.linalg.norm(np.asarray(st.p_p), axis=-1)
    assert d.min() >= 3.0 and d.max() <= 5.0
    # the prober spawns ahead of the flock: its bearing is the goal's +- pi/4 (prober_bearing_spread)
    off = np.angle(np.exp(1j * (np.arctan2(st.p_p[:, 1], st.p_p[:, 0]) - np.arctan2(st.goal[:, 1], st.goal[:, 0]))))
    assert np.abs(off).max() <= np.pi / 4 + 1e-5 and np.abs(off).max() > np.pi / 5  # fills the whole wedge
    everywhere = make_params({"num_agents": 19, "prober_bearing_spread": np.pi})
    st = jax.jit(jax.vmap(lambda k: reset(k, everywhere)[1]))(jax.random.split(jax.random.PRNGKey(0), 200))
    off = np.angle(np.exp(1j * (np.arctan2(st.p_p[:, 1], st.p_p[:, 0]) - np.arctan2(st.goal[:, 1], st.goal[:, 0]))))
    assert np.abs(off).max() > 0.9 * np.pi  # spread pi: any bearing, behind the flock included


# ------------------------------------------------------------------------------ actions
def test_action_to_velocity_values_and_errors():
    np.testing.assert_allclose(np.asarray(action_to_velocity(np.array([0, 12]))), [-0.3, 0.3], rtol=1e-6)
    np.testing.assert_allclose(np.asarray(action_to_velocity(jnp.array([6, 7]))), [0.0, 0.05], atol=1e-7)
    for bad in ([13, 0], [-1, 6], [2.5, 3]):
        with pytest.raises(ValueError, match=r"0\.\.12"):
            action_to_velocity(np.array(bad))
    with pytest.raises(ValueError, match="13"):
        action_to_velocity([13, 0])
    # under jit the value cannot be checked, so it is clipped
    clipped = jax.jit(action_to_velocity)(jnp.array([20, -3]))
    np.testing.assert_allclose(np.asarray(clipped), [0.3, -0.3], rtol=1e-6)


def test_step_rejects_a_concrete_out_of_range_action():
    params = make_params({"num_agents": 6})
    _, st = RESET(jax.random.PRNGKey(0), params)
    with pytest.raises(ValueError, match="out of range"):
        step_env(jax.random.PRNGKey(0), st, jnp.array([14, 0]), params)


def test_the_prober_moves_in_its_own_frame():
    params = make_params({"num_agents": 6})
    _, st = RESET(jax.random.PRNGKey(0), params)
    st = st.replace(theta_p=jnp.float32(np.pi / 2), p_p=jnp.array([50.0, 50.0]))  # far from everyone
    far = params.replace(term_dist=1e3)
    _, st1, _, _, _ = STEP_ENV(jax.random.PRNGKey(0), st, jnp.array([12, 6]), far)  # 0.3 m/s "forward"
    np.testing.assert_allclose(np.asarray(st1.p_p - st.p_p), [0.0, 0.3 * 0.05], atol=1e-6)
    assert float(st1.theta_p) == pytest.approx(np.pi / 2, abs=1e-5)
    _, st2, _, _, _ = STEP_ENV(jax.random.PRNGKey(0), st, jnp.array([6, 12]), far)  # "left" in its frame
    np.testing.assert_allclose(np.asarray(st2.p_p - st.p_p), [-0.3 * 0.05, 0.0], atol=1e-6)
    assert float(st2.theta_p) == pytest.approx(np.pi, abs=1e-5) or float(st2.theta_p) == pytest.approx(-np.pi, abs=1e-5)
    _, st3, _, _, _ = STEP_ENV(jax.random.PRNGKey(0), st, jnp.array([6, 6]), far)  # still: heading kept
    assert float(st3.theta_p) == pytest.approx(np.pi / 2, abs=1e-6)


# ------------------------------------------------------------------------------ config
def test_make_params_accepts_dataclass_dict_and_dictconfig():
    a = make_params(EnvConfig(num_agents=7))
    b = make_params({"num_agents": 7})
    c = make_params(OmegaConf.create({"num_agents": 7}))
    d = make_params(OmegaConf.structured(EnvConfig(num_agents=7)))
    for p in (a, b, c, d):
        assert isinstance(p, EnvParams) and p.num_agents == 7 and p.hide_mask.shape == (7,)
        assert p.sensing_radius == float("inf")
    assert make_params({"hide_agents": "1, 6"}).hide_mask.tolist() == [i in (1, 6) for i in range(15)]


@pytest.mark.parametrize(
    "field,value",
    [("num_agents", 1), ("num_agents", 0), ("d_coh", -1.0), ("d_al", 0.0), ("d_sep", -0.5), ("r_p", 0.0),
     ("r_p", -0.3), ("v_max", -0.1), ("prober_v_max", -0.3), ("dt", 0.0), ("dt", -0.05), ("num_substeps", 0),
     ("max_steps", 0), ("term_dist", 0.0), ("nrp_scale", 0.0), ("nrp_scale", -1.0), ("mli_mask", "always"), ("alpha", 0.5), ("obs_noise_std", -1.0), ("sensing_radius", 0.0),
     ("leader_rule", "tyrant"), ("hide_agents", "3,99"), ("hide_agents", "a,b"), ("hide_step", -2),
     ("goal_dist_max", 1.0), ("num_agents", 2.5), ("w_L", -1.0), ("K_p", float("nan")),
     ("prober_bearing_spread", -0.1), ("prober_bearing_spread", 4.0), ("boid_arrive_share", 1.5),
     ("boid_arrive_share", -0.1)],
)
def test_bad_config_values_raise_a_clear_error(field, value):
    with pytest.raises(ValueError) as err:
        make_params({field: value})
    msg = str(err.value)
    assert field in msg and ("must" in msg)


def test_unknown_config_key_is_named():
    with pytest.raises(ValueError, match="v_maxx"):
        make_params({"v_maxx": 0.3})


def test_config_defaults_match_params_defaults_and_yaml_files():
    cfg = dataclasses.asdict(EnvConfig())
    p = EnvParams()
    # the schema and EnvParams() are both set C; they differ only in how "unbounded" is written (null, inf)
    differ = {name: (value, getattr(p, name)) for name, value in cfg.items() if hasattr(p, name)
              and getattr(p, name) != value}
    assert differ == {"sensing_radius": (None, float("inf"))} and (p.r_p, p.push_cap) == (0.15, 0.5)
    assert set(cfg) == {f.name for f in dataclasses.fields(EnvParams)} - {"hide_mask", "leader_mixture"} | {"hide_agents"}
    a = OmegaConf.to_container(OmegaConf.load("conf/env/isli.yaml"))
    assert a == {"defaults": ["/schema_env@_here_", "_self_"]}  # a default lives once, in the schema: isli.yaml restates none
    a = cfg
    overlays = {"isli_set_a": {"r_p": 0.3, "push_cap": None}, "isli_strong_leader": {"w_L": 25.0, "K_La": 0.0}}
    for name, changes in overlays.items():
        y = OmegaConf.to_container(OmegaConf.load(f"conf/env/{name}.yaml"))
        assert y.pop("defaults") == ["isli", "_self_"] and y == changes  # overlays state only what they change
        make_params({**a, **y})
    for f in ("conf/env/isli_set_a.yaml", "conf/env/isli_strong_leader.yaml"):
        lines = [ln for ln in open(f) if ln and not ln.startswith(("#", " ", "defaults")) and ln.strip()]
        assert all("#" in ln for ln in lines), f  # every key carries its comment


def test_one_compile_serves_a_sweep_over_traced_parameters():
    params = make_params({"num_agents": 6})
    _, st = RESET(jax.random.PRNGKey(0), params)
    f = STEP_ENV
    f(jax.random.PRNGKey(0), st, jnp.array([6, 6]), params)
    before = f._cache_size()
    for change in ({"v_max": 0.5}, {"w_L": 25.0, "K_La": 0.0}, {"r_p": 0.4, "w_mli": 1.0}):
        f(jax.random.PRNGKey(0), st, jnp.array([6, 6]), params.replace(**change))
    assert f._cache_size() == before
    # and a vmapped sweep over v_max runs in one call
    v = jnp.array([0.23, 0.3, 0.5])
    pb = jax.vmap(lambda x: params.replace(v_max=x))(v)
    sts = jax.tree_util.tree_map(lambda x: jnp.stack([x] * 3), st)
    _, st2, _, _, _ = jax.jit(jax.vmap(step_env, (None, 0, None, 0)))(jax.random.PRNGKey(0), sts, jnp.array([6, 6]), pb)
    assert not np.allclose(np.asarray(st2.p[0]), np.asarray(st2.p[2]))


@pytest.mark.parametrize("q,leader,expected", [
    ([0, 0, 0], 1, 0.0),      # no contact: nothing identified
    ([3, 5, 1], 1, 1.0),      # the leader is the most touched
    ([3, 5, 1], 0, 0.0),      # another agent is
    ([5, 5, 1], 0, 0.5),      # tied with one other: half a hit, the expectation of a fair tie-break
    ([2, 2, 2], 2, 1 / 3),
])
def test_argmax_correct_by_hand(q, leader, expected):
    params = make_params({"num_agents": 3})
    _, st = RESET(jax.random.PRNGKey(0), params)
    far = st.p.mean(0) + jnp.array([5.0, 0.0])  # the prober touches nobody in this step
    st = st.replace(q=jnp.asarray(q, jnp.int32), leader=jnp.int32(leader), p_p=far)
    _, _, _, _, info = STEP_ENV(jax.random.PRNGKey(1), st, jnp.array([6, 6]), params)
    assert float(info["argmax_correct"]) == pytest.approx(expected, rel=1e-6)
