"""The oracle bound and the passive classifier of one record, borrowed by the records that ran the learned prober
alone on the same episodes (`python -m isli.report.tables --evals ... --references REF ...`).

An encoder comparison evaluates every trained seed on one episode set (arch_comparison_n19: the learned prober
alone, 1000 episodes a seed); what the env allows on those episodes is measured once, in a record that also ran the
oracles and the motion classifier there (confidence_n19). A row borrows a reference's rows only where both measured
the same episodes: the same (N, v_max, eval seed, episode index, leader) at each env setting and control rate, in
the same env (the evaluated runs' `env` config with the evaluation's `eval.env`, `eval.settings` and `eval.seed`).
"""
from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from isli.probers.names import ORACLES, WATCHES
from isli.report.loaders import MissingInputs
from isli.runs.record import RunRecord, read_parquet_file, source_folder

REFERENCE_PROBERS = (*ORACLES, *WATCHES)
"""The probers whose accuracy stands beside a learned one: the oracles (their best is the bound) and the classifier."""

EPISODE_KEYS = ["num_agents", "v_max", "seed", "episode", "leader"]
ENV_NODES = ("env", "settings", "seed")  # the eval config's nodes that shape an episode


class NoSharedEpisodes(MissingInputs):
    """A reference record that measured none of the borrowing records' episodes."""


def episode_sets(episodes: pd.DataFrame) -> dict:
    """{(prober, env_setting, control_hz): frozenset of (N, v_max, seed, episode, leader)} of one record."""
    return {(p, s, 20 / int(r)): frozenset(map(tuple, g[EPISODE_KEYS].itertuples(index=False)))
            for (p, s, r), g in episodes.groupby(["prober", "env_setting", "action_repeat"])}


def env_identity(path: Path) -> tuple:
    """What shapes a record's episodes besides their keys: the evaluated run's `env` config (without the N and
    v_max the evaluation sets) and the evaluation's own env nodes."""
    record = RunRecord(path)
    config = record.read_config() if record.config_path.exists() else {}
    source = source_folder(path, record.read_summary())
    trained = RunRecord(source).read_config() if source and (source / "config.yaml").exists() else {}
    env = {k: v for k, v in (trained.get("env") or {}).items() if k not in ("num_agents", "v_max")}
    own = config.get("eval") or {}
    return tuple(json.dumps(node, sort_keys=True, default=str) for node in (env, *(own.get(n) for n in ENV_NODES)))


def borrowed_references(head: pd.DataFrame, reference_head: pd.DataFrame, paths: dict) -> pd.DataFrame:
    """The reference probers' rows of `reference_head`, one copy for each record of `head` that measured the same
    episodes without them, relabelled with that record's `eval_run` and the reference's id in `measured_in`.
    `paths` maps each record's id to its folder. Raises NoSharedEpisodes for a reference that no record shares."""
    refs = reference_head[reference_head["prober"].isin(REFERENCE_PROBERS)]
    own = {run: (episode_sets(read_parquet_file(paths[run] / "episodes.parquet")), env_identity(paths[run]))
           for run in head["eval_run"].unique()}
    rows = []
    for ref_run, ref_rows in refs.groupby("eval_run", sort=False):
        theirs, their_env = episode_sets(read_parquet_file(paths[ref_run] / "episodes.parquet")), env_identity(paths[ref_run])
        shared = 0
        for run, (sets, env) in own.items():
            present = set(head.loc[head["eval_run"] == run, "prober"])
            for _, row in ref_rows.iterrows():
                key = (row["prober"], row["env_setting"], row["control_hz"])
                learned = sets.get(("learned", *key[1:]))
                if env == their_env and row["prober"] not in present and learned and learned == theirs.get(key):
                    rows.append({**row.to_dict(), "eval_run": run, "measured_in": ref_run})
                    shared += 1
        if not shared:
            raise NoSharedEpisodes(
                f"--references {ref_run}: it measured none of the episodes of {', '.join(own)} (the same N, v_max, "
                "eval seed, episodes and env are needed); give a record of their episode set")
    return pd.DataFrame(rows, columns=[*head.columns, "measured_in"])
