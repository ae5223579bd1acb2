"""The held-out probe's table over training (isli.report.probe) and where each run's probe played
(isli.report.probe.probe_point), checked against values worked out by hand."""
from __future__ import annotations

import pandas as pd
import pytest
import yaml

from isli.report.probe import probe_over_training, probe_point


def test_the_probe_table_averages_seeds_at_the_updates_every_recipe_probed():
    rows = [{"recipe": "TGR", "run_id": "t0", "seed": 0, "update": u, "env_steps": 4096 * (u + 1),
             "heldout_argmax_q": q, "probe": "N = 19, v 0.3, 200 episodes"} for u, q in ((99, 0.1), (499, 0.4))]
    rows += [{"recipe": "TGR", "run_id": "t1", "seed": 0, "update": 499, "env_steps": 4096 * 500, "heldout_argmax_q": 0.6,
              "probe": "N = 19, v 0.3, 200 episodes"}]
    rows += [{"recipe": "DS", "run_id": "d0", "seed": 0, "update": u, "env_steps": 4096 * (u + 1),
              "heldout_argmax_q": q, "probe": "N = 19, v 0.5, 200 episodes"} for u, q in ((499, 0.3), (500, None))]
    table = probe_over_training(pd.DataFrame(rows)).set_index("recipe")
    assert list(table.columns) == ["2.0M", "seeds", "probe"]  # update 99 was probed by TGR alone
    assert table.loc["TGR", "2.0M"] == pytest.approx(0.5) and table.loc["TGR", "seeds"] == 2
    assert table.loc["DS", "2.0M"] == pytest.approx(0.3) and table.loc["DS", "seeds"] == 1
    assert table.loc["DS", "probe"] == "N = 19, v 0.5, 200 episodes"  # each recipe names its own point
    assert "probe" not in probe_over_training(pd.DataFrame(rows).drop(columns="probe"))
    assert probe_over_training(pd.DataFrame({"recipe": ["a"], "update": [1]})).empty


def test_a_runs_probe_point_is_read_from_its_config_with_the_schemas_defaults(tmp_path):
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"train": {"heldout_v_max": 0.5, "heldout_episodes": 64}}))
    assert probe_point(tmp_path) == "N = 19, v 0.5, 64 episodes"
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"env": {"num_agents": 15}}))  # a config before train.heldout_*
    assert probe_point(tmp_path) == "N = 19, v 0.3, 200 episodes"
