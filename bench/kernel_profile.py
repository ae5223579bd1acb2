"""Where XLA:CPU spends one jitted encoder forward + backward: kernel times from a profiler trace, named by
the source operation each kernel came from.

    .venv/bin/python bench/kernel_profile.py [--arch tgr] [--T 64] [--B 16] [--N 15] [--top 20]
    .venv/bin/python bench/kernel_profile.py --env [--T 5] [--B 4096] [--N 15] [--top 20]

The shape defaults to one PPO minibatch of the default training preset (64 steps x 16 envs, N = 15, the cpu
widths). The loss is sum(tanh(g)), so the backward pass is that of every encoder parameter. Kernel times are
summed over XLA's worker threads (so they may exceed the wall time) and averaged over `--calls` calls; each
kernel is named by the jax operation its HLO metadata records (op_name), which says which module and which
pass (jvp: forward, transpose(jvp): backward) it belongs to.
--env profiles the env instead: T auto-reset steps of B vmapped envs (bench/env_throughput.py's rollout, the
default contact model set C and force path), the issue's B = 4096 at N = 15 unless told otherwise.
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
from tests.graphs import random_graph  # noqa: E402

_INSTR = re.compile(r"^\s*%?([\w.\-]+) = .*?op_name=\"([^\"]+)\"", re.M)
_SHAPE = re.compile(r"^\s*%?([\w.\-]+) = (\(?[a-z]+\d*\[[\d,]*\])", re.M)
_CONTAINERS = ("while", "conditional", "call")  # their trace events span the kernels nested in them
_HOST = ("$", "ThunkExecutor", "Pjit", "SlinkyThreadPool")


def kernel_sources(hlo_text: str) -> dict[str, str]:
    """HLO instruction name -> the jax op_name it was lowered from (without the jit(...) prefix)."""
    return {name: re.sub(r"^jit\([^)]*\)/", "", op) for name, op in _INSTR.findall(hlo_text)}


def kernel_shapes(hlo_text: str) -> dict[str, str]:
    """HLO instruction name -> its (first) output shape, e.g. f32[4096,105]: in the env's loops, whose op_names
    are all `closed_call`, the shape says which array a kernel works on (pairs, agents, graph)."""
    return {name: shape.lstrip("(") for name, shape in _SHAPE.findall(hlo_text)}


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


def env_rollout(T: int, B: int, N: int):
    """(jitted rollout, (state, key)): bench/env_throughput.py's auto-reset rollout of T steps x B envs at N."""
    from env_throughput import jax_rollout_fn
    from isli.env import make_params, reset

    params = make_params({"num_agents": N})
    _, state = jax.jit(jax.vmap(reset, in_axes=(0, None)))(jax.random.split(jax.random.PRNGKey(0), B), params)
    return jax_rollout_fn(params, B, T), (state, jax.random.PRNGKey(1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--arch", default="tgr")
    ap.add_argument("--T", type=int, help="steps (default: 64 for an encoder, 5 with --env)")
    ap.add_argument("--B", type=int, help="envs (default: 16 for an encoder, 4096 with --env)")
    ap.add_argument("--N", type=int, default=15)
    ap.add_argument("--calls", type=int, default=5)
    ap.add_argument("--top", type=int, default=20)
    ap.add_argument("--env", action="store_true", help="profile the env rollout instead of an encoder")
    args = ap.parse_args()
    if args.env:
        T, B = args.T or 5, args.B or 4096
        fn, fn_args = env_rollout(T, B, args.N)
        what = f"env, {T} auto-reset steps x B = {B} envs at N = {args.N}"
    else:
        args.T, args.B = args.T or 64, args.B or 16
        enc, params, obs = encoder_minibatch(args.arch, args.T, args.B, args.N)
        fn = jax.jit(jax.value_and_grad(lambda p: jnp.sum(jnp.tanh(enc.apply(p, obs)))))
        fn_args, what = (params,), f"{args.arch} forward + backward, obs ({args.T}, {args.B}) at N = {args.N}"
    hlo = fn.lower(*fn_args).compile().as_text()
    sources, shapes = kernel_sources(hlo), kernel_shapes(hlo)
    jax.block_until_ready(fn(*fn_args))
    walls = []
    for _ in range(args.calls):
        start = time.perf_counter()
        jax.block_until_ready(fn(*fn_args))
        walls.append(time.perf_counter() - start)
    kernels = trace_kernels(fn, fn_args, args.calls)
    if args.env:
        kernels = {k: v for k, v in kernels.items() if not k.startswith(_CONTAINERS) and not k.startswith("Common")}
    print(f"machine: {machine()}; jax {jax.__version__}")
    print(f"{what}: wall {1e3 * np.median(walls):.1f} ms per call (median of {args.calls}); kernels "
          f"{1e-3 * sum(kernels.values()):.1f} ms summed over threads, {len(kernels)} distinct")
    print("| ms | kernel | output | from |\n|---:|---|---|---|")
    for name, us in sorted(kernels.items(), key=lambda kv: -kv[1])[: args.top]:
        print(f"| {1e-3 * us:.2f} | {name} | {shapes.get(name, '?')} | {sources.get(name, '?')} |")
    if args.env:
        by_shape: collections.Counter = collections.Counter()
        for name, us in kernels.items():
            by_shape[shapes.get(name, "?")] += us
        print("\nby output shape (ms, share of the kernels):")
        for shape, us in by_shape.most_common(args.top):
            print(f"  {shape:<24} {1e-3 * us:8.2f}  {100 * us / sum(kernels.values()):5.1f}%")


if __name__ == "__main__":
    main()
