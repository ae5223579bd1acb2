"""The tables the figures draw, computed here and drawn by `plots/` (which computes nothing): a run's
final returns, the learned prober's episodes, the per-prober accuracy with Wilson bounds, the recorded
episodes and the disconnection event of a posterior table, a checked trajectory, bootstrap bands, and
markdown."""
from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numpy as np
import pandas as pd

from isli.estimator.metrics import wilson_interval
from isli.estimator.posterior import TIE_RTOL
from isli.evaluate.config import REFERENCES

TRAJECTORY_KEYS = ("positions", "prober", "goal", "leader", "r_p", "dt")


def final_returns(metrics: pd.DataFrame) -> pd.DataFrame:
    """The last finite episode_return of every (run_id, seed): columns run_id, seed, final_return, env_steps."""
    m = metrics.dropna(subset=["episode_return"]).sort_values(["run_id", "seed", "update"])
    last = m.groupby(["run_id", "seed"], sort=False).tail(1)
    return last.rename(columns={"episode_return": "final_return"})[
        ["run_id", "seed", "final_return", "env_steps"]].reset_index(drop=True)


def condition_references(conditions: list, setting: str = "isli", action_repeat: int = 1,
                         shown: tuple = ("oracle bound", "passive classifier")) -> dict:
    """{"oracle bound": the best oracle's accuracy, "passive classifier": the motion classifier's}: the references
    `shown` (isli.evaluate.config.REFERENCES names each reference prober's kind) among one eval summary's
    `conditions` at one env setting and control rate, the best of each kind; one the record lacks is left out."""
    best: dict = {}
    for c in conditions:
        kind = REFERENCES.get(c.get("prober"))
        if kind in shown and c.get("env_setting") == setting and int(c.get("action_repeat", 1)) == action_repeat \
                and c.get("accuracy") is not None:
            best[kind] = max(best.get(kind, c["accuracy"]), c["accuracy"])
    return {kind: best[kind] for kind in shown if kind in best}


def learned_isli(episodes: pd.DataFrame) -> pd.DataFrame:
    """The learned prober's episodes in the paper's env setting, where those columns exist."""
    e = episodes
    if "prober" in e:
        e = e[e["prober"] == "learned"]
    if "env_setting" in e and (e["env_setting"] == "isli").any():
        e = e[e["env_setting"] == "isli"]
    return e


def headline_rate(table: pd.DataFrame) -> pd.DataFrame:
    """The learned prober's rows in the paper's env setting (learned_isli) at the first action repeat listed
    (the experiment's headline rate), where that column exists."""
    t = learned_isli(table)
    if "action_repeat" in t and len(t):
        t = t[t["action_repeat"] == t["action_repeat"].iloc[0]]
    return t


def baseline_table(episodes: pd.DataFrame) -> pd.DataFrame:
    """Accuracy per (v_max, env_setting, prober) with 95% Wilson bounds, the chance level mean(1/N) and the swarm
    sizes pooled ("8/15/19"); without a v_max column, per (env_setting, prober)."""
    keys = [k for k in ("v_max", "env_setting", "prober") if k in episodes]
    t = (episodes.groupby(keys, as_index=False)
         .agg(correct=("correct", "sum"), episodes=("correct", "size"),
              chance=("num_agents", lambda n: float((1.0 / n).mean())),
              sizes=("num_agents", lambda n: "/".join(str(int(k)) for k in sorted(set(n))))))
    t["accuracy"] = t["correct"] / t["episodes"]
    bounds = [wilson_interval(int(k), int(n)) for k, n in zip(t["correct"], t["episodes"])]
    t["ci_lo"], t["ci_hi"] = [b[0] for b in bounds], [b[1] for b in bounds]
    return t


def recorded_episodes(posterior: pd.DataFrame) -> pd.DataFrame:
    """One row per recorded (experiment, episode), in first-appearance order, with its swarm size N."""
    return (posterior.groupby(["experiment", "episode"], sort=False)["agent"].nunique()
            .rename("num_agents").reset_index())


def pick_small_swarm_episode(posterior: pd.DataFrame, prefer_n: int = 8) -> tuple[str, int]:
    """The first recorded episode with N == prefer_n, else the first with the smallest N."""
    eps = recorded_episodes(posterior)
    exact = eps[eps["num_agents"] == prefer_n]
    row = exact.iloc[0] if len(exact) else eps.loc[eps["num_agents"].idxmin()]
    return row["experiment"], row["episode"]


def final_guess(posterior: pd.DataFrame) -> list[int]:
    """The agents of one recorded episode whose final posterior ties for the largest (isli.estimator's
    TIE_RTOL): one agent, or several when the estimator could not separate them."""
    last = posterior[posterior["time_s"] == posterior["time_s"].max()]
    return last[last["posterior"] >= last["posterior"].max() * (1 - TIE_RTOL)]["agent"].astype(int).tolist()


def disconnection_event(d: pd.DataFrame, meta: dict) -> tuple[float | None, list[int]]:
    """When agents vanish and which: meta's hide_time_s / hidden_agents, else read from `visible`."""
    hide = meta.get("hide_time_s")
    hidden = [int(a) for a in (meta.get("hidden_agents") or [])]
    if "visible" in d:
        gone = d[~d["visible"].astype(bool)]
        if hide is None and len(gone):
            hide = float(gone["time_s"].min())
        if not hidden and len(gone):
            hidden = sorted(int(a) for a in gone["agent"].unique())
    return (None if hide is None else float(hide)), hidden


def check_trajectory(traj) -> dict:
    """The recorded episode as plain arrays; raises KeyError naming any missing contract key."""
    missing = [k for k in TRAJECTORY_KEYS if k not in traj]
    if missing:
        raise KeyError(f"trajectory lacks {', '.join(missing)}")
    out = {k: np.asarray(traj[k]) for k in traj}
    out["leader"], out["r_p"], out["dt"] = int(out["leader"]), float(out["r_p"]), float(out["dt"])
    return out


def bootstrap_mean_ci(values: np.ndarray, level: float = 0.95, n_boot: int = 1000,
                      seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Percentile bootstrap CI of the mean across columns, for every row at once.

    values: (U, S), one row per x position and one column per seed; NaN marks a missing seed.
    Returns (lo, hi), each (U,). Rows with a single finite value get lo = hi = that value.
    """
    values = np.asarray(values, dtype=float)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, values.shape[1], size=(n_boot, values.shape[1]))
    tail = (1.0 - level) / 2.0 * 100.0
    lo, hi = np.full(len(values), np.nan), np.full(len(values), np.nan)
    with np.errstate(all="ignore"), _quiet_nan_warnings():
        for start in range(0, len(values), 256):  # chunks bound the (rows, n_boot, S) temporary
            rows = slice(start, start + 256)
            means = np.nanmean(values[rows][:, idx], axis=2)  # (rows, n_boot)
            lo[rows], hi[rows] = np.nanpercentile(means, [tail, 100.0 - tail], axis=1)
    return lo, hi


@contextlib.contextmanager
def _quiet_nan_warnings() -> Iterator[None]:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


def markdown_table(df: pd.DataFrame) -> str:
    """A GitHub-flavoured markdown table of df's values as strings (no tabulate dependency)."""
    head = "| " + " | ".join(map(str, df.columns)) + " |"
    rule = "|" + "|".join("---" for _ in df.columns) + "|"
    rows = ["| " + " | ".join(map(str, r)) + " |" for r in df.itertuples(index=False)]
    return "\n".join([head, rule, *rows])
