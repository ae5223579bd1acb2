"""Identification per trained seed, and its spread over seeds: whether an accuracy belongs to the training
recipe or to one lucky seed.

A Wilson interval (the identification table's) counts episodes, so it narrows with more episodes of one
seed; the spread here counts seeds. Seeds of one recipe may come from several training runs (a run of
`num_seeds` vmapped seeds, or runs differing only in `seed`): rows group by the source run's
`recipe_hash`, its config without the seed keys. Only probers with trained parameters have seeds.
"""
from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from isli.estimator.metrics import expected_calibration_error, t_interval
from isli.probers.policy import KINDS
from isli.runs.record import RunRecord, read_parquet_file, recipe_hash, source_folder

SPREAD_GROUP = ["experiment", "estimator_mode", "variant", "prober", "env_setting", "control_hz", "recipe"]


def _recipe(record_path, summary) -> tuple[str, str]:
    """(the source run's recipe hash (10 hex), its encoder), or (its run id, "?") where its folder is not on this
    machine."""
    source = source_folder(record_path, summary)
    if source is not None and (source / "config.yaml").exists():
        config = RunRecord(source).read_config()
        return recipe_hash(config)[:10], str((config.get("arch") or {}).get("name", "?"))
    return f"run {summary.get('source_run')}", "?"


def per_seed_rows(experiment: str, run, summary, mode: str, variant: str) -> pd.DataFrame:
    """One row per (learned prober, env setting, control rate, trained seed) of one eval record: episodes,
    accuracy, argmax q, ECE and chance (the mean of 1/N) of that seed's episodes, with its source run, recipe
    and encoder."""
    path = Path(run["path"]) / "episodes.parquet"
    if not path.exists():
        return pd.DataFrame()
    episodes = read_parquet_file(path)
    episodes = episodes[episodes["prober"].map(lambda p: p in KINDS and KINDS[p].seeded)]
    (recipe, arch), rows = _recipe(run["path"], summary), []
    for (prober, setting, repeat, seed), g in episodes.groupby(["prober", "env_setting", "action_repeat", "seed"]):
        rows.append({"experiment": experiment, "estimator_mode": mode, "variant": variant, "prober": prober,
                     "env_setting": setting, "control_hz": 20 / int(repeat), "recipe": recipe, "arch": arch,
                     "source_run": summary.get("source_run"), "seed": int(seed), "episodes": len(g),
                     "accuracy": float(g["correct"].mean()), "chance": float((1.0 / g["num_agents"]).mean()),
                     "argmax_q": float(g["argmax_correct"].mean()) if "argmax_correct" in g else math.nan,
                     "ece": expected_calibration_error(g["confidence"], g["correct"]),
                     "eval_run": run["run_id"]})
    return pd.DataFrame(rows)


def seed_spread(rows: pd.DataFrame) -> pd.DataFrame:
    """Per (experiment, posterior, variant, prober, setting, control rate, recipe): the number of trained seeds,
    each seed's accuracy (`source_run/seed: acc`), their mean, s.d. and Student-t 95% interval of the mean (clipped
    to [0, 1]: with three seeds it can reach past either end), and the mean and worst of the seeds' ECEs (a
    calibration goal holds for a recipe only if it holds for its worst seed)."""
    if rows.empty:
        return pd.DataFrame()
    rows = rows.drop_duplicates(SPREAD_GROUP + ["source_run", "seed"], keep="last")  # a seed evaluated twice
    out = []
    for key, g in rows.groupby(SPREAD_GROUP, sort=False):
        acc = g["accuracy"].to_numpy(float)
        lo, hi = t_interval(acc)
        lo, hi = max(lo, 0.0), min(hi, 1.0)  # an accuracy's interval, clipped to where an accuracy can be (NaN stays)
        out.append({**dict(zip(SPREAD_GROUP, key)), "seeds": len(g), "episodes_per_seed": int(g["episodes"].min()),
                    "per_seed": ", ".join(f"{r.source_run}/{r.seed}: {100 * r.accuracy:.1f}%"
                                          for r in g.itertuples()),
                    "accuracy_mean": float(acc.mean()), "accuracy_sd": float(acc.std(ddof=1)) if acc.size > 1
                    else math.nan, "ci_low": lo, "ci_high": hi, "accuracy_min": float(acc.min()),
                    "accuracy_max": float(acc.max()), "argmax_q_mean": float(g["argmax_q"].mean()),
                    "ece_mean": float(g["ece"].mean()), "ece_max": float(g["ece"].max()),
                    "chance": float(g["chance"].mean())})
    return pd.DataFrame(out)
