"""What 2 parallel jobs gain over running them one after the other, through the real multirun.

    .venv/bin/python bench/parallel_jobs.py [--steps 65536] [--arch ds]

Runs the same two-job sweep (seed=0,1) twice into fresh folders, with the basic (sequential) launcher
and with `hydra/launcher=parallel` (joblib, 2 jobs, each a fresh process with cores/2 XLA threads),
with the compilation cache off so that both pay the same compile cost. Prints both wall times and
the speed-up.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def sweep(launcher: list[str], steps: int, arch: str) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, JAX_PLATFORMS="cpu", ISLI_JAX_CACHE="off", WANDB_MODE="disabled")
        cmd = [sys.executable, "-m", "isli.train", "-m", f"+arch={arch}", "seed=0,1", "logger=none",
               "progress=false", f"ppo.total_timesteps={steps}", f"output_root={tmp}", *launcher]
        start = time.perf_counter()
        result = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
        elapsed = time.perf_counter() - start
        if result.returncode != 0:
            raise SystemExit(f"sweep failed:\n{result.stderr[-3000:]}")
        return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=65536, help="env steps per job (cpu preset sizes)")
    parser.add_argument("--arch", default="ds")
    args = parser.parse_args()
    print(f"# 2 jobs of {args.steps:,} steps, arch {args.arch}, cpu preset, {os.cpu_count()} cores")
    sequential = sweep([], args.steps, args.arch)
    print(f"sequential (basic launcher):      {sequential:7.1f} s", flush=True)
    parallel = sweep(["hydra/launcher=parallel"], args.steps, args.arch)
    print(f"parallel (joblib, 2 jobs):        {parallel:7.1f} s", flush=True)
    print(f"speed-up of 2 parallel jobs: {sequential / parallel:.2f}x")


if __name__ == "__main__":
    main()
