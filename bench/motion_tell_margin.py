"""How much smaller is the leader's mean nearest-neighbour distance than the best follower's? (the motion chaser's cue)

    .venv/bin/python bench/motion_tell_margin.py [--episodes 32]

On the passive ghost's episodes (set A, v_max 0.3, 100 s), for the first 20, 100 and 2000 steps: how often
the smallest mean NN distance names the leader, and the median ratio of the leader's mean to the
smallest follower mean. A chaser that switches targets only below `switch_ratio` x its target's mean
can never correct a wrong first pick when that ratio is above `switch_ratio`.
"""
from __future__ import annotations

import argparse

import jax
import numpy as np

from isli import env as isli_env
from isli.evaluate.rollout import evaluate_policy
from isli.probers.policy import scripted_policy


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=32)
    args = ap.parse_args()
    for n in (6, 19):
        params = isli_env.make_params({"num_agents": n, "r_p": 0.3, "push_cap": None})
        r = evaluate_policy(scripted_policy("passive", params), None, params, [0.3], args.episodes,
                            jax.random.PRNGKey(7), batch_size=args.episodes, record_observed=True)
        obs, alive, lead = r.observed[0, 0], r.alive[0, 0], r.leader[0, 0]
        d = np.linalg.norm(obs[:, :, :, None] - obs[:, :, None, :], axis=-1) + np.eye(n) * 1e9
        nn = d.min(-1)
        for upto in (20, 100, 2000):
            a = alive[:, :upto]
            m = (nn[:, :upto] * a[..., None]).sum(1) / a.sum(1)[:, None]
            lm = m[np.arange(len(lead)), lead]
            best_follower = np.where(np.arange(n)[None] == lead[:, None], np.inf, m).min(1)
            print(f"N={n} first {upto:>4} steps: tell names the leader in {(m.argmin(1) == lead).mean():.0%}; "
                  f"leader mean NN / best follower's: median {np.median(lm / best_follower):.2f}")


if __name__ == "__main__":
    main()
