"""isli.estimator.logit: the per-agent evidence fitted to the posterior (conditional logit), against hand values."""
import numpy as np
import pytest

from estimator_fixtures import synth
from isli.estimator import features, kde, logit
from isli.estimator.posterior import posterior_batch


def test_mean_leader_log_loss_and_its_gradient_by_hand():
    # step 1: agents with g = 0, ln 3 and the leader second: p = 3/4, loss ln(4/3); step 2: three equal agents, the
    # leader first: p = 1/3, loss ln 3. The mean is ln(4) / 2 = ln 2.
    g = np.array([0.0, np.log(3.0), 0.0, 0.0, 0.0])
    loss, grad = logit.mean_leader_log_loss(g, np.array([0, 2]), np.array([1, 2]))
    assert loss == pytest.approx(np.log(2.0), abs=1e-12)
    np.testing.assert_allclose(grad, np.array([1 / 4, -1 / 4, 1 / 3 - 1, 1 / 3, 1 / 3]) / 2, atol=1e-12)


def test_the_design_matrix_is_the_likelihoods_bilinear_lookup():
    rng = np.random.default_rng(0)
    tg, xg = np.linspace(0, 1, 5), np.linspace(0, 4, 9)
    table = rng.normal(size=(5, 9))
    lik = kde.KDELikelihood.from_table(tg, xg, table, horizon=10)
    t = np.concatenate([rng.random(50), [-1.0, 2.0]])  # two points off the grid: clamped, as the lookup is
    x = np.concatenate([rng.random(50) * 4, [-3.0, 9.0]])
    B = logit.bilinear_design(tg, xg, t, x)
    np.testing.assert_allclose(B @ table.ravel(), lik.log_ratio(t, x), atol=1e-12)


def test_the_smoothness_penalty_is_zero_on_a_plane_and_counts_a_bump_by_hand():
    P = logit.smoothness_penalty(4, 6)
    tt, xx = np.meshgrid(np.arange(4.0), np.arange(6.0), indexing="ij")
    plane = (2.0 * tt - 0.5 * xx + 1.0).ravel()
    assert plane @ P @ plane == pytest.approx(0.0, abs=1e-9)
    bump = np.array([0.0, 1.0, 0.0])  # one row of three nodes: one second difference, 0 - 2 + 0 = -2, squared 4
    assert bump @ logit.smoothness_penalty(1, 3) @ bump == pytest.approx(4.0)


def test_leader_steps_keep_the_steps_that_show_the_leader_beside_another_agent():
    # episode 0: step 0 shows leader + follower (kept), step 1 a follower alone (dropped); episode 1, step 0: two
    # followers (dropped: no leader in view), step 1: leader and two followers, given out of order (kept, sorted)
    ds = features.InteractionDataset(
        step=np.array([0, 0, 1, 0, 0, 1, 1, 1]), time=np.zeros(8), proportion=np.zeros(8), feature=np.zeros(8),
        is_leader=np.array([True, False, False, False, False, False, True, False]),
        episode=np.array([0, 0, 0, 1, 1, 1, 1, 1]), num_visible=np.full(8, 2), horizon=2)
    order, starts, leader_rows = logit.leader_steps(ds)
    assert starts.tolist() == [0, 2] and order.size == 5
    assert ds.is_leader[order][leader_rows].all() and leader_rows.tolist() == [0, 3]
    assert set(order[2:].tolist()) == {5, 6, 7}


def _choice_dataset(rng, episodes, n, slope):
    """Features iid uniform on [0, 3] at one step; the leader drawn with p proportional to exp(slope * x)."""
    x = rng.random((episodes, n)) * 3.0
    p = np.exp(slope * x)
    lead = (rng.random((episodes, 1)) > np.cumsum(p / p.sum(1, keepdims=True), 1)).sum(1)
    return features.InteractionDataset(
        step=np.zeros(episodes * n, int), time=np.zeros(episodes * n), proportion=np.zeros(episodes * n),
        feature=x.ravel(), is_leader=(np.arange(n)[None, :] == lead[:, None]).ravel(),
        episode=np.repeat(np.arange(episodes), n), num_visible=np.full(episodes * n, n), horizon=1)


def test_the_fit_recovers_a_known_evidence_slope():
    ds = _choice_dataset(np.random.default_rng(1), 3000, 6, slope=1.5)
    lik, strength = logit.fit_conditional_logit(ds, time_bins=1, grid_size=7, feature_max=3.0)
    assert strength in logit.PENALTIES
    g = lik.log_ratio(0.0, np.array([0.5, 2.5]))
    assert g[1] - g[0] == pytest.approx(1.5 * 2.0, abs=0.3)  # the true difference is slope x 2 = 3
    assert (lik.n_leader, lik.n_follower) == (3000, 3000 * 5)


def test_on_shares_that_sum_to_one_the_fitted_evidence_predicts_held_out_leaders_better_than_the_kde():
    rng = np.random.default_rng(2)
    R, L = synth(rng, 160, 60, 6, leader_weight=2.0)
    fit = features.dataset_from_episodes(R[:80], L[:80], step_stride=3, feature="scaled")
    fitted, _ = logit.fit_conditional_logit(fit, time_bins=6, grid_size=16)
    density = kde.fit_likelihood(fit, time_bins=6, grid_size=16)

    def held_out_log_loss(lik):
        post = posterior_batch(lik, R[80:], mode="snapshot")[:, -1]
        return -np.mean(np.log(post[np.arange(80), L[80:]]))

    assert held_out_log_loss(fitted) < held_out_log_loss(density)


@pytest.mark.parametrize("kwargs,needle", [
    ({"penalties": ()}, "penalties must be finite numbers > 0"),
    ({"penalties": (0.1, -1.0)}, "penalties must be finite numbers > 0"),
    ({"grid_size": 1}, "need time_bins >= 1 and grid_size >= 2"),
    ({"feature_max": 0.0}, "feature_max must be > 0"),
])
def test_bad_fit_settings_name_the_value(kwargs, needle):
    ds = _choice_dataset(np.random.default_rng(3), 20, 3, slope=1.0)
    with pytest.raises(ValueError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        logit.fit_conditional_logit(ds, **kwargs)


def test_a_dataset_without_the_leader_beside_another_agent_says_so():
    ds = features.InteractionDataset(step=np.zeros(2, int), time=np.zeros(2), proportion=np.zeros(2),
                                     feature=np.zeros(2), is_leader=np.array([False, False]),
                                     episode=np.array([0, 1]), num_visible=np.ones(2, int), horizon=1)
    with pytest.raises(ValueError, match="no step shows the leader beside another agent"):
        logit.fit_conditional_logit(ds)
