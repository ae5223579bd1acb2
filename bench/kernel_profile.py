"""Where XLA:CPU spends one jitted encoder forward + backward: kernel times from a profiler trace, named by
the source operation each kernel came from.

    .venv/bin/python bench/kernel_profile.py [--arch tgr] [--T 64] [--B 16] [--N 15] [--top 20]

The shape defaults to one PPO minibatch of the default training preset (64 steps x 16 envs, N = 15, the cpu
widths). The loss is sum(tanh(g)), so the backward pass is that of every encoder parameter. Kernel times are
summed over XLA's worker threads (so they may exceed the wall time) and averaged over `--calls` calls; each
kernel is named by the jax operation its HLO metadata records (op_name), which says which module and which
pass (jvp: forward, transpose(jvp): backward) it belongs to.
"""
from __future__ import annotations

import argparse
import collections
import gzip
import json
import os
import re
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("JAX_PLATFORMS", "cpu")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from machine import machine  # noqa: E402

from omegaconf import OmegaConf  # noqa: E402

from isli import CONF_DIR  # noqa: E402
from isli.models.encoders import get_encoder  # noqa: E402
from isli.models.synthetic import random_graph  # noqa: E402

_INSTR = re.compile(r"^\s*%?([\w.\-]+) = .*?op_name=\"([^\"]+)\"", re.M)
_HOST = ("$", "ThunkExecutor", "Pjit", "SlinkyThreadPool")


def kernel_sources(hlo_text: str) -> dict[str, str]:
    """HLO instruction name -> the jax op_name it was lowered from (without the jit(...) prefix)."""
    return {name: re.sub(r"^jit\([^)]*\)/", "", op) for name, op in _INSTR.findall(hlo_text)}


def encoder_minibatch(arch: str, T: int = 64, B: int = 16, N: int = 15):
    """(encoder, params, obs): `arch` at the cpu preset's widths on random graphs of shape (T, B) at N; the
    defaults are one PPO minibatch of the default training preset."""
    model = OmegaConf.load(Path(CONF_DIR) / "preset" / "cpu.yaml").model
    enc = get_encoder(arch)(model.d_model, model.hidden, model.gat_heads, model.t2v_dim)
    obs = jax.tree.map(jnp.asarray, random_graph(0, (T, B), N))
    return enc, enc.init(jax.random.PRNGKey(0), obs), obs


def trace_kernels(fn, args, calls: int) -> dict[str, float]:
    """Kernel name -> mean microseconds per call, from a jax.profiler trace of `calls` calls."""
    with tempfile.TemporaryDirectory() as tmp:
        with jax.profiler.trace(tmp, create_perfetto_trace=True):
            for _ in range(calls):
                jax.block_until_ready(fn(*args))
        trace = json.load(gzip.open(next(Path(tmp).rglob("*.json.gz"))))
    total: collections.Counter = collections.Counter()
    for ev in trace["traceEvents"]:
        if ev.get("ph") == "X" and not ev["name"].startswith(_HOST):
            total[ev["name"]] += ev["dur"] / calls
    return dict(total)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--arch", default="tgr")
    ap.add_argument("--T", type=int, default=64)
    ap.add_argument("--B", type=int, default=16)
    ap.add_argument("--N", type=int, default=15)
    ap.add_argument("--calls", type=int, default=5)
    ap.add_argument("--top", type=int, default=20)
    args = ap.parse_args()
    enc, params, obs = encoder_minibatch(args.arch, args.T, args.B, args.N)
    fn = jax.jit(jax.value_and_grad(lambda p: jnp.sum(jnp.tanh(enc.apply(p, obs)))))
    sources = kernel_sources(fn.lower(params).compile().as_text())
    jax.block_until_ready(fn(params))
    walls = []
    for _ in range(args.calls):
        start = time.perf_counter()
        jax.block_until_ready(fn(params))
        walls.append(time.perf_counter() - start)
    kernels = trace_kernels(fn, (params,), args.calls)
    print(f"machine: {machine()}; jax {jax.__version__}")
    print(f"{args.arch}, obs ({args.T}, {args.B}) at N = {args.N}: wall {1e3 * np.median(walls):.1f} ms per "
          f"forward + backward (median of {args.calls}); kernels {1e-3 * sum(kernels.values()):.1f} ms summed "
          f"over threads, {len(kernels)} distinct")
    print("| ms | kernel | from |\n|---:|---|---|")
    for name, us in sorted(kernels.items(), key=lambda kv: -kv[1])[: args.top]:
        print(f"| {1e-3 * us:.2f} | {name} | {sources.get(name, '?')} |")


if __name__ == "__main__":
    main()
