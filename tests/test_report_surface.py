"""The surface beside its oracle bound (isli.report.surface), checked against values worked out by hand."""
from __future__ import annotations

import pandas as pd
import pytest

from isli.report.surface import surface_rows, surface_with_bound


def _row(prober, n, v, correct, episodes=10, setting="isli", repeat=1):
    return {"prober": prober, "env_setting": setting, "action_repeat": repeat, "num_agents": n, "v_max": v,
            "episodes": episodes, "correct": correct, "accuracy": correct / episodes, "chance": 1.0 / n}


def test_each_point_takes_its_best_oracle_and_rows_average_over_n():
    points = pd.DataFrame([
        _row("learned", 5, 0.3, 8), _row("oracle_station", 5, 0.3, 10), _row("oracle_intercept", 5, 0.3, 9),
        _row("learned", 10, 0.3, 4), _row("oracle_station", 10, 0.3, 6), _row("oracle_intercept", 10, 0.3, 8),
        _row("learned", 5, 0.5, 1), _row("oracle_intercept", 5, 0.5, 5),
        _row("motion_classifier", 5, 0.5, 10),  # the passive classifier is no oracle: never the bound
        _row("learned", 5, 0.5, 9, setting="set_a"), _row("learned", 5, 0.5, 9, repeat=4),  # other conditions
    ])
    s = surface_with_bound(points).set_index(["num_agents", "v_max"])
    assert list(s["oracle_bound"]) == pytest.approx([1.0, 0.8, 0.5])  # sorted by v_max, then N
    assert list(s["bound_prober"]) == ["oracle_station", "oracle_intercept", "oracle_intercept"]
    assert s.loc[(10, 0.3), "of_bound"] == pytest.approx(0.4 / 0.8)
    assert s.loc[(5, 0.5), "learned"] == pytest.approx(0.1)

    rows = surface_rows(surface_with_bound(points)).set_index("v_max")
    # v 0.3: learned (0.8 + 0.4) / 2 = 0.6, bound (1.0 + 0.8) / 2 = 0.9, chance (0.2 + 0.1) / 2 = 0.15
    assert rows.loc["0.3", ["learned", "oracle_bound", "chance"]].tolist() == pytest.approx([0.6, 0.9, 0.15])
    assert rows.loc["0.3", "of_bound"] == pytest.approx(0.6 / 0.9) and rows.loc["0.3", "above_3x_chance"]
    assert not rows.loc["0.5", "above_3x_chance"]  # 0.1 against 3 x 0.2
    # the grid: learned (0.8 + 0.4 + 0.1) / 3, bound (1.0 + 0.8 + 0.5) / 3: the ratio of the means
    assert rows.loc["all", "of_bound"] == pytest.approx(1.3 / 2.3)


def test_seeds_pool_their_episodes_and_a_point_without_an_oracle_is_left_out():
    points = pd.DataFrame([_row("learned", 5, 0.3, 8), _row("learned", 5, 0.3, 6), _row("oracle_station", 5, 0.3, 10),
                           _row("learned", 6, 0.3, 3)])
    s = surface_with_bound(points)
    assert len(s) == 1 and s.loc[0, "learned"] == pytest.approx(14 / 20) and s.loc[0, "episodes"] == 20
    assert surface_with_bound(points[points["prober"] == "learned"]).empty
    assert surface_rows(pd.DataFrame()).empty
