"""isli.evaluate.cli: the evaluation command end to end (record, index, rerun skip, multirun merge), the headline
beside its reference levels, and clear errors for bad input.

Sizes are tiny (N in {6, 8}, 2 speeds, 2 episodes of 32 steps): compiling one rollout program per N
is what costs time here, so every test reuses the same few programs (an in-memory cache in this
process, and a persistent XLA cache shared with the CLI subprocesses).
"""
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from behaviour_pin import check_pinned, evaluation_fingerprint
from conftest import compose_eval, run_cli
from eval_fixtures import EPISODE_STEPS
from isli.evaluate.config import register_eval_configs
from isli.runs.record import RunRecord, run_index

pytestmark = pytest.mark.e2e  # the tier of this file: most of its tests launch commands or evaluate end to end

register_eval_configs()


TINY = ("eval.v_max=[0.3,0.5]", "eval.episodes=2", "eval.estimator.fit_num_agents=[6,8]",
        "eval.estimator.fit_episodes=2", "progress=false", "eval.probers=[learned]",  # references: test_probers_scripted
        f"eval.env.max_steps={EPISODE_STEPS}")  # the default is the env's full 100 s


def cli(*args, root, cache):
    return run_cli("isli.evaluate", *args, f"output_root={root}", cwd=root, timeout=600,
                   env_extra={"ISLI_JAX_CACHE": str(cache)})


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
    ("eval.estimator.evidence=nope", "eval.estimator.evidence = 'nope'; allowed: kde, conditional_logit"),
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


