"""Does the paper's reward pay for touching the leader? A trained run's return beside the oracles' returns.

The trained actor of a run that does not learn to identify might be stuck (exploration or optimisation), or it
might be doing what the reward asks. This rolls out, in the run's own env (its reward, its 100 s episodes), the
trained actor (argmax and sampled), the intercepting, station-keeping and pursuing oracles, the passive follower
and a random prober on the same episode keys, and prints per prober: the mean episode return (eq.
reward_total) with its t 95% interval, the leader's share of the prober's interactions, the share of steps
with an interaction, and argmax q against the true leader (ties split evenly, isli.estimator.metrics) beside chance 1/N. If an oracle that names the
leader also earns more, the actor is stuck below what its own reward offers; if it earns less, the reward
itself pays for staying out of contact.

    .venv/bin/python bench/return_by_prober.py --run trained/paper_law/runs/tgr-3b1da70046 [--n 15] [--envs 32]
        [--checkpoint last] [--seed-index 0]
"""
from __future__ import annotations

import argparse

import jax
import numpy as np

from isli import env as isli_env
from isli.estimator.metrics import argmax_correct, leader_share, t_interval
from isli.evaluate.rollout import evaluate_policy
from isli.evaluate.source import load_source
from isli.probers.registry import make_policy
from isli.runs.record import RunRecord
from machine import machine

PROBERS = ("greedy", "sampled", "oracle_intercept", "oracle_station", "oracle_pursuit", "passive", "random")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--run", required=True, help="a training run's folder")
    parser.add_argument("--checkpoint", default="last", help="eval.checkpoint's forms: last, an update, a criterion")
    parser.add_argument("--seed-index", type=int, default=0, help="which trained seed of the run's checkpoint")
    parser.add_argument("--n", type=int, default=15, help="swarm size N")
    parser.add_argument("--v-max", type=float, default=0.3, help="agent speed v_max, m/s")
    parser.add_argument("--envs", type=int, default=32, help="episodes per prober (the same keys for each)")
    args = parser.parse_args()
    source = load_source(RunRecord(args.run), checkpoint=args.checkpoint)
    env_params = isli_env.make_params(dict(source.container["env"], num_agents=args.n))
    params = jax.tree_util.tree_map(lambda x: x[args.seed_index:args.seed_index + 1], source.params)
    print(f"# {machine()}; run {source.run_id} "
          f"(seed index {args.seed_index}, checkpoint {args.checkpoint}); N = {args.n}, v_max {args.v_max}, "
          f"{args.envs} episodes of {env_params.max_steps} steps per prober; chance {1 / args.n:.1%}")
    print("| prober | return (mean ± t95) | leader share | steps in contact | argmax q = leader |")
    print("|---|---|---|---|---|")
    key = jax.random.PRNGKey(7)
    for name in PROBERS:
        learned = name in ("greedy", "sampled")
        policy = make_policy("learned" if learned else name, env_params, net=source.net if learned else None,
                             greedy=name == "greedy")
        out = evaluate_policy(policy, params if learned else None, env_params, [args.v_max], args.envs, key,
                              batch_size=args.envs)
        counts = out.counts[0, 0]  # (E, K, N) cumulative interactions
        final, lead = counts[:, -1].astype(np.float64), out.leader[0, 0]
        touching = (np.diff(counts.sum(-1), axis=-1, prepend=0) > 0).mean()
        returns = out.returns[0, 0].astype(np.float64)
        low, high = t_interval(returns)
        print(f"| {name} | {returns.mean():,.0f} ± {(high - low) / 2:,.0f} | {leader_share(final, lead).mean():.3f} | "
              f"{touching:.1%} | {argmax_correct(final, lead).mean():.1%} |")


if __name__ == "__main__":
    main()
