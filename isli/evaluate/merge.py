"""Merging the parts of a multirun evaluation (one part per N) into one record, under a file lock."""
from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import time
from pathlib import Path

import pandas as pd

from isli.evaluate.config import EVALS_DIR
from isli.evaluate.tables import conditions_summary, headline, primary_episodes, write_outputs
from isli.runs.record import RunRecord


def _lock(path: Path):
    import fcntl

    path.parent.mkdir(parents=True, exist_ok=True)
    handle = open(path, "w")
    fcntl.flock(handle, fcntl.LOCK_EX)
    return handle


def merge_parts(output_root: Path, summary: dict, ev, log=print) -> Path | None:
    """Refresh the merged record of every completed part sharing this part's merge group; None if alone."""
    group = summary["merge_group"]
    evals = Path(output_root) / EVALS_DIR
    merged = RunRecord(evals / f"{summary['experiment']}-{group}")
    with contextlib.closing(_lock(evals / f".{merged.path.name}.lock")):
        parts = []
        for path in sorted(evals.glob("*/summary.json")):
            s = json.loads(path.read_text())
            if s.get("merge_group") == group and s.get("status") == "completed" and not s.get("merged_from"):
                parts.append((s, RunRecord(path.parent)))
        if len(parts) < 2:
            return None
        parts.sort(key=lambda p: p[0].get("created", 0))
        episodes = pd.concat([r.read_table("episodes.parquet") for _, r in parts], ignore_index=True)
        episodes = episodes.drop_duplicates(subset=["prober", "env_setting", "action_repeat", "num_agents", "v_max",
                                                    "seed", "episode"], keep="last")
        posts = [r.read_table("posterior.parquet") for _, r in parts]
        posts = [p for p in posts if p is not None]
        posterior = pd.concat(posts, ignore_index=True).drop_duplicates(["episode", "step", "agent"], keep="last") \
            if posts else None
        merged_ev = dataclasses.replace(ev, num_agents=sorted(int(n) for n in episodes["num_agents"].unique()))
        write_outputs(merged, merged_ev, episodes, posterior, summary["train_num_agents"], summary["train_v_max"])
        metas = [(json.loads((r.path / "meta.json").read_text()), r) for _, r in parts
                 if (r.path / "meta.json").exists()]
        prefer = ev.record.posterior_num_agents
        metas.sort(key=lambda m: (m[0]["num_agents"] not in prefer, m[0]["num_agents"]))
        if metas:
            meta, src = metas[0]
            (merged.path / "meta.json").write_text(json.dumps(meta, indent=2))
            if (src.path / "trajectory.npz").exists():
                tmp = merged.path / ".trajectory.npz.tmp"
                tmp.write_bytes((src.path / "trajectory.npz").read_bytes())
                os.replace(tmp, merged.path / "trajectory.npz")
        merged.write_config({"source_run": summary["source_run"], "eval": dataclasses.asdict(merged_ev)})
        prim = primary_episodes(episodes, ev)
        keys = ("experiment", "source_run", "source_path", "arch", "preset", "train_num_agents", "train_v_max",
                "paper_accuracy", "machine")
        fields = {k: summary[k] for k in keys if k in summary}
        merged.update_summary(run_id=merged.path.name, job_type="eval", status="completed", error=None,
                              created=time.time(), merged_from=[s["run_id"] for s, _ in parts],
                              num_agents=merged_ev.num_agents, merge_group=None, part_of=group,
                              wall_time_s=float(sum(s.get("wall_time_s") or 0 for s, _ in parts)),
                              **fields, **headline(prim, ev.estimator.calibration_bins),
                              conditions=conditions_summary(episodes, ev.estimator.calibration_bins))
        log(f"[eval] merged {len(parts)} parts ({', '.join(s['run_id'] for s, _ in parts)}) into {merged.path}")
        return merged.path
