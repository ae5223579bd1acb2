"""Shared builders of the estimator tests (tests/test_estimator_*.py): synthetic episodes, likelihoods fitted on
them, a likelihood table worked out by hand and a small dataset.

Synthetic episodes: at each step the prober interacts (prob p_int) with one agent drawn with weight leader_weight
for the leader and 1 for a follower. leader_weight = 1 is uninformative.
"""
import numpy as np
import pytest

from isli.estimator import features
from isli.estimator import kde


def synth(rng, E, K, N, leader_weight, p_int=0.3):
    leaders = rng.integers(N, size=E)
    w = np.ones((E, N))
    w[np.arange(E), leaders] = leader_weight
    c = np.cumsum(w / w.sum(1, keepdims=True), axis=1)
    idx = (rng.random((E, K))[..., None] > c[:, None, :]).sum(-1)
    hit = rng.random((E, K)) < p_int
    counts = np.zeros((E, K, N))
    ee, kk = np.nonzero(hit)
    counts[ee, kk, idx[ee, kk]] = 1.0
    q = np.cumsum(counts, axis=1)
    tot = q.sum(-1, keepdims=True)
    return np.where(tot > 0, q / np.where(tot > 0, tot, 1.0), 0.0), leaders


def fit_synthetic(leader_weight, seed):
    """Train on mixed swarm sizes (N = 5 and 7, as a list); return the likelihood."""
    rng = np.random.default_rng(seed)
    eps, leaders = [], []
    for N in (5, 7):
        R, L = synth(rng, 40, 200, N, leader_weight)
        eps += list(R)
        leaders += list(L)
    ds = features.dataset_from_episodes(eps, np.array(leaders), step_stride=2, feature="raw")
    return kde.fit_likelihood(ds, time_bins=16, grid_size=48, max_points=2000, seed=seed)


@pytest.fixture(scope="session")
def informative():
    return fit_synthetic(3.0, seed=0)


@pytest.fixture(scope="session")
def uninformative():
    return fit_synthetic(1.0, seed=1)


def hand_table():
    """log ratio 0.5, 1, 3 at features 0, 1, 2, constant in time."""
    return kde.KDELikelihood.from_table([0.0, 1.0], [0.0, 1.0, 2.0],
                                        np.log([[0.5, 1.0, 3.0], [0.5, 1.0, 3.0]]), horizon=10,
                                        feature_name="scaled")


def dataset_of(is_leader):
    """A dataset of len(is_leader) rows whose leader labels are `is_leader`."""
    n = len(is_leader)
    return features.InteractionDataset(step=np.arange(n), time=np.linspace(0, 1, n), proportion=np.full(n, .5),
                                  feature=np.linspace(0, 2, n), is_leader=np.array(is_leader, bool),
                                  episode=np.zeros(n, int), num_visible=np.full(n, 2), horizon=n)
