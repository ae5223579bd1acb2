"""The Hydra entry point: `python -m isli.train +arch=tgr [overrides]`, or `-m` for a sweep.

A single run trains in this process. Each job of a multirun trains in a fresh Python process
(`python -m isli.job`), so that jobs on a reused launcher worker share no JAX state, a crash stays
inside its job, and each job's thread count can be capped.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from isli.cli import hydra_exit, leave, mark_task_started, outcome
from isli.config import ARCH_CHOICES, register_configs, to_container
from isli.tracking import run_id_for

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


def task_overrides() -> str:
    try:
        return " ".join(HydraConfig.get().overrides.task)
    except ValueError:
        return ""


def job_environment(n_parallel: int) -> dict:
    """Environment of a multirun child: no GPU preallocation, and a fair share of the CPU threads."""
    env = dict(os.environ)
    env.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")
    if n_parallel > 1:
        threads = max(1, (os.cpu_count() or 1) // n_parallel)
        env["OMP_NUM_THREADS"] = str(threads)
        flags = env.get("XLA_FLAGS", "")
        if "intra_op_parallelism_threads" not in flags:
            env["XLA_FLAGS"] = f"{flags} --xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads={threads}".strip()
    return env


def point_to_run(cfg: DictConfig, overrides: str) -> Path:
    """Write `run.json` in Hydra's job folder: which run record this job trains (read by the sweep summary)."""
    job_dir = Path(HydraConfig.get().runtime.output_dir)
    job_dir.mkdir(parents=True, exist_ok=True)
    run_id = run_id_for(to_container(cfg))
    run_dir = Path(cfg.output_root) / "runs" / run_id
    (job_dir / "run.json").write_text(json.dumps({"run_id": run_id, "run_dir": str(run_dir), "overrides": overrides}))
    return job_dir


def run_in_fresh_process(cfg: DictConfig, overrides: str, job_dir: Path) -> None:
    """Write the composed config into the job folder and train it in a new interpreter."""
    config_path = job_dir / "job_config.yaml"
    config_path.write_text(OmegaConf.to_yaml(OmegaConf.create(to_container(cfg))))
    launcher = HydraConfig.get().launcher
    n_parallel = int(launcher.get("n_jobs", 1) or 1) if launcher is not None else 1
    if n_parallel < 0:
        n_parallel = os.cpu_count() or 1
    cmd = [sys.executable, "-m", "isli.job", str(config_path), overrides]
    result = subprocess.run(cmd, env=job_environment(n_parallel), cwd=os.getcwd())
    if result.returncode != 0:
        # not raised: the other jobs go on, and the sweep summary reports this one and sets the exit code
        print(f"[isli] job failed (exit {result.returncode}) with overrides: {overrides}", file=sys.stderr)


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> None:
    mark_task_started()
    code = outcome(lambda: require_arch(cfg))
    if code:
        sys.exit(code)
    overrides = task_overrides()
    job_dir = point_to_run(cfg, overrides)
    if HydraConfig.get().mode == RunMode.MULTIRUN:
        run_in_fresh_process(cfg, overrides, job_dir)
        return
    from isli.job import run_training

    code = outcome(lambda: run_training(cfg, overrides=overrides, hydra_dir=str(job_dir)))
    if code:
        leave(code)


if __name__ == "__main__":
    sys.exit(hydra_exit(main))
