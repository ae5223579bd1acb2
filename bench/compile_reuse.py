"""What a smoke training compiles when another run of the same shapes compiled before: wall seconds, compile
requests and persistent-cache hits, side by side in one run.

    .venv/bin/python bench/compile_reuse.py

In a fresh cache folder it runs `python -m isli.train +arch=ds preset=smoke` once cold, then the same shapes with
another length, other PPO numbers and other env numbers, a run whose last chunk is short, a run resumed from
its checkpoint, and the cold command again. The learning rate, discount, clip, coefficients, the env's numbers,
the number of updates and a chunk's length are arguments of the compiled programs (isli/train/setup.py,
traced_values; isli/train/ppo.py, train_chunk), and a restored state is the fresh state's program
(isli/runs/checkpoint.py, uncommitted), so every warm variant should be answered from disk: hits = requests.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from machine import machine  # noqa: E402

from isli.runs.jax_cache import cache_use  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BASE = ("+arch=ds", "preset=smoke", "logger=none", "progress=false", "ppo.total_timesteps=256")
RESUMED = "a resume from update 2 of 4 (ppo.total_timesteps=512)"
VARIANTS = {
    "cold": (),
    "another length (ppo.total_timesteps=512)": ("ppo.total_timesteps=512",),
    "other PPO numbers (lr, ent_coef, gamma)": ("ppo.lr=1e-4", "ppo.ent_coef=0.02", "ppo.gamma=0.95"),
    "other env numbers (v_max, r_p, w_mli)": ("env.v_max=0.5", "env.r_p=0.2", "env.w_mli=1.0"),
    "a short last chunk (ppo.total_timesteps=384: chunks of 2 and 1)": ("ppo.total_timesteps=384",),
    RESUMED: ("ppo.total_timesteps=512",),
    "the cold command again": (),
}


def interrupted_at(run: Path, step: int) -> None:
    """The record as a run killed after its checkpoint of `step` leaves it: later checkpoints gone, `interrupted`."""
    from isli.runs.record import RunRecord

    record = RunRecord(run)
    for saved in record.saved_steps():
        if saved > step:
            subprocess.run(["rm", "-rf", str(record.checkpoint_dir / str(saved))], check=True)
    record.update_summary(status="interrupted", updates_done=step)


def timed_run(overrides: tuple, cache: Path, work: Path, resume: bool = False) -> tuple[float, int, int]:
    """(wall s, compile requests, persistent-cache hits) of one training process (with `resume`: of the process
    that resumes the run from its checkpoint of update 2)."""
    stats = work / "stats.jsonl"
    stats.unlink(missing_ok=True)
    env = dict(os.environ, JAX_PLATFORMS="cpu", PYTHONPATH=str(ROOT), ISLI_JAX_CACHE=str(cache),
               ISLI_JAX_CACHE_STATS=str(stats))
    out = work / "outputs"
    command = [sys.executable, "-m", "isli.train", *BASE, *overrides, f"output_root={out}"]
    if resume:  # train all 4 updates, then take the run back to its checkpoint of update 2 as a kill would leave it
        subprocess.run(command, cwd=work, env=env, capture_output=True, text=True, check=True)
        interrupted_at(next((out / "runs").iterdir()), 2)
        stats.unlink(missing_ok=True)
    start = time.perf_counter()
    done = subprocess.run(command, cwd=work, env=env, capture_output=True, text=True)
    took = time.perf_counter() - start
    if done.returncode != 0 or (resume and "resuming" not in done.stdout):
        raise SystemExit(f"{' '.join(overrides) or 'cold'}: exit {done.returncode}: {done.stderr[-2000:]}")
    subprocess.run(["rm", "-rf", str(out)], check=True)  # each variant trains from scratch
    use = cache_use(stats)
    requests, hits = use.requests, use.hits
    return took, requests, hits


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        results = {name: timed_run(overrides, work / "cache", work, resume=name == RESUMED)
                   for name, overrides in VARIANTS.items()}
    cold = results["cold"][0]
    print(f"# {machine()}")
    print("| smoke training (+arch=ds preset=smoke) | wall s | / cold | compile requests | answered from disk |")
    print("|---|---|---|---|---|")
    for name, (took, requests, hits) in results.items():
        print(f"| {name} | {took:.1f} | {took / cold:.2f} | {requests} | {hits} |")


if __name__ == "__main__":
    main()
