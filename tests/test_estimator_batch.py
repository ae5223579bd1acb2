"""isli.estimator.batch: the posterior of whole episodes, cut at each episode's end and held out of view, in the
recursive and the snapshot mode (hand-worked tables)."""
from __future__ import annotations

import numpy as np


def test_posterior_is_cut_at_each_episode_end():
    from isli.estimator.batch import posterior_to_end
    from isli.estimator.metrics import first_stay_above
    from isli.estimator.kde import KDELikelihood

    lik = KDELikelihood.from_table(np.zeros(1), np.array([0.0, 3.0]), np.array([[0.0, 3.0]]), horizon=10)
    prop = np.zeros((1, 10, 3))
    prop[0, :, 0] = 1.0  # agent 0 holds every interaction: evidence for it at every step
    post = posterior_to_end(lik, prop, np.ones_like(prop, bool), np.array([4]), mode="recursive")
    np.testing.assert_allclose(post[0, 4:], np.broadcast_to(post[0, 3], (6, 3)))  # frozen after the end
    assert post[0, 3, 0] > post[0, 0, 0]
    vis = np.ones_like(prop, bool)
    vis[0, :2] = False  # nobody in view for two steps, then agent 0 again
    vis[0, 5:7] = False  # and once more in the middle
    post = posterior_to_end(lik, prop, vis, np.array([10]), mode="recursive")
    np.testing.assert_allclose(post[0, :2], 1 / 3)  # before anyone was seen: chance
    np.testing.assert_allclose(post[0, 5], post[0, 4])  # out of view: the last belief is held
    np.testing.assert_allclose(post.sum(-1), 1.0)
    assert first_stay_above(np.array([[0.5, 0.95, 0.8, 0.91, 0.99]]), 0.9)[0] == 3
    assert first_stay_above(np.array([[0.95, 0.95, 0.8]]), 0.9)[0] == 3  # K: never identified


def test_the_evaluation_posterior_follows_eval_estimator_mode():
    """posterior_to_end in snapshot mode: Bayes' rule on each step's cumulative feature with the fixed prior,
    so each step's posterior is the softmax of that step's evidence alone (the recursion sums them)."""
    from isli.estimator.batch import posterior_to_end
    from isli.estimator.kde import KDELikelihood
    from isli.estimator.posterior import step_evidence

    lik = KDELikelihood.from_table(np.zeros(1), np.array([0.0, 1.0]), np.array([[0.0, 1.0]]), horizon=4)
    props = np.array([[[1.0, 0.0], [0.5, 0.5], [0.75, 0.25], [0.75, 0.25]]])  # (E=1, K=4, N=2)
    vis = np.ones_like(props, bool)
    ev = step_evidence(lik, props[0], vis[0])  # (K, N): the log ratio of each share
    snap = posterior_to_end(lik, props, vis, np.array([3]), mode="snapshot")
    np.testing.assert_allclose(snap[0, :3], np.exp(ev[:3]) / np.exp(ev[:3]).sum(-1, keepdims=True))
    np.testing.assert_allclose(snap[0, 3], snap[0, 2])  # held after the end
    rec = posterior_to_end(lik, props, vis, np.array([3]), mode="recursive")
    cum = ev[:3].cumsum(0)
    np.testing.assert_allclose(rec[0, :3], np.exp(cum) / np.exp(cum).sum(-1, keepdims=True))
