"""Time PPO chunks: the loop train_throughput.py and train_vs_commit.py share. Imports no isli module, so a
child on an earlier commit's tree can use it with that tree's make_train."""
from __future__ import annotations

import time

import jax


def time_chunks(init, chunk, keys, updates: int, repeats: int) -> tuple[float, float]:
    """Compile (the first chunk), then time `repeats` chunks of `updates` updates: (compile s, best chunk s)."""
    start = time.perf_counter()
    runners, _ = chunk(init(keys), updates)
    jax.block_until_ready(runners)
    compile_s = time.perf_counter() - start
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        runners, metrics = chunk(runners, updates)
        jax.block_until_ready(metrics)
        best = min(best, time.perf_counter() - start)
    return compile_s, best
