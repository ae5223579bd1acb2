"""The one rule for "the best trained run" (make evaluate, make figures): which completed train runs count as trained
probers, and of those the best; every run passed over is named with its reason."""
from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pandas as pd


PLUMBING_PRESETS = ("smoke",)  # presets that check the code runs; they train nothing worth evaluating
COUNTS_FROM_ENV_STEPS = 1_000_000
"""Chosen: a shorter run has not been seen to identify. At the cpu preset (tgr-86ebb30574) the held-out probe read
1% at 0.2M env steps, 58% at 0.6M and 85% at 1.4M; the smoke preset trains 512 steps, cpu_n6 1.5M, cpu 24M."""


def _numeric(frame: pd.DataFrame, name: str) -> pd.Series:
    import pandas as pd

    return pd.to_numeric(frame.get(name, pd.Series(float("nan"), index=frame.index)), errors="coerce")


def _completed_train_runs(index: pd.DataFrame, arch: str | None) -> pd.DataFrame:
    runs = index[(index["job_type"] == "train") & (index["status"] == "completed")]
    runs = runs if arch is None else runs[runs["arch"] == arch]
    return runs[_numeric(runs, "final_return").notna()]


def why_not_counted(run: pd.Series) -> str | None:
    """Why a completed train run does not count as a trained prober (None: it counts): a plumbing preset, fewer
    than COUNTS_FROM_ENV_STEPS env steps, or training over several flock speeds (curriculum.v_max_mix), a
    departure from the paper's single training speed that is evaluated only where it is named (run=...)."""
    preset, steps = run.get("preset"), _as_float(run.get("env_steps"))
    if preset in PLUMBING_PRESETS:
        return f"preset {preset} checks the code, it trains no prober"
    if not steps >= COUNTS_FROM_ENV_STEPS:
        return f"{steps:,.0f} env steps, fewer than the {COUNTS_FROM_ENV_STEPS:,} a prober needs to identify"
    mix = _speed_mixture(run.get("path"))
    if mix is not None:
        return f"trained over flock speeds {list(mix)} (curriculum.v_max_mix), not at one speed as the paper's"
    return None


def _speed_mixture(path):
    """A run folder's curriculum.v_max_mix (None: none, or no readable config there)."""
    from pathlib import Path

    from isli.runs.record import RunRecord

    if not isinstance(path, str) or not path:
        return None
    record = RunRecord(Path(path))
    try:
        config = record.read_config() if record.config_path.exists() else {}
    except ValueError:  # a config that does not parse: the index already reads such a run as it can
        return None
    return ((config or {}).get("curriculum") or {}).get("v_max_mix")


def _as_float(value) -> float:
    """A summary field as a float (missing or not a number: nan)."""
    try:
        return float(value)
    except (TypeError, ValueError):
        return float("nan")


def passed_over(index: pd.DataFrame, arch: str | None = None) -> list[str]:
    """"RUN_ID (why)" for each completed train run (of `arch`) that best_train_run does not count."""
    if index.empty:
        return []
    runs = _completed_train_runs(index, arch)
    return [f"{run['run_id']} ({why})" for _, run in runs.iterrows() if (why := why_not_counted(run))]


def best_train_run(index: pd.DataFrame, arch: str | None = None) -> pd.Series | None:
    """The one rule for "the best trained run": among the completed train runs (of `arch`) with a final_return that
    count as trained probers (why_not_counted), the longest-trained; of those the highest final leader share of
    interactions (the identification's training-time proxy), then the highest final_return. None when there is none
    (passed_over says why)."""
    if index.empty:
        return None
    runs = _completed_train_runs(index, arch)
    runs = runs.loc[[why_not_counted(run) is None for _, run in runs.iterrows()]] if len(runs) else runs
    if runs.empty:
        return None
    steps = _numeric(runs, "env_steps").fillna(-1.0)
    longest = runs[steps == steps.max()]
    ranked = longest.assign(_share=_numeric(longest, "final_leader_share").fillna(-1.0),
                            _ret=_numeric(longest, "final_return"))
    return ranked.sort_values(["_share", "_ret"], ascending=False).iloc[0].drop(["_share", "_ret"])
