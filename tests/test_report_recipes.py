"""isli.report.recipes: which train runs are seeds of one recipe, and the labels that tell recipes apart; and the
training figures' tables, which average seeds of one recipe only."""
from __future__ import annotations

import pandas as pd
import pytest
import yaml

from isli.report import figure_tables as tables
from isli.report.recipes import (distinguishing_keys, encoder_comparison, label_runs_by_recipe, recipe_label,
                                 recipe_of)

pytestmark = pytest.mark.unit

RECIPE = {"env": {"leader_rule": "paper", "goal_tol": 0.0, "v_max": 0.3},
          "ppo": {"imitation_coef": 1.0, "imitation_teacher": "oracle_intercept", "reward_scale": 0.05,
                  "total_timesteps": 6_000_000},
          "arch": {"name": "tgr"}}


def _runs(tmp_path, configs: dict) -> pd.DataFrame:
    rows = []
    for run_id, config in configs.items():
        folder = tmp_path / run_id
        folder.mkdir()
        (folder / "config.yaml").write_text(yaml.safe_dump(config))
        rows.append({"run_id": run_id, "path": str(folder), "arch": config["arch"]["name"]})
    return pd.DataFrame(rows)


def _with(**changes) -> dict:
    config = yaml.safe_load(yaml.safe_dump(RECIPE))
    for dotted, value in changes.items():
        node, key = dotted.split("__")
        config.setdefault(node, {})[key] = value
    return config


def test_greedy_keys_tell_every_pair_apart_worked_by_hand():
    # a, b and c each separate two of the three pairs; a is taken first (by name), then b for the pair a leaves
    recipes = [{"a": 1, "b": 1, "c": 0}, {"a": 2, "b": 1, "c": 1}, {"a": 2, "b": 2, "c": 1}]
    assert distinguishing_keys(recipes) == ["a", "b"]
    assert distinguishing_keys([{"a": 1}, {"a": 1}]) == []  # identical recipes: nothing to tell apart
    # a preferred setting (LABEL_ORDER) names a difference before a key that happens to change with it
    fast = [{"env.v_max": 0.3, "ppo.total_timesteps": 6}, {"env.v_max": 0.5, "ppo.total_timesteps": 3}]
    assert distinguishing_keys(fast) == ["env.v_max"]


def test_a_label_names_the_settings_briefly():
    recipe = recipe_of(_with())
    keys = ["arch.name", "env.leader_rule", "ppo.imitation_teacher", "ppo.total_timesteps", "env.goal_tol"]
    assert recipe_label(recipe, keys) == "TGR (ours), leader_rule=paper, teacher=intercept, env steps=6M, goal_tol=0"
    assert recipe_label(recipe, []) == "one recipe"


def test_what_does_not_change_learning_is_not_part_of_a_recipe():
    base = recipe_of(_with())
    elsewhere = _with(train__heldout_every_updates=50, logger__name="none")
    elsewhere.update(seed=3, num_seeds=2, output_root="trained/x", progress=False)
    assert recipe_of(elsewhere) == base
    assert recipe_of(_with(ppo__lr=1e-3)) != base  # the schema says 3e-4
    # no imitation: its teacher has no effect and is left out
    assert "ppo.imitation_teacher" not in recipe_of(_with(ppo__imitation_coef=0.0))
    # a key an older record lacks takes the schema's default (reward_scale 1), as when the run is evaluated
    old = _with()
    del old["ppo"]["reward_scale"]
    assert recipe_of(old) == recipe_of(_with(ppo__reward_scale=1.0))


def test_seeds_of_one_recipe_share_a_label_and_recipes_do_not(tmp_path):
    seeds = _with()
    seeds.update(seed=5, output_root="elsewhere")
    runs = _runs(tmp_path, {"r1": _with(), "r2": seeds, "r3": _with(ppo__imitation_teacher="oracle_station"),
                            "r4": _with(env__leader_rule="boid")})
    labels = label_runs_by_recipe(runs)
    assert labels["r1"] == labels["r2"] == "leader_rule=paper, teacher=intercept"
    assert labels["r3"] == "leader_rule=paper, teacher=station" and labels["r4"] == "leader_rule=boid, teacher=intercept"


def test_the_encoder_comparison_is_the_recipe_trained_with_the_most_encoders(tmp_path):
    """Two seeds each of ds and tgr at one recipe, beside three tgr runs of other recipes and a gat_ds run of a
    fourth: the comparison is the four runs of the first recipe (two encoders), the others are left out."""
    seed = {"seed": 1, "output_root": "trained/long_budget"}
    runs = _runs(tmp_path, {"t0": _with(), "t1": {**_with(), **seed}, "d0": _with(arch__name="ds"),
                            "d1": {**_with(arch__name="ds"), **seed},
                            "x0": _with(env__leader_rule="boid"), "x1": _with(ppo__imitation_coef=0.1),
                            "g0": _with(arch__name="gat_ds", ppo__reward_scale=1.0)})
    assert sorted(encoder_comparison(runs)["run_id"]) == ["d0", "d1", "t0", "t1"]
    assert encoder_comparison(runs[runs["arch"] == "tgr"]).empty  # one encoder: no comparison
    assert encoder_comparison(runs.iloc[:0]).empty


def _metrics(recipe: str, run_id: str, seeds, returns, update_count=3) -> list[dict]:
    return [{"recipe": recipe, "arch": "tgr", "run_id": run_id, "seed": s, "update": u, "env_steps": 100 * (u + 1),
             "episode_return": r + u} for s, r in zip(seeds, returns) for u in range(update_count)]


def test_return_curves_average_the_seeds_of_one_recipe_only():
    m = pd.DataFrame(_metrics("A", "r1", [0, 1], [0.0, 10.0]) + _metrics("A", "r2", [0], [20.0])
                     + _metrics("B", "r3", [0], [100.0]))
    bands = tables.return_bands(m, "all train runs", window=1)["bands"]
    last = bands.groupby("recipe").last()
    assert last.loc["A", "mean"] == pytest.approx((0 + 10 + 20) / 3 + 2) and last.loc["A", "seeds"] == 3
    assert last.loc["B", "mean"] == pytest.approx(102.0) and last.loc["B", "seeds"] == 1


def test_targeting_curves_pool_seeds_by_their_episodes():
    rows = [{"label": "A", "run_id": "r1", "seed": s, "update": 0, "env_steps": 100, "num_agents": 4,
             "leader_share": share, "argmax_correct": hit, "episodes_done": n}
            for s, share, hit, n in ((0, 0.5, 1.0, 1), (1, 0.1, 0.0, 3))]
    curves = tables.targeting_curves(pd.DataFrame(rows), window=1)
    row = curves["curves"].iloc[0]
    assert row["label"] == "A (2 seeds)" and curves["chance"] == 0.25
    assert row["argmax_correct"] == pytest.approx(0.25)  # 1 hit in 4 episodes, not the mean of 1.0 and 0.0
    assert row["leader_share"] == pytest.approx((0.5 + 0.3) / 4)
