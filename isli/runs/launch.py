"""The fresh-process launcher of a multirun job, one for training and evaluation alike.

Each job of a multirun runs in a new interpreter, so that jobs on a reused launcher worker share no JAX
state, a crash stays inside its job, the persistent compile cache serves every job, and each job's
thread count can be capped to its share of the cores.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from omegaconf import OmegaConf


def task_overrides() -> str:
    """The command line's overrides of this Hydra job ("" outside Hydra)."""
    from hydra.core.hydra_config import HydraConfig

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


def parallel_jobs() -> int:
    """How many jobs the Hydra launcher runs at once (its n_jobs; -1 = one per core)."""
    from hydra.core.hydra_config import HydraConfig

    launcher = HydraConfig.get().launcher
    n_parallel = int(launcher.get("n_jobs", 1) or 1) if launcher is not None else 1
    return n_parallel if n_parallel > 0 else (os.cpu_count() or 1)


def point_to_run(run_dir: Path, overrides: str) -> Path:
    """Write `run.json` in Hydra's job folder: which run record this job writes (read by the sweep summary)."""
    from hydra.core.hydra_config import HydraConfig

    job_dir = Path(HydraConfig.get().runtime.output_dir)
    job_dir.mkdir(parents=True, exist_ok=True)
    (job_dir / "run.json").write_text(json.dumps({"run_id": run_dir.name, "run_dir": str(run_dir),
                                                  "overrides": overrides}))
    return job_dir


JOB_FLAG = "--job"  # `python -m isli.train --job CONFIG.yaml [OVERRIDES]`, and the same for isli.evaluate


def job_arguments(argv: list[str]) -> tuple[str | None, str] | None:
    """(config path or None when it is missing, overrides text) when `argv` (sys.argv) asks for a fresh-process job,
    else None."""
    if len(argv) < 2 or argv[1] != JOB_FLAG:
        return None
    return (argv[2] if len(argv) > 2 else None), " ".join(argv[3:])


def missing_job_file(module: str, path: str | None) -> bool:
    """True, with one line on stderr, when a fresh-process job names no config file or one that does not exist."""
    if path is None:
        print(f"error: no job config given; usage: python -m {module} {JOB_FLAG} CONFIG.yaml [overrides text]",
              file=sys.stderr)
        return True
    if not Path(path).is_file():
        print(f"error: job config {path} does not exist (a file is needed after {JOB_FLAG})", file=sys.stderr)
        return True
    return False


def run_in_fresh_process(container: dict, module: str, overrides: str, config_path: Path, tag: str) -> int:
    """Write the composed config to `config_path` and run `python -m <module> --job <config_path> <overrides>`.

    A failed job is reported on stderr, not raised: the other jobs go on, and the sweep summary reports
    this one and sets the exit code. Returns the child's exit code. A stop (Ctrl-C, SIGTERM) reaches the whole
    process group, so the child is stopping too: this waits for it to save its checkpoint and end its record,
    then raises the stop, and no later job starts. subprocess.run would kill the child 0.25 s after a Ctrl-C,
    in the middle of its checkpoint, and the child is not signalled again for the same reason.
    """
    config_path.write_text(OmegaConf.to_yaml(OmegaConf.create(container)))
    cmd = [sys.executable, "-m", module, JOB_FLAG, str(config_path), overrides]
    with subprocess.Popen(cmd, env=job_environment(parallel_jobs()), cwd=os.getcwd()) as child:
        try:
            returncode = child.wait()
        except KeyboardInterrupt:
            _wait_through_stops(child)
            raise
    if returncode != 0:
        print(f"[{tag}] job failed (exit {returncode}) with overrides: {overrides}", file=sys.stderr)
    return returncode


def _wait_through_stops(child: subprocess.Popen) -> None:
    """Wait for the child however many more stop signals arrive meanwhile."""
    while True:
        try:
            child.wait()
            return
        except KeyboardInterrupt:
            continue
