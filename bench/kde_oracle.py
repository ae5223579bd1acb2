"""The Bayesian KDE estimator on the station-keeping oracle's interactions, its likelihood fitted at the
tested N alone (set C, N = 19, v_max 0.3): does the estimator keep what the counts say?

    .venv/bin/python bench/kde_oracle.py [--episodes 32]

Prints the final-posterior accuracy beside argmax q on held-out episodes (the fit and test keys differ).
The evaluation's default fits one likelihood over N = 6, 10, 15, 19 pooled (isli/evaluate/schema.py
`estimator.fit_num_agents`); compare its oracle bound in a `python -m isli.evaluate` summary.
"""
from __future__ import annotations

import argparse

import jax

from isli import env as isli_env
from isli.estimator.batch import posterior_to_end
from isli.estimator.features import dataset_from_episodes
from isli.estimator.kde import fit_likelihood
from isli.evaluate.rollout import evaluate_policy
from isli.probers.policy import scripted_policy


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=32)
    args = ap.parse_args()
    e = args.episodes
    params = isli_env.make_params({"num_agents": 19})
    policy = scripted_policy("oracle_station", params)
    fit = evaluate_policy(policy, None, params, [0.3], e, jax.random.PRNGKey(100), batch_size=e)
    test = evaluate_policy(policy, None, params, [0.3], e, jax.random.PRNGKey(200), batch_size=e)
    data = dataset_from_episodes(fit.proportions[0, 0], fit.leader[0, 0], fit.visible[0, 0], feature="scaled",
                                 step_stride=10)
    post = posterior_to_end(fit_likelihood(data), test.proportions[0, 0], test.visible[0, 0], test.length[0, 0], mode="recursive")
    lead, q = test.leader[0, 0], test.counts[0, 0, :, -1]
    print(f"set C, N = 19, {e} fit + {e} test episodes: KDE (fitted at N = 19) "
          f"{(post[:, -1].argmax(-1) == lead).mean():.1%}, argmax q {(q.argmax(-1) == lead).mean():.1%}")


if __name__ == "__main__":
    main()
