"""eval.estimator.fit_per_num_agents: one likelihood per tested N, fitted at that N alone, end to end."""
from __future__ import annotations

import numpy as np

from conftest import compose_eval
from isli.evaluate.config import register_eval_configs
from test_probers_scripted import SMALL

register_eval_configs()


def test_a_fit_per_swarm_size_gives_each_tested_size_its_own_likelihood(trained):
    from isli.evaluate.cli import run_evaluation
    from isli.runs.record import RunRecord

    root, run_path = trained
    cfg = compose_eval([f"run={run_path.name}", f"output_root={root}", *SMALL, "eval.num_agents=[6,8]",
                        "eval.probers=[random]", "eval.estimator.fit_per_num_agents=true"])
    summary = run_evaluation(cfg, log=lambda *_: None)
    assert summary["status"] == "completed"
    record = RunRecord(root / "evals" / summary["run_id"])
    assert sorted(p.name for p in record.path.glob("likelihood-*.npz")) == [
        "likelihood-random-isli-ar1-n6-seed0.npz", "likelihood-random-isli-ar1-n8-seed0.npz"]
    assert set(record.read_table("episodes.parquet")["num_agents"]) == {6, 8}
    # the calibration episodes' keys depend on (split, N, episode) only: N = 6's own fit is the pooled fit at [6]
    pooled = run_evaluation(compose_eval([f"run={run_path.name}", f"output_root={root}", *SMALL,
                                          "eval.probers=[random]"]), log=lambda *_: None)
    with np.load(record.path / "likelihood-random-isli-ar1-n6-seed0.npz") as own, \
            np.load(root / "evals" / pooled["run_id"] / "likelihood-random-isli-ar1-seed0.npz") as alone:
        assert set(own.files) == set(alone.files)
        for name in own.files:
            np.testing.assert_array_equal(own[name], alone[name])
