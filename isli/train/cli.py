"""The Hydra entry point: `python -m isli.train +arch=tgr [overrides]`, or `-m` for a sweep.

A single run trains in this process. Each job of a multirun trains in a fresh Python process
(`python -m isli.train --job CONFIG.yaml`, through isli.runs.launch, as for isli.evaluate).
"""
from __future__ import annotations

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from isli.runs.cli import exit_with, hydra_exit, leave, mark_task_started, outcome
from isli.runs.launch import job_arguments, point_to_run, run_in_fresh_process, task_overrides
from isli import CONF_DIR
from isli.config import ARCH_CHOICES, IsliConfig, register_configs, to_container, typed
from isli.runs.record import run_id_for
from isli.train.checks import CheckedConfig, checked

register_configs()


class ConfigError(ValueError):
    """A config the program cannot run; the message names the bad value and what is allowed."""


def require_arch(cfg: DictConfig) -> None:
    if cfg.get("arch") is None:
        raise ConfigError(
            "no architecture chosen: add +arch=NAME, where NAME is one of "
            + ", ".join(ARCH_CHOICES) + " (e.g. python -m isli.train +arch=tgr)"
        )
    if cfg.arch.name not in ARCH_CHOICES:
        raise ConfigError(f"arch.name={cfg.arch.name!r} is unknown; allowed: {', '.join(ARCH_CHOICES)}")


def checked_config(cfg: DictConfig, validate: bool) -> CheckedConfig | IsliConfig:
    """The composed command as the typed IsliConfig, its arch required and, when `validate`, every bound checked
    (isli.train.checks.checked: run_training does not check it again); ValueError names the bad value and what is
    allowed."""
    require_arch(cfg)
    config = typed(to_container(cfg))
    return checked(config) if validate else config


def run_dir_for(cfg: DictConfig) -> Path:
    """The run record folder this config trains into."""
    return Path(cfg.output_root) / "runs" / run_id_for(to_container(cfg))


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def main(cfg: DictConfig) -> None:
    mark_task_started()
    checked_once: list[CheckedConfig | IsliConfig] = []  # the one form of the config from here on
    # a sweep's job checks itself in its own process, so one bad job stops no other
    code = outcome(lambda: checked_once.append(checked_config(cfg, HydraConfig.get().mode != RunMode.MULTIRUN)))
    if code:  # before the training libraries load: a rejected config costs what composing it did
        sys.exit(code)
    overrides = task_overrides()
    job_dir = point_to_run(run_dir_for(cfg), overrides)
    if HydraConfig.get().mode == RunMode.MULTIRUN:
        code = outcome(lambda: run_in_fresh_process(to_container(cfg), "isli.train", overrides,
                                                    job_dir / "job_config.yaml", "isli"))
        if code:  # a stop: the job saved its checkpoint, and no later job starts
            leave(code)
        return
    from isli.train.job import run_training

    code = outcome(lambda: run_training(checked_once[0], overrides=overrides, hydra_dir=str(job_dir)))
    if code:
        leave(code)


def entry() -> None:
    """`python -m isli.train` (isli/train/__main__.py); `--job FILE` is the fresh process of a sweep job."""
    job = job_arguments(sys.argv)
    if job is not None:
        from isli.train.job import run_job_file

        leave(run_job_file(*job))
    exit_with(hydra_exit(main))
