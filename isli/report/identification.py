"""The identification rows of eval records: one headline row per (record, prober, env setting, control rate), the
per-point accuracy, the generalization surface and one row per trained seed, of the latest record of each
experiment or of the records named, with the reference rows they borrow (isli.report.references)."""
from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from isli.estimator.names import MODES as POSTERIOR_MODES
from isli.evaluate.config import EVAL_EXPERIMENTS
from isli.report.frames import learned_isli
from isli.report.loaders import MissingInputs, latest_eval_run
from isli.report.references import borrowed_references
from isli.report.seeds import per_seed_rows
from isli.runs.record import RunRecord, read_parquet_file

SESSION_KEYS = ("run=", "output_root=", "progress=", "+experiment=", "eval.probers=", "eval.env_settings=")
"""Overrides that say where an evaluation ran or which of its rows it holds, not what a row measured (each row names
its prober and setting): left out of a row's `variant`, so records that differ only in these pool over seeds."""


def _eval_runs(index: pd.DataFrame, evals) -> tuple[list[tuple[str, pd.Series]], list[str]]:
    """(experiment, index row) of the latest completed record of each experiment, or of exactly the records
    `evals` names (several per experiment allowed), and the lines of what was skipped."""
    if evals:
        rows = index.set_index("run_id", drop=False)
        missing = [e for e in evals if e not in rows.index]
        if missing:
            evals_there = index.loc[index["job_type"] == "eval", "run_id"] if len(index) else []
            raise MissingInputs(f"no eval record {missing} in the index; eval records there: "
                                f"{', '.join(evals_there) or 'none'}")
        return [(str(rows.loc[e, "experiment"]), rows.loc[e]) for e in evals], []
    found, skipped = [], []
    for experiment in EVAL_EXPERIMENTS:
        try:
            found.append((experiment, latest_eval_run(index, experiment, "accuracy.parquet")))
        except MissingInputs as err:
            skipped.append(f"{experiment}: {err}")
    return found, skipped


def _variant(run, summary) -> tuple[str, str]:
    """(the estimator's posterior mode, from the record's resolved config; the overrides that set this record
    apart from its experiment file). A record from before the mode existed ran the paper's recursion."""
    config = RunRecord(run["path"]).read_config() if (Path(run["path"]) / "config.yaml").exists() else {}
    mode = ((config.get("eval") or {}).get("estimator") or {}).get("mode", "recursive")
    words = str(summary.get("overrides") or "").split()
    return mode, " ".join(w for w in words if not w.startswith(SESSION_KEYS))


def identification_tables(index: pd.DataFrame, evals=None) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame,
                                                                   pd.DataFrame, list[str]]:
    """(headline per condition, accuracy per point, generalization surface, one row per trained seed (`seed_spread`
    and `encoder_ranking` read them), skipped-experiment lines) of the latest record of each experiment, or of
    the eval records `evals` names."""
    heads, points, surface, seeds = [], [], pd.DataFrame(), []
    found, skipped = _eval_runs(index, evals)
    for experiment, run in found:
        summary = pd.read_json(Path(run["path"]) / "summary.json", typ="series")
        mode, variant = _variant(run, summary)
        seeds.append(per_seed_rows(experiment, run, summary, mode, variant))
        for c in summary.get("conditions") or []:
            ci = c.get("accuracy_ci") or [math.nan, math.nan]
            heads.append({"experiment": experiment, "variant": variant, "estimator_mode": mode, "prober": c["prober"],
                          "env_setting": c["env_setting"],
                          "control_hz": 20 / int(c["action_repeat"]), "episodes": c.get("episodes"),
                          "accuracy": c.get("accuracy"), "ci_low": ci[0], "ci_high": ci[1], "chance": c.get("chance"),
                          "argmax_q": c.get("argmax_accuracy"), "leader_share": c.get("mean_leader_share"),
                          "paper_accuracy": summary.get("paper_accuracy") if c["prober"] == "learned" else None,
                          "ece": c.get("ece"), "brier": c.get("brier"), "mean_confidence": c.get("mean_confidence"),
                          "other_posterior": _other_posterior(c),
                          "identified_fraction": c.get("identified_fraction"),
                          "median_time_to_id_s": c.get("median_time_to_id_s"), "mean_return": c.get("mean_return"),
                          "median_recovery_time_s": c.get("median_recovery_time_s"),
                          "recovered_fraction": c.get("recovered_fraction"), "eval_run": run["run_id"],
                          "source_run": summary.get("source_run")})
        acc = read_parquet_file(Path(run["path"]) / "accuracy.parquet")
        points.append(acc.assign(experiment=experiment, eval_run=run["run_id"]))
        if experiment == "generalization":
            s = read_parquet_file(Path(run["path"]) / "surface.parquet")
            s = learned_isli(s)
            surface = (s.groupby(["num_agents", "v_max"])
                       .agg(seeds=("seed", "nunique"), episodes=("episodes", "sum"), accuracy=("accuracy", "mean"),
                            accuracy_sd=("accuracy", "std"), mean_return=("mean_return", "mean"),
                            mean_return_sd=("mean_return", "std"), is_training_point=("is_training_point", "any"))
                       .reset_index())
    head = pd.DataFrame(heads)
    point = pd.concat(points, ignore_index=True) if points else pd.DataFrame()
    return head, point, surface, pd.concat(seeds, ignore_index=True) if seeds else pd.DataFrame(), skipped


def _other_posterior(condition: dict) -> str:
    """The same episodes under the other posterior mode(s), e.g. "recursive 71.0%, ECE 0.290" ("–" in older records)."""
    shown = [f"{m} {100 * condition[f'accuracy_{m}']:.1f}%, ECE {condition[f'ece_{m}']:.3f}" for m in POSTERIOR_MODES
             if condition.get(f"accuracy_{m}") is not None]
    return "; ".join(shown) or "–"


def with_references(index: pd.DataFrame, head: pd.DataFrame, references) -> pd.DataFrame:
    """`head` and the reference rows its records borrow from the `references` records (isli.report.references)."""
    if not references:
        return head
    paths = {run: Path(path) for run, path in zip(index["run_id"], index["path"])}
    return pd.concat([head, borrowed_references(head, identification_tables(index, references)[0], paths)],
                     ignore_index=True)
