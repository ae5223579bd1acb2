"""Where does the KDE estimator lose what the learned prober's interactions say? Its variants, measured.

The shipped prober's interaction counts name the leader (argmax q) far more often than the evaluation's
Bayesian KDE estimator does. This rolls the prober out (greedy, set C, 100 s episodes) on three disjoint
key streams: calibration episodes at N = 6, 10, 15, 19 (the evaluation's fit sizes) to fit the likelihood,
validation episodes at N = 19 to fit a temperature, and test episodes at N = 19 to score. Per variant:
final-posterior accuracy, ECE (10 bins) and mean confidence on the test episodes, beside argmax q.

Variants: the posterior (the paper's recursion, where each step's likelihood multiplies in, or the
snapshot, Bayes' rule on the current cumulative feature), the feature (scaled, raw), and a temperature
fitted on the validation episodes (temperature scales the evidence, so it moves confidence, never the
argmax).

    .venv/bin/python bench/kde_learned.py [--run trained/runs/tgr-a81e9c31f3] [--fit 32] [--test 200]
"""
from __future__ import annotations

import argparse
import os
import platform

import jax
import numpy as np

from isli import env as isli_env
from isli.estimator.features import dataset_from_episodes
from isli.estimator.kde import fit_likelihood
from isli.estimator.metrics import expected_calibration_error
from isli.estimator.posterior import fit_temperature, posterior_batch
from isli.evaluate.rollout import evaluate_policy
from isli.evaluate.schema import EstimatorConfig
from isli.evaluate.source import load_source
from isli.probers.registry import make_policy
from isli.runs.record import RunRecord

FIT_NS = tuple(EstimatorConfig().fit_num_agents)  # the evaluation's calibration sizes
TEST_N = 19  # the paper's zero-shot test size


def rollouts(source, n: int, episodes: int, key: int):
    """(proportions (E, K, N), visible, leader (E,), length (E,), counts at the last step (E, N)) of `episodes`
    greedy episodes at N = n, v 0.3."""
    env_params = isli_env.make_params(dict(source.container["env"], num_agents=n, max_steps=2000))
    policy = make_policy("learned", env_params, net=source.net, greedy=True)
    params = jax.tree_util.tree_map(lambda x: x[:1], source.params)  # the first trained seed
    ro = evaluate_policy(policy, params, env_params, [0.3], episodes, jax.random.PRNGKey(key), batch_size=64)
    length = ro.length[0, 0].astype(int)
    last = np.clip(length, 1, None) - 1
    counts = ro.counts[0, 0][np.arange(episodes), last]
    return ro.proportions[0, 0], ro.visible[0, 0], ro.leader[0, 0], length, counts


def trimmed(part):
    """The episodes of `rollouts` as lists of (K_e, N), each cut at its own end (as the evaluation fits)."""
    prop, vis, lead, length, _ = part
    return ([prop[e, :max(length[e], 1)] for e in range(len(prop))],
            [vis[e, :max(length[e], 1)] for e in range(len(prop))], list(lead))


def held(post, length):
    """Each episode's posterior at its own last step (E, N)."""
    return post[np.arange(len(post)), np.clip(length, 1, post.shape[1]) - 1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--run", default="trained/runs/tgr-a81e9c31f3")
    ap.add_argument("--fit", type=int, default=32, help="calibration episodes per fit N")
    ap.add_argument("--test", type=int, default=200, help="validation and test episodes at N = 19, each")
    args = ap.parse_args()
    source = load_source(RunRecord(args.run))
    fit = [rollouts(source, n, args.fit, 1000 + n) for n in FIT_NS]
    val = rollouts(source, TEST_N, args.test, 2000)
    test = rollouts(source, TEST_N, args.test, 3000)
    lead, q = test[2], test[4]
    chance = 1 / q.shape[-1]
    print(f"# {platform.processor() or platform.machine()}, load {os.getloadavg()[0]:.2f}; run {source.run_id}; "
          f"greedy prober, set C, 100 s; fit {args.fit} episodes x N {FIT_NS}, validation and test {args.test} at N = {TEST_N}")
    hit_q = (q.argmax(-1) == lead) & (q.max(-1) > 0)
    print(f"argmax q (no estimator): {hit_q.mean():.1%}; chance {chance:.1%}\n")
    print("| feature | posterior | temperature | accuracy | ECE | mean confidence |")
    print("|---|---|---|---|---|---|")
    for feature in ("scaled", "raw"):
        parts = [trimmed(f) for f in fit]
        data = dataset_from_episodes([p for ps, _, _ in parts for p in ps], [ld for _, _, lds in parts for ld in lds],
                                     masks=[m for _, ms, _ in parts for m in ms], horizon=2000, feature=feature,
                                     step_stride=10)
        lik = fit_likelihood(data)
        for mode in ("recursive", "snapshot"):
            val_props, val_masks, val_leaders = trimmed(val)
            temp_fit = fit_temperature(lik, val_props, val_leaders, val_masks, mode=mode)
            for label, temp in (("1 (paper)", 1.0), (f"{temp_fit:.3g} (fitted)", temp_fit)):
                final = held(posterior_batch(lik, test[0], test[1], temperature=temp, mode=mode), test[3])
                conf, correct = final.max(-1), final.argmax(-1) == lead
                ece = expected_calibration_error(conf, correct, 10)
                print(f"| {feature} | {mode} | {label} | {correct.mean():.1%} | {ece:.3f} | {conf.mean():.3f} |")


if __name__ == "__main__":
    main()
