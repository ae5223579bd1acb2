"""The tables of an eval record, from its episode rows: the headline, the surface, accuracy per point, the
reliability table, and the per-condition summaries (metrics from isli.estimator, each written once there)."""
from __future__ import annotations

import numpy as np
import pandas as pd

from isli.runs.record import RunRecord


def headline(episodes: pd.DataFrame, n_bins: int = 10) -> dict:
    """Accuracy + Wilson 95% CI, ECE, Brier, confidences and times of a set of episode rows."""
    from isli.estimator.metrics import accuracy, expected_calibration_error

    if episodes.empty:
        return {}
    acc = accuracy(episodes["prediction"].to_numpy(), episodes["leader"].to_numpy())
    conf = episodes["confidence"].to_numpy(float)
    corr = episodes["correct"].to_numpy(bool)
    found = episodes["identified"].to_numpy(bool)
    tti = episodes["time_to_id_s"].to_numpy(float)
    out = {
        "episodes": int(acc.n), "accuracy": acc.accuracy, "accuracy_ci": [acc.low, acc.high],
        "ece": expected_calibration_error(conf, corr, n_bins), "brier": float(episodes["brier"].mean()),
        "mean_confidence": float(conf.mean()),
        "mean_confidence_correct": float(conf[corr].mean()) if corr.any() else None,
        "mean_confidence_wrong": float(conf[~corr].mean()) if (~corr).any() else None,
        "identified_fraction": float(found.mean()),
        "median_time_to_id_s": float(np.median(tti[found])) if found.any() else None,
        "chance": float((1.0 / episodes["num_agents"]).mean()),
        "mean_return": float(episodes["episode_return"].mean()),
        # estimator-free: the most-touched agent is the leader (ties split), and the leader's share of contacts
        "argmax_accuracy": float(episodes["argmax_correct"].mean()) if "argmax_correct" in episodes else None,
        "mean_leader_share": float(episodes["leader_share"].mean()) if "leader_share" in episodes else None,
    }
    out.update(other_posteriors(episodes, n_bins))
    if "recovery_time_s" in episodes and episodes["recovery_time_s"].notna().any():
        r = episodes["recovery_time_s"].dropna().to_numpy(float)
        out.update(disconnected_episodes=int(r.size), recovered_fraction=float(np.isfinite(r).mean()),
                   median_recovery_time_s=float(np.median(r[np.isfinite(r)])) if np.isfinite(r).any() else None,
                   mean_leader_posterior_before_hide=float(episodes["leader_posterior_before_hide"].mean()),
                   mean_leader_posterior_min_after_hide=float(episodes["leader_posterior_min_after_hide"].mean()))
    return out


GROUP = ["prober", "env_setting", "action_repeat", "num_agents", "v_max"]


def surface_table(episodes: pd.DataFrame, train_n: int, train_v: float) -> pd.DataFrame:
    """One row per (prober, setting, action repeat, N, v_max, seed): the generalization surface columns."""
    def agg(g):
        found = g["identified"].to_numpy(bool)
        return pd.Series({
            "episodes": len(g), "mean_return": g["episode_return"].mean(), "accuracy": g["correct"].mean(),
            "mean_confidence": g["confidence"].mean(),
            "mean_time_to_id_s": g.loc[found, "time_to_id_s"].mean() if found.any() else np.nan,
            "identified_fraction": found.mean(), "mean_episode_length_s": g["episode_length_s"].mean(),
        })

    s = episodes.groupby(GROUP + ["seed"], sort=False).apply(agg, include_groups=False).reset_index()
    s["episodes"] = s["episodes"].astype(int)
    s["is_training_point"] = (s["num_agents"] == train_n) & np.isclose(s["v_max"], train_v, atol=1e-6)
    first = ["num_agents", "v_max", "seed", "episodes", "mean_return", "accuracy", "mean_confidence",
             "mean_time_to_id_s", "is_training_point"]
    return s[first + [c for c in s.columns if c not in first]]


def accuracy_table(episodes: pd.DataFrame) -> pd.DataFrame:
    """Accuracy per (prober, setting, action repeat, N, v_max) pooled over seeds, with Wilson 95% CIs."""
    from isli.estimator.metrics import wilson_interval

    rows = []
    for key, g in episodes.groupby(GROUP, sort=False):
        c, n = int(g["correct"].sum()), len(g)
        lo, hi = wilson_interval(c, n)
        rows.append(dict(zip(GROUP, key), episodes=n, correct=c, accuracy=c / n, ci_low=lo, ci_high=hi,
                         chance=1.0 / float(key[3]), mean_confidence=g["confidence"].mean()))
    return pd.DataFrame(rows)


def reliability(episodes: pd.DataFrame, n_bins: int) -> pd.DataFrame:
    """The reliability table of each (prober, setting, action repeat), with its ECE."""
    from isli.estimator.metrics import expected_calibration_error, reliability_table

    frames = []
    for key, g in episodes.groupby(GROUP[:3], sort=False):
        t = reliability_table(g["confidence"], g["correct"], n_bins)
        t["ece"] = expected_calibration_error(g["confidence"], g["correct"], n_bins)
        for name, value in zip(GROUP[:3], key):
            t[name] = value
        frames.append(t)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def write_outputs(record: RunRecord, ev, episodes: pd.DataFrame, posterior: pd.DataFrame | None, train_n, train_v):
    """Every table of an eval record from its episode rows (also used to build merged records)."""
    record.write_table("episodes.parquet", episodes)
    record.write_table("surface.parquet", surface_table(episodes, train_n, train_v))
    record.write_table("accuracy.parquet", accuracy_table(episodes))
    record.write_table("reliability.parquet", reliability(episodes, ev.estimator.calibration_bins))
    if posterior is not None and len(posterior):
        record.write_table("posterior.parquet", posterior)


def other_posteriors(episodes: pd.DataFrame, n_bins: int = 10) -> dict:
    """accuracy_<mode>, ece_<mode>, brier_<mode> and mean_confidence_wrong_<mode> of every second posterior mode the
    episode rows carry (isli.evaluate.scoring.other_posterior_rows), for the side-by-side report."""
    from isli.estimator.metrics import expected_calibration_error
    from isli.estimator.names import MODES

    out = {}
    for mode in (m for m in MODES if f"correct_{m}" in episodes):
        scored = episodes[episodes[f"correct_{mode}"].notna()]  # the motion classifier has no posterior
        if scored.empty:
            continue
        conf = scored[f"confidence_{mode}"].to_numpy(float)
        corr = scored[f"correct_{mode}"].to_numpy(bool)
        out.update({f"accuracy_{mode}": float(corr.mean()), f"ece_{mode}": expected_calibration_error(conf, corr, n_bins),
                    f"brier_{mode}": float(scored[f"brier_{mode}"].mean()),
                    f"mean_confidence_wrong_{mode}": float(conf[~corr].mean()) if (~corr).any() else None})
    return out


def conditions_summary(episodes: pd.DataFrame, n_bins: int) -> list:
    out = []
    for key, g in episodes.groupby(GROUP[:3], sort=False):
        out.append({**dict(zip(GROUP[:3], [key[0], key[1], int(key[2])])), **headline(g, n_bins)})
    return out


def primary_episodes(episodes: pd.DataFrame, ev) -> pd.DataFrame:
    """The headline condition's rows: the EvalConfig's first prober, env setting and action repeat."""
    reps = ev.action_repeat if isinstance(ev.action_repeat, list) else [ev.action_repeat]
    return episodes[(episodes["prober"] == ev.probers[0]) & (episodes["env_setting"] == ev.env_settings[0])
                    & (episodes["action_repeat"] == int(reps[0]))]
