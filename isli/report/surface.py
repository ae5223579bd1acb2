"""The generalization surface beside its oracle bound: how much of what the env allows the learned prober reaches
at each (N, v_max), and per v_max row, against chance.

The bound of a point is the best oracle's accuracy on that point's episodes (the oracles are told who leads,
isli.probers.names.ORACLES); chance is the mean of 1/N over the point's episodes.
"""
from __future__ import annotations

import pandas as pd

from isli.probers.names import ORACLES

CHANCE_MULTIPLE = 3.0  # the surface goal: every v_max row above three times chance


def surface_with_bound(points: pd.DataFrame, setting: str = "isli", action_repeat: int = 1) -> pd.DataFrame:
    """Per (num_agents, v_max) of one record's accuracy table (rows of prober, env_setting, action_repeat,
    num_agents, v_max, episodes, correct, accuracy, chance): the learned accuracy, the oracle bound (the best oracle
    there), which oracle it was, chance and learned / bound. Several records (trained seeds) pool their episodes.
    Points without a learned or an oracle row are left out."""
    rows = points[(points["env_setting"] == setting) & (points["action_repeat"] == action_repeat)]
    rows = (rows.groupby(["prober", "num_agents", "v_max"], as_index=False)
            .agg(episodes=("episodes", "sum"), correct=("correct", "sum"), chance=("chance", "mean")))
    rows["accuracy"] = rows["correct"] / rows["episodes"]
    learned = rows[rows["prober"] == "learned"].set_index(["num_agents", "v_max"])
    oracles = rows[rows["prober"].isin(ORACLES)]
    if learned.empty or oracles.empty:
        return pd.DataFrame()
    best = oracles.loc[oracles.groupby(["num_agents", "v_max"])["accuracy"].idxmax()].set_index(["num_agents", "v_max"])
    both = learned.index.intersection(best.index)
    out = pd.DataFrame({"learned": learned.loc[both, "accuracy"], "oracle_bound": best.loc[both, "accuracy"],
                        "bound_prober": best.loc[both, "prober"], "chance": learned.loc[both, "chance"],
                        "episodes": learned.loc[both, "episodes"]})
    out["of_bound"] = out["learned"] / out["oracle_bound"]
    return out.reset_index().sort_values(["v_max", "num_agents"], ignore_index=True)


def surface_rows(surface: pd.DataFrame) -> pd.DataFrame:
    """Per v_max row of `surface_with_bound`, and one row "all" over the grid: the mean learned accuracy, the mean
    bound, their ratio (mean over mean, as the goal states it), the mean chance, and whether the learned mean is
    above CHANCE_MULTIPLE x chance."""
    if surface.empty:
        return pd.DataFrame()
    groups = [(f"{v:g}", g) for v, g in surface.groupby("v_max")] + [("all", surface)]
    rows = [{"v_max": label, "points": len(g), "learned": g["learned"].mean(), "oracle_bound": g["oracle_bound"].mean(),
             "chance": g["chance"].mean()} for label, g in groups]
    out = pd.DataFrame(rows)
    out["of_bound"] = out["learned"] / out["oracle_bound"]
    out[f"above_{CHANCE_MULTIPLE:g}x_chance"] = out["learned"] > CHANCE_MULTIPLE * out["chance"]
    return out
