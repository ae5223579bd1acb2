"""The table each figure draws, computed from what its loader found (isli.report.loaders): every mean,
band, bin and interval of a figure is computed here, and `plots/` only draws these tables and writes files.

Each function takes a loader's inputs and returns the keyword arguments of its `fig_<name>`.
"""
from __future__ import annotations

from collections import Counter

import numpy as np
import pandas as pd

from isli.estimator.metrics import expected_calibration_error
from isli.estimator.names import MODE_SUMMARIES
from isli.report.frames import baseline_table, bootstrap_mean_ci, final_returns
from isli.report.recipes import ARCH_LABELS

HPARAMS = {"ppo.clip_eps": "clip", "ppo.ent_coef": "entropy", "model.d_model": "d_model",
           "model.n_layers": "n_layers"}
"""The columns of the paper's Table I grid search, and their names in the table."""


def return_bands(metrics: pd.DataFrame, source: str, window: int = 20, n_boot: int = 1000, unfinished=()) -> dict:
    """Mean episode return per (recipe, update) over that recipe's seeds, each seed's return first averaged over
    `window` updates, with a 95% bootstrap band where there are several seeds.

    metrics: one row per (run, seed, update) with arch, seed, update, env_steps, episode_return, and optionally
    run_id and recipe (isli.report.recipes; without it each encoder is one recipe, named as the paper does).
    Curves are aligned on `update`; env_steps is the mean at that update. Returns {"bands": recipe, arch, update,
    env_steps, mean, lo, hi, seeds; "source": source; "window": window; "left_out": the runs not drawn because
    they have not completed (`unfinished`)}.
    """
    run = metrics["run_id"].astype(str) if "run_id" in metrics else ""
    df = metrics.dropna(subset=["episode_return"]).assign(unit=run + "/" + metrics["seed"].astype(str))
    if "recipe" not in df:
        df = df.assign(recipe=df["arch"].map(lambda arch: ARCH_LABELS.get(arch, arch)))
    frames = []
    for (recipe, arch), d in df.groupby(["recipe", "arch"], sort=False):
        wide = d.pivot_table(index="update", columns="unit", values="episode_return", aggfunc="mean")
        wide = wide.rolling(window, min_periods=1).mean().where(wide.notna())  # a seed's curve ends where it ends
        seeds = int(d["unit"].nunique())
        lo, hi = bootstrap_mean_ci(wide.to_numpy(), n_boot=n_boot) if seeds > 1 else (np.nan, np.nan)
        frames.append(pd.DataFrame({"recipe": recipe, "arch": arch, "update": wide.index,
                                    "env_steps": d.groupby("update")["env_steps"].mean().reindex(wide.index).to_numpy(),
                                    "mean": wide.mean(axis=1).to_numpy(), "lo": lo, "hi": hi, "seeds": seeds}))
    return {"bands": pd.concat(frames, ignore_index=True), "source": source, "window": window,
            "left_out": tuple(unfinished)}


def targeting_curves(metrics: pd.DataFrame, window: int = 20) -> dict:
    """Per recipe label, over its seeds: the leader's share of its interactions and the estimator-free accuracy
    (argmax q) of the episodes that ended in each update, pooled over the seeds and over `window` updates (each
    update's mean weighted by the episodes behind it), and chance 1/N.

    metrics: one row per (run, seed, update) with label, seed, num_agents, env_steps, leader_share, argmax_correct,
    episodes_done (run_id optional). Returns {"curves": label with its seed count, env_steps, leader_share,
    argmax_correct; "chance"; "window"}.
    """
    rates = ("leader_share", "argmax_correct")
    df = metrics[metrics["episodes_done"] > 0]
    df = df.assign(unit=(df["run_id"].astype(str) if "run_id" in df else "") + "/" + df["seed"].astype(str),
                   **{f"{c}_count": df[c] * df["episodes_done"] for c in rates})
    frames = []
    for label, d in df.groupby("label", sort=False):
        seeds = d["unit"].nunique()
        sums = d.groupby("update")[["episodes_done", *(f"{c}_count" for c in rates)]].sum().rolling(
            window, min_periods=1).sum()
        pooled = {c: (sums[f"{c}_count"] / sums["episodes_done"]).to_numpy() for c in rates}
        frames.append(pd.DataFrame({"label": f"{label} ({seeds} seed{'s' if seeds > 1 else ''})",
                                    "env_steps": d.groupby("update")["env_steps"].mean().to_numpy(), **pooled}))
    curves = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
        columns=["label", "env_steps", *rates])
    chance = 1.0 / float(df["num_agents"].iloc[0]) if len(df) else np.nan
    return {"curves": curves, "chance": chance, "window": window}


def _status_summary(statuses: pd.Series) -> str:
    counts = Counter(statuses.fillna("?"))
    if len(counts) == 1:
        return next(iter(counts))
    return ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))


def grid_search_results(runs: pd.DataFrame, metrics: pd.DataFrame) -> dict:
    """Table I with results: final return mean and s.d. over seeds per (clip, entropy, d_model, n_layers),
    best first. runs: index rows of the grid-search train runs; metrics: their metrics rows, with run_id."""
    runs = runs.copy()
    for col in HPARAMS:
        if col not in runs:
            runs[col] = np.nan
    empty = pd.DataFrame(columns=["run_id", "seed", "final_return", "env_steps"])
    final = final_returns(metrics) if len(metrics) else empty
    joined = runs[["run_id", "status", *HPARAMS]].merge(final, on="run_id", how="left")
    table = (joined.groupby(list(HPARAMS), dropna=False, sort=False)
             .agg(final_return_mean=("final_return", "mean"), final_return_sd=("final_return", "std"),
                  seeds=("final_return", "count"), env_steps=("env_steps", "max"),
                  runs=("run_id", lambda r: " ".join(sorted(set(map(str, r))))))
             .reset_index())
    status = runs.groupby(list(HPARAMS), dropna=False, sort=False)["status"].agg(_status_summary)
    table = table.merge(status.rename("status").reset_index(), on=list(HPARAMS), how="left")
    table = table.rename(columns=HPARAMS).sort_values("final_return_mean", ascending=False,
                                                      na_position="last").reset_index(drop=True)
    return {"table": table}


def _training_point(grid: pd.DataFrame) -> tuple[int, float] | None:
    """The grid point flagged is_training_point (from the source run's own N and v_max), else None: a run
    trained off the grid marks no point."""
    flagged = grid[grid["is_training_point"].astype(bool)]
    if len(flagged):
        return int(flagged["num_agents"].iloc[0]), float(flagged["v_max"].iloc[0])
    return None


def surface_grid(surface: pd.DataFrame) -> dict:
    """The generalization surface as v_max x N tables of mean return and accuracy (means over seeds).

    surface: one row per (num_agents, v_max, seed) with episodes, mean_return, accuracy, is_training_point.
    Returns {"mean_return", "accuracy": DataFrames indexed by v_max (rows) and N (columns); "training_point":
    (N, v_max) or None; "seeds": trained seeds; "episodes": median episodes per point}.
    """
    flag = surface["is_training_point"].fillna(False).astype(bool) if "is_training_point" in surface else False
    grid = (surface.assign(is_training_point=flag).groupby(["num_agents", "v_max"], as_index=False)
            .agg(mean_return=("mean_return", "mean"), accuracy=("accuracy", "mean"),
                 seeds=("seed", "nunique"), episodes=("episodes", "sum"),
                 is_training_point=("is_training_point", "any")))
    ns, vs = sorted(grid["num_agents"].unique()), sorted(grid["v_max"].unique())

    def wide(col):
        return grid.pivot(index="v_max", columns="num_agents", values=col).reindex(index=vs, columns=ns)

    return {"mean_return": wide("mean_return"), "accuracy": wide("accuracy"), "training_point": _training_point(grid),
            "seeds": int(grid["seeds"].max()), "episodes": int(grid["episodes"].median())}


def reliability_of_records(tables: pd.DataFrame) -> dict:
    """The eval records' own reliability tables (reliability.parquet: bins [lo, hi), 1.0 in the last, with the
    summary's ECE), one experiment after another, with each experiment's episode count n; so figure and summary
    agree by construction. Returns {"tables": ...; "bins": the bins per table}."""
    n = tables.groupby("experiment", sort=False)["count"].transform("sum")
    bins = int(tables.groupby("experiment", sort=False).size().iloc[0])
    return {"tables": tables.assign(n=n), "bins": bins}


def baseline_accuracy(episodes: pd.DataFrame) -> dict:
    """Accuracy per (v_max, env_setting, prober) with 95% Wilson bounds, chance mean(1/N) and the swarm sizes each
    bar pools (frames.baseline_table)."""
    return {"table": baseline_table(episodes)}


def confidence_split(episodes: pd.DataFrame, experiment: str, paper_accuracy: float | None = None,
                     posterior: str | None = None, references: dict | None = None) -> dict:
    """The learned prober's scored episodes of one experiment, its accuracy, chance mean(1/N), the posterior mode
    that scored them (the record's eval.estimator.mode) with what it is, and its ECE over 10 bins: the inputs of
    the paper's confidence histograms."""
    e = episodes.dropna(subset=["confidence"])
    hit = e["correct"].astype(bool)
    ece = expected_calibration_error(e["confidence"].to_numpy(), hit.to_numpy()) if len(e) else float("nan")
    mode = f"{posterior} ({MODE_SUMMARIES[posterior]})" if posterior in MODE_SUMMARIES else "posterior mode unknown"
    return {"episodes": e, "experiment": experiment, "paper_accuracy": paper_accuracy, "references": references,
            "accuracy": float(hit.mean()) if len(e) else float("nan"), "correct": int(hit.sum()),
            "chance": float((1.0 / e["num_agents"]).mean()) if len(e) else float("nan"),
            "posterior": mode, "ece": ece}
