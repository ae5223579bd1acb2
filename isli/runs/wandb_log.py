"""wandb, offline by default, that never blocks training: a failed or slow start falls back to local
files with one warning, and `finish()` always runs."""
from __future__ import annotations

import logging
import os
import warnings
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)


class WandbRun:
    """A thin guard around one wandb run; every method is a no-op when wandb is off or failed."""

    def __init__(self, logger_cfg: Any, run_dir: Path, run_id: str, job_type: str, group: str | None,
                 tags: list[str], config: dict):
        self.run = None
        if logger_cfg.name == "none" or logger_cfg.mode == "disabled":
            return
        os.environ.setdefault("WANDB_SILENT", "true")
        try:
            import wandb

            settings = wandb.Settings(init_timeout=float(logger_cfg.init_timeout_s), console="off")
            self.run = wandb.init(
                project=logger_cfg.project, entity=logger_cfg.entity, mode=logger_cfg.mode,
                dir=str(run_dir), id=run_id, resume="allow", group=group, job_type=job_type,
                tags=[t[:64] for t in tags], config=config, settings=settings, reinit="create_new",
            )
        except Exception as err:  # any failure to start: keep training, say so once
            warnings.warn(f"wandb did not start ({type(err).__name__}: {err}); logging to local files only")
            self.run = None

    @property
    def active(self) -> bool:
        return self.run is not None

    def log(self, data: dict, step: int) -> None:
        if self.run is not None:
            try:
                self.run.log(data, step=step)
            except Exception as err:  # pragma: no cover - a logging failure must not end training
                log.warning("wandb.log failed: %s", err)

    def summary(self, data: dict) -> None:
        if self.run is not None:
            self.run.summary.update(data)

    def finish(self, exit_code: int = 0) -> None:
        if self.run is not None:
            try:
                self.run.finish(exit_code=exit_code)
            finally:
                self.run = None
