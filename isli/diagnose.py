"""How often can a prober touch the swarm, and its leader? A diagnostic of the env's open parameters.

    python -m isli.diagnose [--episodes 64] [--out results/contact.csv]

The estimator can only name the leader from interactions, so before blaming the learner this
measures what hand-written probers achieve in the same env (no learning involved): the fraction
of episodes with any interaction, the interaction steps per episode, the time of the first touch,
the leader's share of the interactions (chance = 1/N), and how often the most-touched agent is the
leader. Each row is one (N, episode length, prober spawn bearing spread, prober).
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import jax
import numpy as np
import pandas as pd

from isli import env as isli_env
from isli.baselines import make_policy
from isli.rollout import evaluate_policy

PROBERS = ("motion_chaser", "scripted_sweep", "random")
# (N, max_steps, prober_bearing_spread): the cpu preset's episodes with the prober anywhere (pi) and
# ahead of the flock (the default, pi/4), then the default's full-length episodes at N = 6 and 15.
CASES = ((6, 400, math.pi), (6, 400, math.pi / 4), (6, 2000, math.pi / 4), (15, 2000, math.pi / 4))


def contact_row(name: str, params, episodes: int, seed: int = 1) -> dict:
    """Contact statistics of prober `name` over `episodes` episodes at v_max 0.3."""
    r = evaluate_policy(make_policy(name, params), None, params, [0.3], episodes, jax.random.PRNGKey(seed),
                        batch_size=episodes)
    q = r.counts[..., -1, :].astype(float).reshape(-1, params.num_agents)  # final cumulative counts (E, N)
    lead = r.leader.reshape(-1)
    total = q.sum(-1)
    touched = total > 0
    share = np.where(touched, q[np.arange(len(lead)), lead] / np.maximum(total, 1), 0.0)
    first = (r.counts.reshape(len(lead), -1, params.num_agents).sum(-1) > 0).argmax(-1) * float(params.dt)
    return {"prober": name, "episodes": len(lead), "touched_fraction": touched.mean(),
            "interaction_steps": total.mean(), "median_first_touch_s": float(np.median(first[touched])) if touched.any()
            else math.nan, "leader_share": share.mean(), "chance": 1.0 / params.num_agents,
            "most_touched_is_leader": ((q.argmax(-1) == lead) & touched).mean(), "mean_return": float(r.returns.mean()),
            "mean_length_s": float(r.length.mean()) * float(params.dt)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m isli.diagnose", description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=64, help="episodes per row (default 64)")
    parser.add_argument("--out", default="results/contact.csv", help="the CSV to write")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    rows = []
    for n, steps, spread in CASES:
        params = isli_env.make_params({"num_agents": n, "max_steps": steps, "prober_bearing_spread": spread})
        for name in PROBERS:
            row = {"num_agents": n, "max_steps": steps, "prober_bearing_spread": round(spread, 4),
                   **contact_row(name, params, args.episodes)}
            rows.append(row)
            print(" ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()), flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(rows).to_csv(out, index=False)
    print(f"[diagnose] wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
