"""A Hydra callback that ends every multirun with one table: which jobs completed and which failed.
A sweep with a failed job exits, after every other job has run, with 3 (some completed) or 1 (none did)."""
from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from isli.runs.cli import mark_task_started
from isli.runs.exit_codes import ExitCode


def job_outcomes(sweep_dir: Path) -> list[dict]:
    """Status of each job folder of a multirun, read from the run record it points to."""
    outcomes = []
    for job_dir in sorted((p for p in sweep_dir.iterdir() if p.is_dir() and p.name.isdigit()), key=lambda p: int(p.name)):
        pointer = job_dir / "run.json"
        entry = {"job": int(job_dir.name), "run_id": None, "status": "failed", "error": "the job wrote no run record"}
        if pointer.exists():
            info = json.loads(pointer.read_text())
            summary_path = Path(info["run_dir"]) / "summary.json"
            summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
            entry.update(run_id=info.get("run_id"), status=summary.get("status", "failed"), error=summary.get("error"),
                         overrides=info.get("overrides", ""))
        outcomes.append(entry)
    return outcomes


class SweepSummary(Callback):
    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
        if not sweep_dir.exists():
            return
        outcomes = job_outcomes(sweep_dir)
        failed = [o for o in outcomes if o["status"] != "completed"]
        print(f"\n[isli] sweep {sweep_dir}: {len(outcomes) - len(failed)} of {len(outcomes)} jobs completed")
        for o in outcomes:
            mark = "ok  " if o["status"] == "completed" else "FAIL"
            line = f"  {mark} job {o['job']:>3} {o.get('run_id') or '-':<24} {o.get('overrides', '')}"
            if o["status"] != "completed":
                line += f"  <- {o['status']}: {o.get('error')}"
            print(line)
        sys.stdout.flush()
        if failed:
            mark_task_started()  # the jobs ran (maybe in other processes): this exit is the sweep's, not Hydra's
            sys.exit(ExitCode.SWEEP_PARTIAL if len(failed) < len(outcomes) else ExitCode.RUN_FAILED)
