"""Evaluation speed: episodes per second of the TGR prober's zero-shot rollouts, and the time the
paper's full generalization surface (14 N x 12 speeds x 1000 episodes x 5 seeds) would take here.

    python bench/eval_speed.py [--quick] [--preset cpu|smoke|paper] [--seeds 5] [--append bench/RESULTS.md]

What is timed (after one warm-up call, so compiles are counted separately):
* the jitted rollout of isli.evaluate.rollout at a static N: `batch` envs per call (speeds and episodes
  flattened, as `python -m isli.evaluate` runs them), episodes of --steps sim steps (default 2000 =
  100 s, the env's max_steps; a fixed-length scan, so early-ending episodes cost the same), with
  the trained seeds vmapped (--seeds; the paper: 5);
* the host-side estimator (isli.estimator posterior over every step) and scoring per episode;
* the compile of one rollout program (paid once per N).
The network has the preset's widths and its initial parameters: the cost does not depend on the
weights. The extrapolation interpolates the measured per-episode cost linearly in N between the
measured sizes (6, 15, 19; --quick: 15 only, scaled by N for the others: a lower bound).
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

PAPER = {"num_n": 14, "ns": list(range(6, 20)), "speeds": 12, "episodes": 1000, "seeds": 5}


def build(preset: str, seeds: int, n: int, steps: int):
    import jax
    import jax.numpy as jnp
    from hydra import compose, initialize_config_dir

    from isli import env as isli_env
    from isli.config import register_configs, to_container
    from isli.config import typed
    from isli.train.setup import make_setup
    from isli.probers.policy import learned_policy

    register_configs()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=["+arch=tgr", f"preset={preset}", "logger=none"])
    cfg = typed(to_container(cfg))
    setup = make_setup(cfg)
    envp = isli_env.make_params({**dict(cfg.env), "num_agents": n, "max_steps": steps})
    obs, _ = jax.vmap(isli_env.reset, in_axes=(0, None))(jax.random.split(jax.random.PRNGKey(0), 2), envp)
    seq = jax.tree_util.tree_map(lambda x: x[None], obs)
    carry = setup.net.initialize_carry(2)
    keys = jax.random.split(jax.random.PRNGKey(1), seeds)
    params = jax.jit(jax.vmap(lambda k: setup.net.init(k, carry, seq, jnp.ones((1, 2), bool))))(keys)
    return learned_policy(setup.net, envp), params, envp, cfg


def time_rollout(preset, seeds, n, steps, batch, calls):
    """(compile s, seconds per call, episodes per call) of the learned rollout at N = n."""
    import jax
    import jax.numpy as jnp

    from isli.probers.program import compiled_rollout
    from isli.evaluate.rollout import episode_keys

    policy, params, envp, _ = build(preset, seeds, n, steps)
    fn = compiled_rollout(policy, steps, 1, 0, True, False)
    v = jnp.asarray(np.tile(np.linspace(0.23, 0.5, 12), batch)[:batch], jnp.float32)
    t0 = time.perf_counter()
    jax.block_until_ready(fn(params, envp, v, episode_keys(jax.random.PRNGKey(0), np.arange(batch)), jnp.int32(-1)))
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    for c in range(calls):
        keys = episode_keys(jax.random.PRNGKey(1 + c), np.arange(batch))
        out = jax.block_until_ready(fn(params, envp, v, keys, jnp.int32(-1)))
    per_call = (time.perf_counter() - t0) / calls
    return compile_s, per_call, batch * seeds, out, envp


def time_scoring(out, envp, repeats=2):
    """Seconds per episode of the estimator (posterior over every step) and the episode rows."""
    from isli.estimator.batch import posterior_to_end
    from isli.estimator.metrics import first_stay_above
    from isli.estimator.features import dataset_from_episodes
    from isli.estimator.kde import fit_likelihood
    from isli.estimator.posterior import identify

    counts = np.asarray(out.counts[0]).astype(np.float64)  # (B, K, N)
    total = counts.sum(-1, keepdims=True)
    prop = np.where(total > 0, counts / np.maximum(total, 1), 0.0)
    # a likelihood from synthetic shares (the untrained prober rarely interacts): the cost is the same
    rng = np.random.default_rng(0)
    fake = rng.dirichlet(np.ones(prop.shape[-1]), size=(8, 64))
    lik = fit_likelihood(dataset_from_episodes(fake, rng.integers(0, prop.shape[-1], 8), horizon=prop.shape[1], feature="raw"))
    vis = np.asarray(out.visible[0])
    lengths = np.asarray(out.length[0])
    leader = np.asarray(out.leader[0])
    t0 = time.perf_counter()
    for _ in range(repeats):
        post = posterior_to_end(lik, prop, vis, lengths, mode="recursive")
        identify(post)
        first_stay_above(post[np.arange(len(leader)), :, leader], 0.9)
    return (time.perf_counter() - t0) / (repeats * prop.shape[0])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="N = 15 only, 200-step episodes, one timed call")
    parser.add_argument("--preset", default="cpu", help="network widths of this preset (default cpu)")
    parser.add_argument("--seeds", type=int, default=5, help="trained seeds vmapped per call (paper: 5)")
    parser.add_argument("--batch", type=int, default=64, help="envs per call (isli.evaluate.cli's eval.batch_size)")
    parser.add_argument("--steps", type=int, default=None, help="sim steps per episode (default 2000; quick 200)")
    parser.add_argument("--append", help="append the results as a markdown section to this file")
    args = parser.parse_args(argv)
    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    import jax

    steps = args.steps or (200 if args.quick else 2000)
    sizes = [15] if args.quick else [6, 15, 19]
    calls = 1 if args.quick else 2
    device = jax.devices()[0]
    load = os.getloadavg()[0]
    machine = f"{device.platform.upper()} · {os.cpu_count()}-core {platform.machine()} · load average {load:.1f}"
    rows = {}
    for n in sizes:
        compile_s, per_call, eps, out, envp = time_rollout(args.preset, args.seeds, n, steps, args.batch, calls)
        score_s = time_scoring(out, envp)
        rows[n] = dict(compile_s=compile_s, per_call=per_call, eps=eps, score_s=score_s,
                       ep_per_s=eps / per_call, steps_per_s=eps * steps / per_call)
        print(f"N = {n:2d}: {rows[n]['ep_per_s']:.2f} episodes/s of {steps} steps ({args.seeds} seeds x {args.batch} "
              f"envs per call, {per_call:.1f} s per call) = {rows[n]['steps_per_s']:,.0f} env steps/s; "
              f"estimator {score_s * 1e3:.1f} ms/episode; compile {compile_s:.0f} s", flush=True)
    # extrapolate: per-episode rollout cost (at 2000 steps) interpolated in N, plus scoring, plus compiles
    measured = sorted(rows)
    per_ep = {n: rows[n]["per_call"] / rows[n]["eps"] * (2000 / steps) for n in measured}
    score = {n: rows[n]["score_s"] * (2000 / steps) for n in measured}

    def cost(n, table):
        if len(measured) == 1:
            return table[measured[0]] * n / measured[0]
        return float(np.interp(n, measured, [table[m] for m in measured]))

    episodes_per_n = PAPER["speeds"] * PAPER["episodes"] * PAPER["seeds"]
    rollout_s = sum(cost(n, per_ep) * episodes_per_n for n in PAPER["ns"])
    score_total = sum(cost(n, score) * episodes_per_n for n in PAPER["ns"])
    compile_total = np.mean([rows[n]["compile_s"] for n in measured]) * PAPER["num_n"]
    total = rollout_s + score_total + compile_total
    n15 = rows[15]
    lines = [
        f"- machine: {machine}; network: `{args.preset}` preset TGR (initial weights); "
        f"{args.seeds} seeds vmapped, {args.batch} envs per call",
        f"- N = 15, episodes of {steps} steps ({steps * 0.05:g} s at 20 Hz): **{n15['ep_per_s']:.2f} episodes/s** "
        f"({n15['steps_per_s']:,.0f} env steps/s) for the rollout; the estimator adds "
        f"{n15['score_s'] * 1e3:.1f} ms per episode; one compile per N: {n15['compile_s']:.0f} s",
    ]
    for n in measured:
        if n != 15:
            lines.append(f"- N = {n}: {rows[n]['ep_per_s']:.2f} episodes/s ({rows[n]['steps_per_s']:,.0f} env steps/s)")
    lines.append(
        f"- paper surface (14 N x 12 speeds x 1000 episodes x 5 seeds = {PAPER['num_n'] * episodes_per_n:,} "
        f"episodes of 2000 steps): rollouts {rollout_s / 3600:.1f} h + estimator {score_total / 3600:.1f} h + "
        f"compiles {compile_total / 60:.0f} min = **{total / 3600:.1f} h** on this machine "
        f"({'N = 15 only, scaled linearly in N' if len(measured) == 1 else 'interpolated in N from N = 6, 15, 19'}"
        f"{'; 200-step episodes scaled to 2000' if steps != 2000 else ''})")
    if not args.quick:  # one seed batches fewer envs per call: measured, not scaled
        _, per_call1, eps1, _, _ = time_rollout(args.preset, 1, 15, steps, args.batch, calls)
        one = sum(cost(n, per_ep) / per_ep[15] * per_call1 / eps1 * (2000 / steps) * 12 * 16 for n in PAPER["ns"])
        one += sum(cost(n, score) * 12 * 16 for n in PAPER["ns"]) + compile_total
        lines.append(f"- one seed: {eps1 / per_call1:.2f} episodes/s at N = 15; the default CPU surface "
                     f"(experiments/generalization.yaml: 14 N x 12 speeds x 16 episodes, 1 seed) ≈ {one / 60:.0f} min")
    print("\n".join(lines))
    if args.append:
        with open(args.append, "a") as fh:
            fh.write(f"\n## Evaluation speed (CPU)\n\n`python bench/eval_speed.py{' --quick' if args.quick else ''}` "
                     f"({time.strftime('%Y-%m-%d')})\n\n" + "\n".join(lines) + "\n")
        print(f"appended to {args.append}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
