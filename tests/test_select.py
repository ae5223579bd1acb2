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
    from isli.train.job import validate_run_config
    from isli.config import typed, to_container

    container = to_container(smoke_cfg)
    container["train"]["keep_every_updates"] = 3  # the smoke preset saves every 2 updates
    with pytest.raises(ValueError, match=r"train.keep_every_updates=3 must be 0 or a multiple of 2"):
        validate_run_config(typed(container))


def _two_step_run(root):
    """A completed 2-seed run with checkpoints at steps 1 (initial parameters) and 2 (seed 1's perturbed)."""
    import jax

    from isli.runs.checkpoint import Checkpoints

    path = make_checkpoint_run(root, ["num_seeds=2", "env.num_agents=4", "env.max_steps=16"])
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


def test_bad_selection_inputs_are_one_clear_line(tmp_path, capsys):
    from isli.train.select import CheckpointSelectionError, main, select

    record = _two_step_run(tmp_path)
    assert main([str(record.path), "--criterion", "best"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "criterion 'best' is unknown; allowed: validation, heldout" in err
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
    from conftest import compose_eval
    from omegaconf import OmegaConf

    from isli.evaluate.config import eval_identity

    ev = OmegaConf.to_container(compose_eval(["run=x"]).eval, resolve=True)
    assert ev["checkpoint"] == "last"
    before = {k: v for k, v in ev.items() if k != "checkpoint"}  # a record made before the key existed
    assert eval_identity("tgr-x", ev) == eval_identity("tgr-x", before)
    assert eval_identity("tgr-x", {**ev, "checkpoint": "validation"}) != eval_identity("tgr-x", ev)
    assert compose_eval(["run=x", "eval.checkpoint=600"]).eval.checkpoint == "600"  # an update count, as text
