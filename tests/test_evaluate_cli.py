"""The evaluation: rollouts agree with the env, action repeat and disconnection, the CLI end to end
(record, index, rerun skip, multirun merge) and clear errors for bad input.

Sizes are tiny (N in {6, 8}, 2 speeds, 2 episodes of 32 steps): compiling one rollout program per N
is what costs time here, so every test reuses the same few programs (an in-memory cache in this
process, and a persistent XLA cache shared with the CLI subprocesses).
"""
from __future__ import annotations

import json
import shutil

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from behaviour_pin import check_pinned, evaluation_fingerprint
from conftest import ROOT, compose_eval, run_cli
from eval_fixtures import EPISODE_STEPS
from isli import env as isli_env
from isli.evaluate.config import register_eval_configs
from isli.probers.program import episode_streams
from isli.evaluate.rollout import episode_keys, evaluate_policy
from isli.probers.policy import scripted_policy
from isli.runs.record import RunRecord, run_index

pytestmark = pytest.mark.e2e  # the tier of this file: most of its tests launch commands or evaluate end to end

register_eval_configs()



K = EPISODE_STEPS  # steps per test episode
N = 6
TINY = ("eval.v_max=[0.3,0.5]", "eval.episodes=2", "eval.estimator.fit_num_agents=[6,8]",
        "eval.estimator.fit_episodes=2", "progress=false", "eval.probers=[learned]",  # references: test_probers_scripted
        f"eval.env.max_steps={EPISODE_STEPS}")  # the default is the env's full 100 s


def cli(*args, root, cache):
    return run_cli("isli.evaluate", *args, f"output_root={root}", cwd=root, timeout=600,
                   env_extra={"ISLI_JAX_CACHE": str(cache)})


def env_params(**kw):
    return isli_env.make_params({"num_agents": N, "max_steps": K, **kw})


# ------------------------------------------------------------------------------------------- rollout
def test_rollout_agrees_with_stepping_the_env_by_hand():
    params = env_params()
    policy = scripted_policy("random", params)
    key = jax.random.PRNGKey(3)
    out = evaluate_policy(policy, None, params, [0.3, 0.45], 2, key, batch_size=4)
    assert out.counts.shape == (1, 2, 2, K, N) and out.proportions.shape == (1, 2, 2, K, N)
    step = jax.jit(isli_env.step_env)
    for vi, v in enumerate([0.3, 0.45]):
        for e in range(2):
            k_reset, _, k_env, k_pol = episode_streams(episode_keys(key, [e])[0])
            p = params.replace(v_max=jnp.float32(v))
            obs, state = isli_env.reset(k_reset, p)
            assert int(state.leader) == out.leader[0, vi, e]
            ret = 0.0
            for t in range(8):
                action = jax.random.randint(jax.random.fold_in(k_pol, t), (2,), 0, isli_env.NUM_ACTIONS, jnp.int32)
                obs, state, reward, done, _ = step(jax.random.fold_in(k_env, t), state, action, p)
                ret += float(reward)
                np.testing.assert_array_equal(np.asarray(state.q), out.counts[0, vi, e, t])
                np.testing.assert_array_equal(np.asarray(obs.node_mask[:-1]), out.visible[0, vi, e, t])
                np.testing.assert_array_equal(np.asarray(action), out.actions[0, vi, e, t])
                assert not bool(done)
    # the same swarm for every speed index of an episode, different swarms for different episodes
    assert out.leader[0, 0, 0] == out.leader[0, 1, 0]


def test_chunking_does_not_change_episodes():
    params = env_params()
    policy = scripted_policy("random", params)
    key = jax.random.PRNGKey(5)
    whole = evaluate_policy(policy, None, params, [0.3], 4, key, batch_size=4)
    parts = [evaluate_policy(policy, None, params, [0.3], 2, key, first_episode=f, batch_size=4) for f in (0, 2)]
    np.testing.assert_array_equal(whole.counts, np.concatenate([p.counts for p in parts], axis=2))
    np.testing.assert_allclose(whole.returns, np.concatenate([p.returns for p in parts], axis=2), rtol=1e-6)


def test_action_repeat_holds_each_action_and_disconnection_hides_the_chosen_agents():
    params = env_params()
    policy = scripted_policy("random", params)
    hide = 9  # env step index from which the agents vanish
    out = evaluate_policy(policy, None, params, [0.3], 4, jax.random.PRNGKey(1), batch_size=4, action_repeat=4,
                          hide_step=hide, hide_followers=2)
    acts = out.actions[0, 0]  # (E, K, 2)
    blocks = acts.reshape(4, K // 4, 4, 2)
    assert (blocks == blocks[:, :, :1]).all(), "an action changed inside its 4-step hold"
    assert (blocks[:, 1:, 0] != blocks[:, :-1, 0]).any(axis=-1).all(), "actions never change between holds"
    hidden = out.hidden[0, 0]  # (E, N)
    assert (hidden.sum(-1) == 2).all()
    assert not hidden[np.arange(4), out.leader[0, 0]].any(), "the leader was hidden"
    vis = out.visible[0, 0]  # (E, K, N); row r is env step r + 1
    before, after = vis[:, : hide - 1], vis[:, hide - 1:]
    assert before.all(), "someone vanished before the hiding step"
    np.testing.assert_array_equal(after, np.broadcast_to(~hidden[:, None, :], after.shape))
    assert len({tuple(np.flatnonzero(h)) for h in hidden}) > 1, "the hidden followers are not drawn per episode"


def test_disconnection_recovery_time_definition():
    from isli.estimator.batch import recovery_times

    # the agents vanish from row 3 on (env step 4); row 2 holds the posterior just before
    p = np.array([[0.2, 0.93, 0.95, 0.40, 0.60, 0.95, 0.97],   # dips at the hiding, back above 0.9 two rows later
                  [0.2, 0.50, 0.60, 0.70, 0.30, 0.20, 0.10],   # 0.6 before; falls under it and never comes back
                  [0.2, 0.50, 0.95, 0.96, 0.97, 0.98, 0.99]])  # never below: recovery 0
    before, low, rec = recovery_times(p, np.array([7, 7, 7]), hide_row=3, dt=0.5)
    np.testing.assert_allclose(before, [0.95, 0.6, 0.95])
    np.testing.assert_allclose(low, [0.40, 0.1, 0.96])
    assert rec[0] == pytest.approx(1.0) and np.isinf(rec[1]) and rec[2] == 0.0
    _, _, short = recovery_times(p, np.array([3, 3, 3]), hide_row=3, dt=0.5)
    assert np.isnan(short).all()  # the episodes ended before the hiding


# ------------------------------------------------------------------------------------------- the CLI
def test_generalization_cli_end_to_end(trained, jax_cache):
    root, run_path = trained
    run_id = run_path.name
    args = ("+experiment=generalization", f"run={run_id}", "eval.num_agents=[6,8]", *TINY)
    result = cli(*args, root=root, cache=jax_cache)
    assert result.returncode == 0, result.stderr[-3000:]
    index = run_index(root)
    evals = index[(index["job_type"] == "eval") & (index["experiment"] == "generalization")]
    assert len(evals) == 1  # the trained run is shared with other test modules' evaluations
    row = evals.iloc[0]
    assert row["experiment"] == "generalization" and row["source_run"] == run_id and row["status"] == "completed"
    record = RunRecord(row["path"])
    assert record.path.parent.name == "evals" and record.path.name.startswith("generalization-")
    assert len(record.path.name.split("-")[-1]) == 10
    surface = record.read_table("surface.parquet")
    assert len(surface) == 4 * 2  # 2 N x 2 speeds x 2 trained seeds
    assert set(surface["num_agents"]) == {6, 8} and set(surface["seed"]) == {0, 1}
    for col in ("num_agents", "v_max", "seed", "episodes", "mean_return", "accuracy", "mean_confidence",
                "mean_time_to_id_s", "is_training_point"):
        assert col in surface.columns
    assert (surface["episodes"] == 2).all() and not surface["is_training_point"].any()  # trained at N = 15
    episodes = record.read_table("episodes.parquet")
    assert len(episodes) == 2 * 2 * 2 * 2
    for col in ("experiment", "prober", "env_setting", "num_agents", "v_max", "seed", "episode", "leader",
                "prediction", "confidence", "correct", "episode_return", "identified", "time_to_id_s"):
        assert col in episodes.columns
    assert episodes["correct"].dtype == bool and episodes["identified"].dtype == bool
    assert ((episodes["confidence"] > 0) & (episodes["confidence"] <= 1)).all()
    assert (episodes["prober"] == "learned").all() and (episodes["env_setting"] == "isli").all()
    post = record.read_table("posterior.parquet")
    columns = {"experiment", "episode", "step", "time_s", "agent", "posterior", "is_leader", "visible"}
    assert columns <= set(post.columns)
    assert 8 in set(post["num_agents"])  # the robot figure's N
    sums = post.groupby(["episode", "step"])["posterior"].sum()
    np.testing.assert_allclose(sums, 1.0, atol=1e-6)
    meta = json.loads((record.path / "meta.json").read_text())
    assert meta["num_agents"] == 8 and meta["hide_time_s"] is None and meta["hidden_agents"] == []
    with np.load(record.path / "trajectory.npz") as z:
        assert z["positions"].shape[1:] == (8, 2) and z["headings"].shape[1] == 8 and z["prober"].shape[1] == 2
        assert z["goal"].shape == (2,) and int(z["leader"]) == meta["leader"] and float(z["dt"]) == 0.05
    assert list(record.path.glob("likelihood-learned-isli-ar1-seed*.npz"))
    summary = record.read_summary()
    for key in ("run_id", "job_type", "experiment", "source_run", "arch", "preset", "status", "created", "machine",
                "wall_time_s", "accuracy", "accuracy_ci", "ece", "brier"):
        assert key in summary, key
    assert summary["job_type"] == "eval" and summary["arch"] == "tgr" and summary["preset"] == "smoke"
    check_pinned("smoke_eval", evaluation_fingerprint(surface, episodes, summary))  # as before the package move

    again = cli(*args, root=root, cache=jax_cache)  # the same evaluation: found and skipped
    assert again.returncode == 0 and "already completed" in again.stdout
    assert len(run_index(root).query("job_type == 'eval' and experiment == 'generalization'")) == 1


def test_multirun_parts_merge_into_one_surface(trained, jax_cache):
    root, run_path = trained
    result = cli("-m", "+experiment=generalization", f"run={run_path}", "eval.num_agents=6,8", *TINY,
                 root=root, cache=jax_cache)
    assert result.returncode == 0, result.stderr[-3000:]
    index = run_index(root)
    evals = index[(index["job_type"] == "eval") & (index["experiment"] == "generalization")]
    records = [RunRecord(p) for p in evals["path"]]
    parts = [r for r in records if r.read_summary().get("merge_group") and len(r.read_summary()["num_agents"]) == 1]
    merged = [r for r in records if r.read_summary().get("merged_from")]
    assert len(parts) == 2 and len(merged) == 1
    assert sorted(len(p.read_table("surface.parquet")) for p in parts) == [4, 4]
    surface = merged[0].read_table("surface.parquet")
    assert len(surface) == 8 and set(surface["num_agents"]) == {6, 8}  # duplicates (the earlier full run) dropped
    summary = merged[0].read_summary()
    assert {p.path.name for p in parts} <= set(summary["merged_from"])
    assert summary["source_run"] == run_path.name and summary["status"] == "completed"
    assert summary["job_type"] == "eval" and summary["experiment"] == "generalization"
    # the figures take the latest completed record of the experiment: the merged one
    latest = run_index(root).query("experiment == 'generalization'").sort_values("created").iloc[-1]
    assert latest["path"] == str(merged[0].path)
    assert "jobs completed" in result.stdout


# ------------------------------------------------------------------------------------------- errors
@pytest.fixture
def bare_run(trained, tmp_path):
    """A run folder with config and summary but no checkpoint."""
    _, run_path = trained
    bare = tmp_path / "runs" / "tgr-nocheckpoint"
    bare.mkdir(parents=True)
    for name in ("config.yaml", "summary.json"):
        shutil.copy(run_path / name, bare / name)
    return bare


@pytest.mark.parametrize("args,needles", [
    (("run=no-such-run",), ["no-such-run", "run id"]),
    (("run=/no/such/folder",), ["/no/such/folder"]),
    (("run=R", "eval.num_agents=[1,6]"), ["eval.num_agents", "[1]", "N >= 2"]),
    (("run=R", "eval.num_agents=[]"), ["eval.num_agents is empty"]),
    (("run=R", "eval.v_max=[]"), ["eval.v_max is empty"]),
    (("run=R", "eval.probers=[learned,oracle]"), ["oracle", "allowed", "scripted_sweep"]),
    (("run=R", "eval.estimator.mode=bayes"), ["eval.estimator.mode = 'bayes'", "recursive, snapshot"]),
    ((), ["no run given"]),
])
def test_bad_input_exits_2_with_a_clear_message(tmp_path, args, needles):
    result = run_cli("isli.evaluate", "+experiment=generalization", *args, f"output_root={tmp_path}", cwd=tmp_path,
                     timeout=120)
    assert result.returncode == 2, result.stderr[-2000:]
    assert "Traceback" not in result.stderr
    for needle in needles:
        assert needle in result.stderr, (needle, result.stderr[-1000:])
    assert not (tmp_path / "evals").exists()


def test_run_without_checkpoints_is_refused(bare_run, tmp_path):
    result = run_cli("isli.evaluate", "+experiment=generalization", f"run={bare_run}", f"output_root={tmp_path}",
                     cwd=tmp_path, timeout=120)
    assert result.returncode == 2, result.stderr[-2000:]
    assert "no checkpoints" in result.stderr and "tgr-nocheckpoint" in result.stderr
    assert "Traceback" not in result.stderr


def test_every_eval_experiment_composes_with_its_name():
    from pathlib import Path

    import dataclasses

    from omegaconf import OmegaConf

    from isli.evaluate.config import typed_eval
    from isli.evaluate.schema import EvalConfig

    names = ["generalization", "confidence_n19", "confidence_n19_fast", "disconnection", "control_rate_5hz",
             "baselines"]
    for name in names:
        path = Path(__file__).resolve().parents[1] / "experiments" / f"{name}.yaml"
        text = path.read_text()
        assert text.startswith("# @package _global_") and any(ln.startswith("eval:") for ln in text.splitlines())
        cfg = compose_eval([f"+experiment={name}", "run=some_run"])
        assert cfg.eval.name == name
        ev = typed_eval(cfg.eval)
        # the one form of the evaluation is the schema's object, and as plain data it is what the record ids hashed
        assert isinstance(ev, EvalConfig) and dataclasses.asdict(ev) == OmegaConf.to_container(cfg.eval, resolve=True)
    cfg = compose_eval(["+experiment=generalization", "run=x"])
    assert len(cfg.eval.num_agents) == 14 and len(cfg.eval.v_max) == 12 and 0.3 in list(cfg.eval.v_max)
    assert compose_eval(["+experiment=confidence_n19", "run=x"]).eval.paper_accuracy == 0.758
    assert compose_eval(["+experiment=control_rate_5hz", "run=x"]).eval.action_repeat[0] == 4


@pytest.mark.parametrize("override,needle", [
    ("eval.v_max=[0]", "eval.v_max = [0.0] contains [0.0]: speeds must be > 0 m/s"),
    ("eval.estimator.grid_size=0", "eval.estimator.grid_size = 0 must be >= 2"),
    ("eval.estimator.time_bins=0", "eval.estimator.time_bins = 0 must be >= 1"),
    ("eval.estimator.max_points=1", "eval.estimator.max_points = 1 must be >= 2"),
    ("eval.estimator.calibration_bins=0", "eval.estimator.calibration_bins = 0 must be >= 1"),
    ("eval.estimator.epsilon=1.5", "eval.estimator.epsilon = 1.5 must be in (0, 1)"),
    ("eval.estimator.feature=nope", "eval.estimator.feature = 'nope'; allowed: scaled, raw"),
    ("eval.estimator.time_scale=nope", "eval.estimator.time_scale = 'nope'; allowed:"),
    ("eval.estimator.bandwidth=-1", "eval.estimator.bandwidth = -1.0 must be a finite number > 0, or null"),
    ("eval.estimator.temperature=nan", "eval.estimator.temperature = nan must be a finite number >= 0"),
    ("eval.estimator.fit_v_max=[-1]", "eval.estimator.fit_v_max = [-1.0]: speeds must be > 0 m/s"),
    ("eval.baselines.motion_c=nan", "eval.baselines.motion_c = nan must be a finite number > 0"),
    ("eval.baselines.passive_standoff=-1", "eval.baselines.passive_standoff = -1.0 must be a finite number > 0"),
    ("eval.paper_accuracy=5", "eval.paper_accuracy = 5.0 must be a fraction in [0, 1]"),
])
def test_a_bad_eval_value_is_named_before_any_rollout(override, needle):
    from isli.evaluate.config import EvalConfigError, typed_eval

    with pytest.raises(EvalConfigError) as err:
        typed_eval(compose_eval(["run=x", override]).eval)
    assert needle in str(err.value), str(err.value)


def test_misspelt_eval_key_fails_at_composition():
    from hydra.errors import ConfigCompositionException

    with pytest.raises(ConfigCompositionException) as err:
        compose_eval(["+experiment=generalization", "run=x", "eval.episdoes=3"])
    assert "episdoes" in str(err.value)


def test_posterior_is_cut_at_each_episode_end():
    from isli.estimator.batch import posterior_to_end
    from isli.estimator.metrics import first_stay_above
    from isli.estimator.kde import KDELikelihood

    lik = KDELikelihood.from_table(np.zeros(1), np.array([0.0, 3.0]), np.array([[0.0, 3.0]]), horizon=10)
    prop = np.zeros((1, 10, 3))
    prop[0, :, 0] = 1.0  # agent 0 holds every interaction: evidence for it at every step
    post = posterior_to_end(lik, prop, np.ones_like(prop, bool), np.array([4]), mode="recursive")
    np.testing.assert_allclose(post[0, 4:], np.broadcast_to(post[0, 3], (6, 3)))  # frozen after the end
    assert post[0, 3, 0] > post[0, 0, 0]
    vis = np.ones_like(prop, bool)
    vis[0, :2] = False  # nobody in view for two steps, then agent 0 again
    vis[0, 5:7] = False  # and once more in the middle
    post = posterior_to_end(lik, prop, vis, np.array([10]), mode="recursive")
    np.testing.assert_allclose(post[0, :2], 1 / 3)  # before anyone was seen: chance
    np.testing.assert_allclose(post[0, 5], post[0, 4])  # out of view: the last belief is held
    np.testing.assert_allclose(post.sum(-1), 1.0)
    assert first_stay_above(np.array([[0.5, 0.95, 0.8, 0.91, 0.99]]), 0.9)[0] == 3
    assert first_stay_above(np.array([[0.95, 0.95, 0.8]]), 0.9)[0] == 3  # K: never identified


def test_temperature_fit_on_ragged_episodes_tempers_misleading_evidence():
    from isli.estimator.posterior import fit_temperature
    from isli.estimator.kde import KDELikelihood

    lik = KDELikelihood.from_table(np.zeros(1), np.array([0.0, 3.0]), np.array([[0.0, 3.0]]), horizon=10)
    props = [np.tile([1.0, 0.0, 0.0], (k, 1)) for k in (4, 7, 10, 5)]  # agent 0 always holds the interactions
    masks = [np.ones_like(p, bool) for p in props]
    honest = fit_temperature(lik, props, [0, 0, 0, 0], masks, mode="recursive")
    misled = fit_temperature(lik, props, [0, 1, 0, 2], masks, mode="recursive")  # half the time it is someone else
    assert misled < 1.0 < honest <= 10.0


def test_temperature_fit_takes_episodes_of_several_swarm_sizes():
    """The calibration episodes of an evaluation span several N (eval.estimator.fit_num_agents); the fit
    once stacked their (N,) evidence and crashed ('all input arrays must have the same shape')."""
    from isli.estimator.posterior import fit_temperature
    from isli.estimator.kde import KDELikelihood

    lik = KDELikelihood.from_table(np.zeros(1), np.array([0.0, 3.0]), np.array([[0.0, 3.0]]), horizon=10)
    small = [np.tile([1.0, 0.0, 0.0], (k, 1)) for k in (4, 7, 10, 5)]
    leaders = [0, 1, 0, 2]
    alone = fit_temperature(lik, small, leaders, [np.ones_like(p, bool) for p in small], mode="recursive")
    # the same episodes with two more agents that are never in view: they add no evidence, so the fit is unchanged
    padded = [np.concatenate([p, np.zeros((len(p), 2))], 1) for p in small[:2]] + small[2:]
    masks = [np.concatenate([np.ones_like(p, bool), np.zeros((len(p), 2), bool)], 1) for p in small[:2]]
    masks += [np.ones_like(p, bool) for p in small[2:]]
    assert fit_temperature(lik, padded, leaders, masks, mode="recursive") == pytest.approx(alone, rel=1e-6)
    wide = [np.tile([1.0, 0.0, 0.0, 0.0, 0.0], (6, 1))] + small  # a visible 5-agent episode beside 3-agent ones
    honest = fit_temperature(lik, wide, [0, 0, 0, 0, 0], [np.ones_like(p, bool) for p in wide], mode="recursive")
    assert 1.0 < honest <= 10.0


def test_the_snapshot_temperature_reads_the_last_step_at_its_own_time():
    """A likelihood that carries evidence only late in the episode (time 1, none at time 0): the snapshot
    fit once read the last row as if it were step 0, saw no evidence and returned an arbitrary temperature."""
    from isli.estimator.kde import KDELikelihood
    from isli.estimator.posterior import fit_temperature

    lik = KDELikelihood.from_table(np.array([0.0, 1.0]), np.array([0.0, 1.0]), np.array([[0.0, 0.0], [0.0, 2.0]]),
                                   horizon=10, time_scale="linear")
    props = np.tile([1.0, 0.0, 0.0], (4, 10, 1))  # agent 0 holds every interaction; raw share 1 at the last step
    # by hand, at the last step (time 1): evidence 2 for agent 0 and 0 for the others; with agent 0 the leader
    # in 3 of 4 episodes, -log posterior = mean(log(e^{2t} + 2) - [2t, 2t, 2t, 0]) is least where e^{2t} = 3 * 2 / 1
    want = np.log(6.0) / 2
    got = fit_temperature(lik, props, [0, 0, 0, 1], mode="snapshot")
    assert got == pytest.approx(want, rel=1e-3)
    # the same episodes as a list (the ragged form an evaluation passes), with their masks
    assert fit_temperature(lik, list(props), [0, 0, 0, 1], [np.ones((10, 3), bool)] * 4,
                           mode="snapshot") == pytest.approx(want, rel=1e-3)


def test_the_evaluation_posterior_follows_eval_estimator_mode():
    """posterior_to_end in snapshot mode: Bayes' rule on each step's cumulative feature with the fixed prior,
    so each step's posterior is the softmax of that step's evidence alone (the recursion sums them)."""
    from isli.estimator.batch import posterior_to_end
    from isli.estimator.kde import KDELikelihood
    from isli.estimator.posterior import step_evidence

    lik = KDELikelihood.from_table(np.zeros(1), np.array([0.0, 1.0]), np.array([[0.0, 1.0]]), horizon=4)
    props = np.array([[[1.0, 0.0], [0.5, 0.5], [0.75, 0.25], [0.75, 0.25]]])  # (E=1, K=4, N=2)
    vis = np.ones_like(props, bool)
    ev = step_evidence(lik, props[0], vis[0])  # (K, N): the log ratio of each share
    snap = posterior_to_end(lik, props, vis, np.array([3]), mode="snapshot")
    np.testing.assert_allclose(snap[0, :3], np.exp(ev[:3]) / np.exp(ev[:3]).sum(-1, keepdims=True))
    np.testing.assert_allclose(snap[0, 3], snap[0, 2])  # held after the end
    rec = posterior_to_end(lik, props, vis, np.array([3]), mode="recursive")
    cum = ev[:3].cumsum(0)
    np.testing.assert_allclose(rec[0, :3], np.exp(cum) / np.exp(cum).sum(-1, keepdims=True))


def test_best_tgr_run_is_the_best_of_the_longest_trained(tmp_path):
    from isli.evaluate.every import best_tgr_run
    from isli.runs.record import RunRecord

    for run_id, arch, steps, ret, status in (("long-a", "tgr", 6_000_000, 5.0, "completed"),
                                             ("long-b", "tgr", 6_000_000, 7.0, "completed"),
                                             ("short", "tgr", 1_500_000, 50.0, "completed"),  # grid-search-sized
                                             ("ds", "ds", 6_000_000, 90.0, "completed"),
                                             ("longer", "tgr", 9_000_000, 99.0, "running")):
        RunRecord(tmp_path / "runs" / run_id).update_summary(run_id=run_id, job_type="train", arch=arch, status=status,
                                                             env_steps=steps, final_return=ret, created=1.0, preset="cpu")
    assert best_tgr_run(tmp_path)["run_id"] == "long-b"


def test_a_run_id_committed_with_the_repository_is_pointed_at(tmp_path, monkeypatch):
    from isli.evaluate.source import EvalError, resolve_run

    monkeypatch.chdir(ROOT)
    with pytest.raises(EvalError, match=r"committed with the repository: run=trained/runs/tgr-a81e9c31f3$"):
        resolve_run("tgr-a81e9c31f3", tmp_path / "outputs")
    with pytest.raises(EvalError, match="neither a run folder nor a run id"):
        resolve_run("tgr-nowhere", tmp_path / "outputs")


def test_a_smoke_or_barely_trained_run_is_passed_over_and_the_line_says_why(tmp_path):
    from isli.evaluate.every import SelectionError, best_tgr_run, choose_run
    from isli.runs.record import RunRecord

    def run(root, run_id, steps, preset, ret=5.0):
        RunRecord(root / "runs" / run_id).update_summary(run_id=run_id, job_type="train", arch="tgr", preset=preset,
                                                         status="completed", env_steps=steps, final_return=ret,
                                                         created=1.0)

    mine, shipped = tmp_path / "outputs", tmp_path / "trained"
    run(mine, "tgr-smoke", 512, "smoke", ret=99.0)  # the README's first try: longest of nothing, highest return
    run(mine, "tgr-brief", 999_999, "cpu")
    run(shipped, "tgr-shipped", 6_000_000, "cpu")
    with pytest.raises(SelectionError) as err:
        best_tgr_run(mine)
    assert "tgr-smoke (preset smoke checks the code, it trains no prober)" in str(err.value)
    assert "tgr-brief (999,999 env steps, fewer than the 1,000,000" in str(err.value)
    path, message = choose_run(mine, shipped)
    assert path == str(shipped / "runs" / "tgr-shipped")
    assert "passed over: " in message and "tgr-smoke (preset smoke" in message
    assert "using the shipped prober: tgr-shipped" in message
    run(mine, "tgr-mine", 1_000_000, "cpu_n6")  # from the threshold on, the user's own run comes first
    assert choose_run(mine, shipped)[0] == str(mine / "runs" / "tgr-mine")


def test_evaluate_all_picks_the_best_completed_tgr_run(trained, tmp_path):
    from isli.evaluate.every import EXPERIMENTS, QUICK, SelectionError, best_tgr_run, choose_run, main

    root, run_path = trained
    with pytest.raises(SelectionError, match="passed over: .*preset smoke"):  # the fixture run is a smoke run
        best_tgr_run(root)
    with pytest.raises(SelectionError, match="train one first"):
        best_tgr_run(tmp_path / "empty")
    assert main(["--root", str(tmp_path / "empty"), "--shipped-root", str(tmp_path / "none")]) == 2
    # a fresh clone: nothing under --root, so the shipped prober, and it says so
    from isli.runs.record import SHIPPED_ROOT

    path, message = choose_run(tmp_path / "empty", SHIPPED_ROOT)
    assert path == str(best_tgr_run(SHIPPED_ROOT)["path"]) and "using the shipped prober" in message
    assert main(["--root", str(root), "--only", "nope"]) == 2
    assert set(QUICK) == set(EXPERIMENTS)


def test_every_learned_number_is_printed_beside_chance_its_oracle_bound_the_classifier_and_the_paper():
    from isli.evaluate.cli import print_headline

    confidence = compose_eval(["+experiment=confidence_n19", "run=x"]).eval
    assert list(confidence.probers) == ["learned", "oracle_station", "oracle_intercept", "motion_classifier"]
    assert confidence.env.max_steps == 2000  # tested on 100 s episodes, whatever the training length
    cond = lambda prober, setting, acc: {"prober": prober, "env_setting": setting, "action_repeat": 1,  # noqa: E731
                                         "accuracy": acc, "accuracy_ci": [acc - 0.01, acc + 0.01], "chance": 1 / 19}
    summary = {"run_id": "confidence_n19-x", "accuracy": 0.2, "accuracy_ci": [0.19, 0.21], "episodes": 1000,
               "ece": 0.1, "brier": 0.5, "paper_accuracy": 0.758,
               "conditions": [cond("learned", "isli", 0.2), cond("oracle_station", "isli", 0.99),
                              cond("motion_classifier", "isli", 0.97), cond("learned", "set_a", 0.1),
                              cond("oracle_station", "set_a", 0.7)]}
    lines = []
    print_headline(summary, lines.append)
    learned_c, learned_a = (ln for ln in lines if "learned /" in ln)
    for needle in ("learned / isli x1: 20.0%", "chance 5.3%", "oracle bound (oracle_station) 99.0%",
                   "passive classifier (motion_classifier) 97.0%", "paper 75.8%"):
        assert needle in learned_c, (needle, learned_c)
    assert "oracle bound (oracle_station) 70.0%" in learned_a and "passive classifier" not in learned_a


def test_the_best_tgr_run_is_the_one_that_targets_the_leader(tmp_path):
    from isli.evaluate.every import best_tgr_run
    from isli.runs.record import RunRecord

    for run_id, ret, share in (("tgr-high-return", -100.0, 0.006), ("tgr-targets", -230.0, 0.041),
                               ("tgr-shorter", 50.0, 0.9)):
        RunRecord(tmp_path / "runs" / run_id).update_summary(
            run_id=run_id, job_type="train", status="completed", arch="tgr", final_return=ret,
            final_leader_share=share, env_steps=1_500_000 if run_id == "tgr-shorter" else 6_000_000)
    assert best_tgr_run(tmp_path)["run_id"] == "tgr-targets"  # the longest-trained, then the leader share
