"""isli.estimator.kde: the fitted log-likelihood-ratio table (shape, floor, lookup, support, boundary)."""
import numpy as np
import pytest

from estimator_fixtures import dataset_of, synth, informative  # noqa: F401 (pytest fixtures among them)
from isli.estimator import features
from isli.estimator import kde


def test_table_shape_sign_floor_and_lookup(informative, tmp_path):
    lk = informative
    assert lk.log_ratio_table.shape == (16, 48) and np.all(np.isfinite(lk.log_ratio_table))
    # late in the episode: an over-interacted agent (x = 2) looks like the leader, an ignored one not
    assert lk.log_ratio(1.0, 2.0) > 0 > lk.log_ratio(1.0, 0.2)
    # lookup hits the nodes exactly and clamps outside the grid
    t, x = lk.time_grid[5], lk.feature_grid[7]
    assert lk.log_ratio(t, x) == pytest.approx(lk.log_ratio_table[5, 7], abs=1e-12)
    assert lk.log_ratio(2.0, 1e6) == pytest.approx(lk.log_ratio_table[-1, -1], abs=1e-12)
    assert lk.log_ratio(-1.0, -5.0) == pytest.approx(lk.log_ratio_table[0, 0], abs=1e-12)
    # floor: each conditional density >= epsilon * uniform, so the log densities are bounded below
    floor = np.log(lk.epsilon / (lk.feature_grid[-1] - lk.feature_grid[0]))
    assert lk.log_leader.min() >= floor - 1e-9 and lk.log_follower.min() >= floor - 1e-9
    # columns of the (unfloored part of the) conditional density integrate to 1 over the feature
    dens = np.exp(lk.log_follower)
    np.testing.assert_allclose(np.trapezoid(dens, lk.feature_grid, axis=1), 1.0, rtol=1e-6)
    # npz round trip
    lk.save(tmp_path / "lk.npz")
    lk2 = kde.KDELikelihood.load(tmp_path / "lk.npz")
    np.testing.assert_array_equal(lk2.log_ratio_table, lk.log_ratio_table)
    assert (lk2.horizon, lk2.feature_name, lk2.epsilon) == (lk.horizon, lk.feature_name, lk.epsilon)
    np.testing.assert_array_equal(lk2.log_ratio([0.3, 0.9], [1.2, 3.4]), lk.log_ratio([0.3, 0.9], [1.2, 3.4]))


def test_unsupported_cells_take_the_nearest_supported_ratio(informative):
    table = np.array([[1.0, 2.0, 3.0, 4.0, 5.0]])
    sup = np.array([[False, True, False, True, False]])
    np.testing.assert_array_equal(kde._fill_unsupported(table, sup), [[2.0, 2.0, 2.0, 4.0, 4.0]])
    lk = informative
    diff = lk.log_leader - lk.log_follower
    assert lk.supported.all(axis=1).sum() < lk.supported.shape[0]  # some late rows lack support
    np.testing.assert_array_equal(lk.log_ratio_table[lk.supported], diff[lk.supported])
    for i in range(lk.supported.shape[0]):  # unsupported cells copy a supported cell of their row
        assert set(lk.log_ratio_table[i, ~lk.supported[i]]) <= set(diff[i, lk.supported[i]])
    # late in the episode, an agent with every interaction is still leader-like (the floors alone
    # would give a log ratio of ~0 there)
    assert not lk.supported[-1, -1] and abs(diff[-1, -1]) < 0.1
    assert lk.log_ratio(1.0, 1.0) > 0.5


@pytest.mark.parametrize("time_bins", [1, 8])
def test_feature_boundary_at_zero_is_reflected(time_bins):
    # features uniform on [0, 1] in both classes: with reflection at 0 the density at x = 0 is about
    # the density in the middle; a plain Gaussian KDE would lose about half of it across the boundary
    rng = np.random.default_rng(8)
    n = 3000
    ds = features.InteractionDataset(step=np.arange(n), time=rng.random(n), proportion=np.zeros(n),
                                feature=rng.random(n), is_leader=np.arange(n) % 3 == 0,
                                episode=np.zeros(n, int), num_visible=np.full(n, 3), horizon=n)
    lk = kde.fit_likelihood(ds, time_bins=time_bins, grid_size=41, max_points=2000)
    f = np.exp(lk.log_follower)
    assert np.all(f[:, 0] / f[:, 20] > 0.65)  # about 0.5 without reflection
    inner = np.abs(lk.log_ratio_table[:, 5:36])  # same distribution: log ratio ~ 0, up to KDE noise
    assert np.median(inner) < 0.15 and inner.max() < 0.5


def test_time_bins_one_is_unconditioned():
    rng = np.random.default_rng(4)
    R, L = synth(rng, 20, 100, 5, 3.0)
    lk = kde.fit_likelihood(features.dataset_from_episodes(R, L, feature="raw"), time_bins=1, grid_size=32, max_points=1000)
    assert lk.log_ratio_table.shape == (1, 32)
    np.testing.assert_array_equal(lk.log_ratio(0.0, [0.5, 2.0]), lk.log_ratio(1.0, [0.5, 2.0]))


@pytest.mark.parametrize("call, match", [
    (lambda: kde.fit_likelihood(dataset_of([])), "empty"),
    (lambda: kde.fit_likelihood(dataset_of([False] * 5)), "no leader rows"),
    (lambda: kde.fit_likelihood(dataset_of([True] * 5)), "no follower rows"),
])
def test_bad_fit_inputs_raise(call, match):
    with pytest.raises(ValueError, match=match):
        call()
