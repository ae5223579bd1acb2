"""Time to skill: the wall time from a fresh start of a training run until its prober, as evaluated, first
finds the leader in 50% and in 75.8% (the paper's N = 19 figure) of held-out episodes.

Reads a run's metrics.parquet, whose held-out probe (`train.heldout_every_updates`, isli/train/heldout.py)
scored greedy episodes at N = 19, v_max = 0.3 by argmax q (the most-touched agent is the leader). The wall
time is the run's own training time (wall_time_s, resumes included) plus the probes' own time (heldout_s)
up to that update. Prints the probe curve, the thresholds' first crossings and the probe from which the
curve stays above them (up to the run's last probe), the machine and the load the run recorded, and the
load now.

    python -m isli.train +arch=tgr output_root=outputs/time_to_skill train.heldout_every_updates=50
    .venv/bin/python bench/time_to_skill.py --run outputs/time_to_skill/runs/tgr-a81e9c31f3
"""
from __future__ import annotations

import argparse
import os
import platform

import pandas as pd

from isli.runs.record import RunRecord

THRESHOLDS = (0.5, 0.758)


def probe_curve(metrics: pd.DataFrame) -> pd.DataFrame:
    """One row per probe: update, env_steps, wall time (training + probes so far, s), and the held-out scores
    averaged over seeds."""
    m = metrics.sort_values(["update", "seed"])
    per_update = m.groupby("update").agg(env_steps=("env_steps", "max"), train_s=("wall_time_s", "max"),
                                         load=("load_avg_1m", "mean"),
                                         probe_s=("heldout_s", "max"), argmax_q=("heldout_argmax_q", "mean"),
                                         leader_share=("heldout_leader_share", "mean"))
    per_update["wall_s"] = per_update["train_s"] + per_update["probe_s"].fillna(0.0).cumsum()
    return per_update.dropna(subset=["argmax_q"]).reset_index()


def first_crossing(curve: pd.DataFrame, threshold: float) -> pd.Series | None:
    """The first probe at or above `threshold`, or None."""
    hit = curve[curve["argmax_q"] >= threshold]
    return None if hit.empty else hit.iloc[0]


def sustained_crossing(curve: pd.DataFrame, threshold: float) -> pd.Series | None:
    """The first probe from which every later probe of the run is at or above `threshold`, or None (the
    curve is not monotone: a first crossing can be followed by a fall)."""
    below = (curve["argmax_q"] < threshold).to_numpy()
    if below.size == 0 or below[-1]:
        return None
    last_below = below.nonzero()[0]
    return curve.iloc[0 if last_below.size == 0 else last_below[-1] + 1]


def describe(hit: pd.Series | None) -> str:
    return ("not reached" if hit is None else
            f"{hit['wall_s']:.0f} s ({hit['wall_s'] / 60:.1f} min) at update {int(hit['update'])}, "
            f"{int(hit['env_steps']):,} env steps")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--run", required=True, help="the run folder")
    args = ap.parse_args()
    record = RunRecord(args.run)
    metrics, summary = record.read_metrics(), record.read_summary()
    if metrics is None or "heldout_argmax_q" not in metrics or "load_avg_1m" not in metrics:
        raise SystemExit(f"{args.run} logged no held-out probe or no load average: train it with "
                         "train.heldout_every_updates > 0")
    curve = probe_curve(metrics)
    print(f"# run {summary.get('run_id')} ({summary.get('status')}), machine: {summary.get('machine')}; "
          f"now: {platform.processor() or platform.machine()}, load {os.getloadavg()[0]:.2f}")
    print("| update | env steps | wall s (train + probes) | load (1 min) | held-out argmax q | leader share |")
    print("|---|---|---|---|---|---|")
    for r in curve.itertuples():
        print(f"| {r.update} | {r.env_steps:,} | {r.wall_s:.0f} | {r.load:.2f} | {r.argmax_q:.1%} | {r.leader_share:.3f} |")
    for threshold in THRESHOLDS:
        print(f"time to {threshold:.1%} held-out argmax q: {describe(first_crossing(curve, threshold))}; "
              f"at or above it at every later probe from: {describe(sustained_crossing(curve, threshold))}")


if __name__ == "__main__":
    main()
