"""The held-out probe over training, per recipe: argmax q at each run's probe point (isli/train/heldout.py) against
env steps, the mean over the recipe's seeds, at the updates where every recipe compared logged a probe."""
from __future__ import annotations

import pandas as pd

from isli.report.recipes import read_config


def probe_over_training(metrics: pd.DataFrame) -> pd.DataFrame:
    """One row per recipe, one column per update that every recipe probed (its env steps in the name, e.g.
    "2.0M"), each cell the mean heldout_argmax_q over that recipe's seeds; plus "seeds". metrics: rows of update,
    env_steps, heldout_argmax_q, run_id, seed and recipe, and where given probe, whose values per recipe become its
    "probe" column (isli.report.loaders.load_return_curves). Empty where no run logged the probe."""
    if "heldout_argmax_q" not in metrics:
        return pd.DataFrame()
    probes = metrics.dropna(subset=["heldout_argmax_q"])
    if probes.empty:
        return pd.DataFrame()
    shared = set.intersection(*(set(g["update"]) for _, g in probes.groupby("recipe")))
    probes = probes[probes["update"].isin(shared)]
    table = probes.pivot_table(index="recipe", columns="update", values="heldout_argmax_q", aggfunc="mean")
    steps = probes.groupby("update")["env_steps"].max()
    table.columns = [f"{steps[u] / 1e6:.1f}M" for u in table.columns]
    seeds = metrics[["recipe", "run_id", "seed"]].drop_duplicates().groupby("recipe").size()
    table = table.assign(seeds=seeds)
    if "probe" in probes:  # where each recipe's probe played (probe_point below)
        table = table.assign(probe=probes.groupby("recipe")["probe"].agg(lambda p: "; ".join(sorted(set(p)))))
    return table.reset_index()


def probe_point(run_path) -> str:
    """Where a train run's held-out probe played, from its config.yaml (train.heldout_*; the schema's defaults where
    an older config lacks them), e.g. "N = 19, v 0.3, 200 episodes"."""
    from isli.config import TrainLoopConfig

    train, default = read_config(run_path).get("train") or {}, TrainLoopConfig()
    n, v, e = (train.get(k, getattr(default, k)) for k in ("heldout_num_agents", "heldout_v_max", "heldout_episodes"))
    return f"N = {int(n)}, v {float(v):g}, {int(e)} episodes"
