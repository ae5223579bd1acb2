"""Checkpoint selection (isli/train/select.py): what training keeps, what the selection chooses, and that an
evaluation reads exactly the chosen parameters."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from eval_fixtures import make_checkpoint_run
from isli.runs.record import RunRecord


def test_choose_takes_each_seeds_best_step_and_the_later_one_on_a_tie():
    from isli.train.select import choose

    scores = np.array([[0.5, 0.9],
                       [0.8, 0.9],
                       [0.8, 0.1]])  # seed 0: 0.8 at 200 and 300 -> 300; seed 1: 0.9 at 100 and 200 -> 200
    assert choose(scores, [100, 200, 300]) == [300, 200]
    with pytest.raises(ValueError, match="NaN"):
        choose(np.array([[0.5], [np.nan]]), [1, 2])
    with pytest.raises(ValueError, match="do not match"):
        choose(scores, [100, 200])


def test_checkpoints_keep_the_newest_and_every_multiple_of_keep_every(tmp_path):
    from isli.runs.checkpoint import Checkpoints

    ckpt = Checkpoints(tmp_path / "c", keep=2, keep_every=30)
    for step in range(10, 101, 10):
        ckpt.save(step, {"x": np.full(2, step)})
    ckpt.close()
    # the newest two (90, 100) and the multiples of 30
    assert RunRecord(tmp_path).saved_steps(tmp_path / "c") == [30, 60, 90, 100]


def test_a_keep_every_that_misses_the_saved_updates_is_one_clear_error(smoke_cfg):
    from isli.train.checks import validate_run_config
    from isli.config import typed, to_container

    container = to_container(smoke_cfg)
    container["train"]["keep_every_updates"] = 3  # the smoke preset saves every 2 updates
    with pytest.raises(ValueError, match=r"train.keep_every_updates=3 must be 0 or a multiple of 2"):
        validate_run_config(typed(container))


def _two_step_run(root, num_agents: int = 4):
    """A completed 2-seed run with checkpoints at steps 1 (initial parameters) and 2 (seed 1's perturbed)."""
    import jax

    from isli.runs.checkpoint import Checkpoints

    path = make_checkpoint_run(root, ["num_seeds=2", f"env.num_agents={num_agents}", "env.max_steps=16"])
    record = RunRecord(path)
    ckpt = Checkpoints(record.checkpoint_dir, keep=5)
    first = ckpt.restore_raw(1)
    params = jax.tree_util.tree_map(lambda x: np.asarray(x).copy(), first["train_state"]["params"])
    params = jax.tree_util.tree_map(lambda x: np.concatenate([x[:1], x[1:] + 0.5]), params)
    first["train_state"]["params"] = params
    ckpt.save(2, first)
    ckpt.close()
    return record


def _params_at(record, step):
    from isli.runs.checkpoint import restore_params

    return restore_params(record.checkpoint_dir, step)


def _assert_seed_params(tree, seed, expected_tree):
    import jax

    for got, want in zip(jax.tree_util.tree_leaves(tree), jax.tree_util.tree_leaves(expected_tree)):
        np.testing.assert_array_equal(np.asarray(got)[seed], np.asarray(want)[seed])


def test_validation_selection_stitches_each_seeds_chosen_step_and_evaluate_reads_it(tmp_path):
    from isli.evaluate.source import EvalError, load_source
    from isli.train.select import choose, select

    record = _two_step_run(tmp_path)
    logs = []
    result = select(record.path, "validation", episodes=2, log=logs.append)
    assert (result["num_agents"], result["v_max"], result["episodes"]) == (4, 0.3, 2)  # the training point
    cands = pd.DataFrame(result["candidates"])
    assert sorted(cands["update"].unique()) == [1, 2] and sorted(cands["seed"].unique()) == [0, 1]
    assert cands["argmax_q"].between(0, 1).all() and cands["leader_share"].between(0, 1).all()
    scores = cands.pivot(index="update", columns="seed", values="argmax_q").to_numpy()
    chosen = [c["update"] for c in result["chosen"]]
    assert chosen == choose(scores, [1, 2])
    assert json.loads((record.selected_dir / "validation.json").read_text()) == result
    source = load_source(record, checkpoint="validation")
    for seed, step in enumerate(chosen):
        _assert_seed_params(source.params, seed, _params_at(record, step))
    assert any("already selected" in line for line in _rerun(select, record))
    with pytest.raises(EvalError, match=r"eval.checkpoint = 'heldout'.*allowed: last, a kept update \(1, 2\), "
                                         r"validation"):
        load_source(record, checkpoint="heldout")
    _assert_seed_params(load_source(record, checkpoint="1").params, 1, _params_at(record, 1))
    _assert_seed_params(load_source(record, checkpoint="last").params, 1, _params_at(record, 2))
    with pytest.raises(EvalError, match=r"eval.checkpoint = 7: .* kept no checkpoint at that update; kept: 1, 2"):
        load_source(record, checkpoint="7")


def _rerun(select, record):
    logs = []
    select(record.path, "validation", episodes=2, log=logs.append)
    return logs


def test_heldout_selection_reads_the_logged_probe_of_each_checkpoints_last_update(tmp_path):
    from isli.train.select import CheckpointSelectionError, select

    record = _two_step_run(tmp_path)
    with pytest.raises(CheckpointSelectionError, match="logged no held-out probe"):
        select(record.path, "heldout")
    # the probe of the update each checkpoint ends: step 1 <- update 0, step 2 <- update 1
    record.append_metrics(pd.DataFrame({"update": [0, 0, 1, 1], "seed": [0, 1, 0, 1],
                                        "heldout_argmax_q": [0.7, 0.2, 0.4, 0.6],
                                        "heldout_leader_share": [0.5, 0.1, 0.3, 0.4]}))
    result = select(record.path, "heldout")
    assert [c["update"] for c in result["chosen"]] == [1, 2]
    assert [c["argmax_q"] for c in result["chosen"]] == [0.7, 0.6]
    assert [c["last_argmax_q"] for c in result["chosen"]] == [0.4, 0.6]
    assert result["num_agents"] == 19  # the schema's held-out probe size: a selection on the test's N


def test_midway_lies_strictly_between_the_training_and_the_test_swarm_sizes():
    from isli.train.select import CheckpointSelectionError, midway_num_agents

    assert midway_num_agents(15, 19) == 17  # the default run: trained at 15, tested at 19
    assert midway_num_agents(4, 19) == 11  # (4 + 19) // 2
    assert midway_num_agents(19, 15) == 17  # a test smaller than training: still in between
    with pytest.raises(CheckpointSelectionError, match=r"no swarm size lies between the training N = 15 and the "
                                                       r"held-out probe's N = 16"):
        midway_num_agents(15, 16)


def test_midway_selection_plays_its_episodes_at_the_midway_swarm_size(tmp_path):
    from isli.train.select import CheckpointSelectionError, choose, select

    record = _two_step_run(tmp_path)  # trained at N = 4; the schema's held-out probe at N = 19
    result = select(record.path, "midway", episodes=2, log=lambda _: None)
    assert (result["num_agents"], result["v_max"], result["episodes"]) == (11, 0.3, 2)
    cands = pd.DataFrame(result["candidates"])
    scores = cands.pivot(index="update", columns="seed", values="argmax_q").to_numpy()
    assert [c["update"] for c in result["chosen"]] == choose(scores, [1, 2])
    assert (record.selected_dir / "midway.json").exists()
    near = _two_step_run(tmp_path / "near", num_agents=18)
    with pytest.raises(CheckpointSelectionError, match="N = 18 and the held-out probe's N = 19"):
        select(near.path, "midway", episodes=2)
    assert not near.selected_dir.exists()  # no debris


def test_bad_selection_inputs_are_one_clear_line(tmp_path, capsys):
    from isli.train.select import CheckpointSelectionError, main, select

    record = _two_step_run(tmp_path)
    assert main([str(record.path), "--criterion", "best"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "criterion 'best' is unknown; allowed: validation, midway, heldout" in err
    with pytest.raises(CheckpointSelectionError, match="episodes=0 must be >= 1"):
        select(record.path, "validation", episodes=0)
    with pytest.raises(CheckpointSelectionError, match="not a run folder"):
        select(tmp_path / "nowhere", "validation")
    record.update_summary(status="running")
    with pytest.raises(CheckpointSelectionError, match="is running: select once training completed"):
        select(record.path, "validation")
    single = RunRecord(make_checkpoint_run(tmp_path / "single"))
    with pytest.raises(CheckpointSelectionError, match=r"kept 1 checkpoint\(s\)"):
        select(single.path, "validation")
    assert not record.selected_dir.exists() and not single.selected_dir.exists()  # no debris


def test_an_evaluation_of_the_last_checkpoint_keeps_its_id_and_a_selection_gets_its_own():
    import dataclasses
    import hashlib
    import json

    from conftest import compose_eval

    from isli.evaluate.config import eval_identity, typed_eval

    ev = typed_eval(compose_eval(["run=x"]).eval)
    assert ev.checkpoint == "last"
    before = {k: v for k, v in dataclasses.asdict(ev).items() if k != "checkpoint"}  # a record made before the keys
    before["estimator"] = {k: v for k, v in before["estimator"].items()
                           if k not in ("evidence", "fit_per_num_agents")}
    text = json.dumps({"source_run": "tgr-x", "eval": before}, sort_keys=True, default=str)
    assert eval_identity("tgr-x", ev) == hashlib.sha256(text.encode()).hexdigest()[:10]
    assert eval_identity("tgr-x", dataclasses.replace(ev, checkpoint="validation")) != eval_identity("tgr-x", ev)
    logit = dataclasses.replace(ev, estimator=dataclasses.replace(ev.estimator, evidence="conditional_logit"))
    assert eval_identity("tgr-x", logit) != eval_identity("tgr-x", ev)
    per_n = dataclasses.replace(ev, estimator=dataclasses.replace(ev.estimator, fit_per_num_agents=True))
    assert eval_identity("tgr-x", per_n) != eval_identity("tgr-x", ev)
    assert compose_eval(["run=x", "eval.checkpoint=600"]).eval.checkpoint == "600"  # an update count, as text


def test_the_criteria_comparison_ranks_each_criterion_against_the_held_out_probe(tmp_path):
    import importlib.util

    from conftest import ROOT

    spec = importlib.util.spec_from_file_location("selection_criteria", ROOT / "bench" / "selection_criteria.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)

    def record(name, n, q):  # q: argmax q of updates 100, 200, 300 for seed 0
        cands = [{"update": u, "seed": 0, "argmax_q": v, "leader_share": 0.0} for u, v in zip((100, 200, 300), q)]
        best = max(range(3), key=lambda i: (q[i], i))
        (tmp_path / f"{name}.json").write_text(json.dumps({
            "num_agents": n, "episodes": 200, "candidates": cands,
            "chosen": [{"seed": 0, "update": (100, 200, 300)[best], "argmax_q": q[best]}]}))

    record("heldout", 19, [0.2, 0.9, 0.5])
    record("midway", 17, [0.1, 0.8, 0.6])  # the same order as the probe: rho 1
    record("validation", 15, [0.9, 0.5, 0.1])  # falling, where the probe peaks at 200
    table, records = bench.candidate_scores(tmp_path)
    summary = bench.criterion_summary(table, records).set_index("criterion")
    assert summary.loc["midway", "spearman vs N=19 probe"] == 1.0
    # validation ranks (3, 2, 1) against the probe's (1, 3, 2): d = (2, -1, -1), rho = 1 - 6*6/(3*8) = -0.5
    assert summary.loc["validation", "spearman vs N=19 probe"] == -0.5
    # the second half of training: updates >= 150, i.e. 200 and 300; validation (0.5, 0.1) against (0.9, 0.5)
    assert summary.loc["validation", "second half of training"] == 1.0
    assert summary.loc["midway", "chosen updates"] == "200" and summary.loc["midway", "N=19 probe there"] == "90.0%"
    assert summary.loc["validation", "chosen updates"] == "100" and summary.loc["validation", "N=19 probe there"] == "20.0%"
    (tmp_path / "heldout.json").unlink()
    with pytest.raises(SystemExit, match="holds no heldout.json"):
        bench.candidate_scores(tmp_path)


def test_a_training_run_with_select_after_selects_once_it_completes_and_keeps_that_choice(tmp_path, capsys):
    from conftest import compose_train
    from isli.train.job import run_training

    overrides = ["+arch=ds", "preset=smoke", "logger=none", "progress=false", f"output_root={tmp_path}",
                 "train.keep_every_updates=2", "train.select_after=[validation]", "train.select_episodes=2"]
    summary = run_training(compose_train(overrides))
    record = RunRecord(tmp_path / "runs" / summary["run_id"])
    assert record.read_summary()["status"] == "completed"
    result = json.loads((record.selected_dir / "validation.json").read_text())
    assert sorted({c["update"] for c in result["candidates"]}) == [2, 4]  # smoke: 4 updates, saved every 2
    assert result["episodes"] == 2
    capsys.readouterr()
    run_training(compose_train(overrides))  # the completed run again: nothing trained, the selection kept
    assert "already selected by validation" in capsys.readouterr().out
    assert json.loads((record.selected_dir / "validation.json").read_text()) == result


def test_a_selection_that_cannot_be_made_after_training_is_one_line_and_the_run_stays_completed(tmp_path, capsys):
    from conftest import compose_train
    from isli.train.job import run_training

    summary = run_training(compose_train(["+arch=ds", "preset=smoke", "logger=none", "progress=false",
                                          f"output_root={tmp_path}", "train.keep_every_updates=2",
                                          "train.select_after=[heldout]"]))  # no held-out probe was logged
    record = RunRecord(tmp_path / "runs" / summary["run_id"])
    lines = [line for line in capsys.readouterr().out.splitlines() if "no heldout selection" in line]
    assert len(lines) == 1 and "logged no held-out probe" in lines[0]
    assert record.read_summary()["status"] == "completed" and not (record.selected_dir / "heldout.json").exists()
