"""Tests for isli.estimator: the KDE likelihood, the recursive Bayes posterior and the metrics."""
import numpy as np
import pandas as pd
import pytest

from isli.estimator import features
from isli.estimator import kde
from isli.estimator import posterior
from isli.estimator import metrics

# --------------------------------------------------------------------------------------------------
# Synthetic episodes: at each step the prober interacts (prob p_int) with one agent drawn with weight
# leader_weight for the leader and 1 for a follower. leader_weight = 1 is uninformative.
# --------------------------------------------------------------------------------------------------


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


@pytest.fixture(scope="module")
def informative():
    return fit_synthetic(3.0, seed=0)


@pytest.fixture(scope="module")
def uninformative():
    return fit_synthetic(1.0, seed=1)


def hand_table():
    """log ratio 0.5, 1, 3 at features 0, 1, 2, constant in time."""
    return kde.KDELikelihood.from_table([0.0, 1.0], [0.0, 1.0, 2.0],
                                        np.log([[0.5, 1.0, 3.0], [0.5, 1.0, 3.0]]), horizon=10,
                                        feature_name="scaled")


# --------------------------------------------------------------------------------------------------
# Features and dataset
# --------------------------------------------------------------------------------------------------
def test_feature_scaled_raw_and_edge_cases():
    R = np.array([[0.0, 0.0, 0.0], [0.5, 0.25, 0.25], [0.5, 0.25, 0.25]])
    mask = np.array([[1, 1, 1], [1, 1, 1], [0, 1, 1]], bool)
    x = features.interaction_feature(R, mask, feature="scaled")
    # no interaction yet: everybody average; hidden agent: 0; renormalised over the visible
    np.testing.assert_allclose(x, [[1, 1, 1], [1.5, 0.75, 0.75], [0, 1, 1]])
    raw = features.interaction_feature(R, mask, feature="raw")
    np.testing.assert_allclose(raw, [[1 / 3] * 3, [0.5, 0.25, 0.25], [0, 0.5, 0.5]])
    # counts give the same feature as shares
    np.testing.assert_allclose(features.interaction_feature(R * 40, mask, feature="scaled"), x)
    with pytest.raises(TypeError, match="feature"):  # no default of its own: eval.estimator.feature chooses
        features.interaction_feature(R, mask)


def test_dataset_mixed_sizes_masks_and_padding():
    rng = np.random.default_rng(3)
    R5, _ = synth(rng, 1, 20, 5, 2.0)
    R7, _ = synth(rng, 1, 30, 7, 2.0)
    m7 = np.ones((30, 7), bool)
    m7[10:, 6] = False  # agent 6 disconnects at step 10
    ds = features.dataset_from_episodes([R5[0], R7[0]], [4, 2], masks=[np.ones((20, 5), bool), m7],
                                   feature="scaled", time_scale="linear")
    assert len(ds) == 20 * 5 + 30 * 7 - 20
    assert ds.horizon == 30 and ds.feature_name == "scaled"
    assert ds.is_leader.sum() == 20 + 30
    assert np.all(ds.step[ds.is_leader & (ds.episode == 0)] == np.arange(20))
    np.testing.assert_allclose(ds.time, ds.step / 29)
    assert set(ds.num_visible[(ds.episode == 1) & (ds.step >= 10)]) == {6}
    # scaled feature averages to 1 over the visible agents at every (episode, step)
    df = ds.to_frame()
    np.testing.assert_allclose(df.groupby(["episode", "step"])["feature"].mean(), 1.0)
    # padding: the 5-agent episode padded to 7 with num_agents gives the same rows
    pad = np.zeros((20, 7))
    pad[:, :5] = R5[0]
    dsp = features.dataset_from_episodes(pad[None], [4], num_agents=[5], horizon=30, feature="scaled")
    ds0 = df[df.episode == 0]
    np.testing.assert_allclose(dsp.feature, ds0.feature)
    np.testing.assert_array_equal(dsp.is_leader, ds0.is_leader)
    # stride keeps every other step
    assert len(features.dataset_from_episodes(R5, [0], step_stride=2, feature="raw")) == 10 * 5
    # defaults: the raw share (sums to 1 over the visible once there is an interaction), sqrt time
    dr = features.dataset_from_episodes([R7[0]], [2], masks=[m7], feature="raw").to_frame()
    assert features.dataset_from_episodes([R7[0]], [2], feature="raw").feature_name == "raw"
    sums = dr.groupby("step")["feature"].sum()
    np.testing.assert_allclose(sums[R7[0].sum(-1) > 0], 1.0)
    np.testing.assert_allclose(dr.time, np.sqrt(dr.step / 29))


# --------------------------------------------------------------------------------------------------
# Fitted likelihood
# --------------------------------------------------------------------------------------------------
def test_informative_posterior_converges_to_true_leader(informative):
    rng = np.random.default_rng(10)
    R, L = synth(rng, 100, 200, 6, 3.0)  # held out, and a swarm size not in training
    post = posterior.posterior_batch(informative, R, mode="recursive")
    ident = posterior.identify(post)
    acc = metrics.accuracy(ident.prediction, L)
    assert acc.accuracy >= 0.9, acc
    assert ident.confidence[ident.prediction == L].mean() > 0.9
    p_true = posterior.true_leader_posterior(post, L)
    assert p_true[:, -1].mean() > p_true[:, 20].mean() > 1 / 6
    quiet = R[:, 0].sum(-1) == 0  # no interaction at step 0 -> the prior
    np.testing.assert_allclose(p_true[quiet, 0], 1 / 6)
    # one interaction at step 0 with agent a: exact Bayes gives (3/8) / (3/8 + 5/8) = 3/8 for a
    # (a time-smeared likelihood, e.g. the linear time axis, gave 0.98 here)
    hit = ~quiet
    a = R[hit, 0].argmax(-1)
    np.testing.assert_allclose(post[hit, 0][np.arange(hit.sum()), a], 3 / 8, atol=0.06)


def test_uninformative_is_chance_and_temperature_calibrates(uninformative):
    rng = np.random.default_rng(11)
    N = 6
    R_cal, L_cal = synth(rng, 150, 200, N, 1.0)
    R, L = synth(rng, 200, 200, N, 1.0)
    post1 = posterior.posterior_batch(uninformative, R, mode="recursive")
    ident1 = posterior.identify(post1)
    acc = metrics.accuracy(ident1.prediction, L)
    assert abs(acc.accuracy - 1 / N) < 0.1, acc
    # the literal recursion turns KDE noise into confidence; a temperature fitted on separate
    # episodes brings the confidence back to about 1/N
    tau = posterior.fit_temperature(uninformative, R_cal, L_cal, mode="recursive")
    assert tau < 0.1
    ident = posterior.identify(posterior.posterior_batch(uninformative, R, temperature=tau, mode="recursive"))
    assert ident.confidence.mean() < 1 / N + 0.1
    correct = ident.prediction == L
    assert (metrics.expected_calibration_error(ident.confidence, correct)
            < metrics.expected_calibration_error(ident1.confidence, ident1.prediction == L))


def test_snapshot_mode_is_accurate_and_calibrated_without_temperature(informative, uninformative):
    rng = np.random.default_rng(12)
    R, L = synth(rng, 150, 200, 6, 3.0)
    ident_s = posterior.identify(posterior.posterior_batch(informative, R, mode="snapshot"))
    ident_r = posterior.identify(posterior.posterior_batch(informative, R, mode="recursive"))
    assert (ident_s.prediction == L).mean() >= (ident_r.prediction == L).mean() - 0.02
    assert (ident_s.prediction == L).mean() >= 0.9
    assert metrics.expected_calibration_error(ident_s.confidence, ident_s.prediction == L) < 0.1
    R0, L0 = synth(rng, 150, 200, 6, 1.0)
    ident0 = posterior.identify(posterior.posterior_batch(uninformative, R0, mode="snapshot"))
    assert ident0.confidence.mean() < 1 / 6 + 0.1  # stays near 1/N with no temperature
    # the evidence of an uninformative prober is noise, so the fit shrinks it to the bound (1e-3); the informative
    # prober's wants more weight than 1 (the fit reaches its upper bound 10 here)
    assert posterior.fit_temperature(uninformative, R0, L0, mode="snapshot") < 0.05
    assert posterior.fit_temperature(informative, R, L, mode="snapshot") > 1.0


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


# --------------------------------------------------------------------------------------------------
# Posterior: hand cases
# --------------------------------------------------------------------------------------------------
def test_two_step_bayes_update_by_hand():
    lk = hand_table()
    R = np.array([[2 / 3, 1 / 3, 0.0],   # x = [2, 1, 0] -> ratios [3, 1, 0.5]
                  [1 / 3, 2 / 3, 0.0]])  # x = [1, 2, 0] -> ratios [1, 3, 0.5]
    p = posterior.posterior(lk, R, mode="recursive")
    # step 0: 1/3 * [3, 1, 0.5] normalised = [2/3, 2/9, 1/9]
    # step 1: [2/3 * 1, 2/9 * 3, 1/9 * 0.5] = [12, 12, 1] / 18 -> [12, 12, 1] / 25
    np.testing.assert_allclose(p, [[2 / 3, 2 / 9, 1 / 9], [12 / 25, 12 / 25, 1 / 25]], rtol=1e-12)
    # temperature 0.5 takes the square root of every ratio
    p_half = posterior.posterior(lk, R, temperature=0.5, mode="recursive")
    u = np.sqrt([3.0, 1.0, 0.5]) * np.sqrt([1.0, 3.0, 0.5])
    np.testing.assert_allclose(p_half[1], u / u.sum(), rtol=1e-12)
    # snapshot: the fixed prior times the current step's ratio only
    p_snap = posterior.posterior(lk, R, mode="snapshot")
    np.testing.assert_allclose(p_snap, [[2 / 3, 2 / 9, 1 / 9], [2 / 9, 2 / 3, 1 / 9]], rtol=1e-12)
    # ... which is the recursion (step 0's posterior as the prior) on the new evidence only, the ratio
    # of the ratios [1, 3, 0.5] / [3, 1, 0.5] = [1/3, 3, 1]: [2/3 / 3, 2/9 * 3, 1/9 * 1] = [2/9, 2/3, 1/9]
    np.testing.assert_allclose(p[0] * np.array([1 / 3, 3.0, 1.0]) / np.sum(p[0] * np.array([1 / 3, 3.0, 1.0])),
                               p_snap[1], rtol=1e-12)
    # a prior replaces the uniform start
    p_pr = posterior.posterior(lk, R[:1], prior=[0.2, 0.4, 0.4], mode="recursive")
    u = np.array([0.2 * 3, 0.4 * 1, 0.4 * 0.5])
    np.testing.assert_allclose(p_pr[0], u / u.sum(), rtol=1e-12)


def test_hidden_agent_drops_out_and_rest_renormalise_by_hand():
    lk = hand_table()
    R = np.array([[2 / 3, 1 / 3, 0.0],    # all visible: [2/3, 2/9, 1/9]
                  [0.5, 0.25, 0.25],      # agent 0 hidden: visible renormalise to [.5,.5] -> x=[1,1]
                  [0.4, 0.6, 0.0],        # still hidden: visible [1, 0] -> x = [2, 0] -> [3, 0.5]
                  [1 / 3, 1 / 3, 1 / 3]])  # agent 0 back, x = [1, 1, 1]: no evidence
    mask = np.array([[1, 1, 1], [0, 1, 1], [0, 1, 1], [1, 1, 1]], bool)
    p = posterior.posterior(lk, R, mask, mode="recursive")
    expected = np.array([[2 / 3, 2 / 9, 1 / 9],
                         [0.0, 2 / 3, 1 / 3],          # [2/9, 1/9] renormalised
                         [0.0, 12 / 13, 1 / 13],       # [2/3 * 3, 1/3 * 0.5] = [2, 1/6]
                         [12 / 25, 12 / 25, 1 / 25]])  # frozen belief of agent 0 (1/3 * 3) returns
    np.testing.assert_allclose(p, expected, rtol=1e-12, atol=1e-15)
    # hidden from the start: the prior is 1/N_visible
    p0 = posterior.posterior(lk, np.zeros((1, 3)), np.array([[1, 1, 0]], bool), mode="recursive")
    np.testing.assert_allclose(p0, [[0.5, 0.5, 0.0]])
    # nobody visible: a row of zeros, not NaN
    pz = posterior.posterior(lk, R[:2], np.array([[1, 1, 1], [0, 0, 0]], bool), mode="recursive")
    np.testing.assert_array_equal(pz[1], 0.0)


def test_rows_sum_to_one_over_visible_and_batch_equals_loop(informative):
    rng = np.random.default_rng(5)
    R, L = synth(rng, 7, 120, 6, 3.0)
    masks = np.ones(R.shape, bool)
    for e in range(7):  # random disconnections, some permanent, some temporary
        a, s, d = rng.integers(6), rng.integers(120), rng.integers(1, 120)
        masks[e, s:s + d, a] = False
    prior = rng.random((7, 6)) + 0.1
    post = posterior.posterior_batch(informative, R, masks, prior=prior, temperature=0.7, chunk_size=3, mode="recursive")
    assert np.all(np.isfinite(post))
    np.testing.assert_allclose(post.sum(-1), 1.0, rtol=1e-12)
    assert np.all(post[~masks] == 0.0)
    for e in range(7):
        np.testing.assert_allclose(post[e], posterior.posterior(informative, R[e], masks[e], prior[e], 0.7, mode="recursive"),
                                   rtol=1e-12, atol=1e-300)


def test_extreme_inputs_stay_finite(informative):
    # huge shares, a single agent with all interactions, and a long episode: no NaN, no overflow
    R = np.zeros((3000, 4))
    R[1:, 0] = 1.0
    p = posterior.posterior(informative, R * 1e6, mode="recursive")
    assert np.all(np.isfinite(p)) and np.allclose(p.sum(-1), 1.0)


# --------------------------------------------------------------------------------------------------
# Metrics
# --------------------------------------------------------------------------------------------------
def test_identify_hand():
    post = np.array([[[0.2, 0.5, 0.3], [0.1, 0.3, 0.6]],
                     [[0.5, 0.5, 0.0], [0.0, 0.0, 0.0]]])  # second: nobody visible at the end
    ident = posterior.identify(post)
    np.testing.assert_array_equal(ident.prediction, [2, -1])
    np.testing.assert_allclose(ident.confidence, [0.6, 0.0])
    single = posterior.identify(post[0])
    assert int(single.prediction) == 2 and float(single.confidence) == pytest.approx(0.6)


def test_tied_posteriors_are_split_uniformly_not_toward_agent_zero():
    uniform = np.full((4000, 1, 4), 0.25)  # a prober that touched nobody: every agent tied
    pred = posterior.identify(uniform, rng=1).prediction
    counts = np.bincount(pred, minlength=4)
    assert counts.min() > 900 and counts.max() < 1100  # about 1000 each; argmax alone gives [4000, 0, 0, 0]
    two = np.tile(np.array([[[0.1, 0.45, 0.45]]]), (2000, 1, 1))  # agents 1 and 2 tied, agent 0 behind
    pred = posterior.identify(two, rng=2).prediction
    assert set(pred.tolist()) == {1, 2} and 900 < (pred == 1).sum() < 1100
    np.testing.assert_array_equal(posterior.identify(uniform, rng=1).prediction, posterior.identify(uniform, rng=1).prediction)
    np.testing.assert_allclose(posterior.identify(two, rng=2).confidence, 0.45)


def test_time_to_identification_hand():
    p = [0.5, 0.95, 0.8, 0.92, 0.95, 0.97]
    r = metrics.time_to_identification(p, threshold=0.9, dt=0.05)
    assert r.step == 3 and r.found and r.seconds == pytest.approx(0.15)
    never = metrics.time_to_identification([0.95, 0.97, 0.5], threshold=0.9)
    assert never.step == 3 and not never.found and never.seconds == pytest.approx(0.15)
    assert metrics.time_to_identification([0.91, 0.92], 0.9).step == 0
    assert not metrics.time_to_identification([0.95, 0.9], 0.9).found  # "above" is strict
    b = metrics.time_to_identification_batch(np.array([p, [0.1] * 6, [0.99] * 6]), 0.9, dt=0.5)
    np.testing.assert_array_equal(b.step, [3, 6, 0])
    np.testing.assert_array_equal(b.found, [True, False, True])
    np.testing.assert_allclose(b.seconds, [1.5, 3.0, 0.0])


def test_accuracy_wilson_brier_hand():
    lo, hi = metrics.wilson_interval(8, 10)
    assert (lo, hi) == (pytest.approx(0.4902, abs=1e-4), pytest.approx(0.9433, abs=1e-4))
    assert metrics.wilson_interval(0, 5)[0] == 0.0 and metrics.wilson_interval(5, 5)[1] == 1.0
    acc = metrics.accuracy([0, 1, 2, 2, 1, 0, 0, 0, 1, 1], [0, 1, 2, 2, 1, 0, 0, 0, 2, 2])
    assert acc.accuracy == 0.8 and acc.correct == 8 and acc.n == 10 and acc.low == pytest.approx(lo)
    # (0.3^2 + 0.2^2 + 0.1^2) = 0.14 and (0.5^2 + 0.5^2 + 1) = 1.5 -> mean 0.82
    final = np.array([[0.7, 0.2, 0.1], [0.5, 0.5, 0.0]])
    assert metrics.brier_score(final, [0, 2]) == pytest.approx(0.82)
    assert metrics.brier_score(final[:, None, :], [0, 2]) == pytest.approx(0.82)  # (E, K, N): last step


def test_ece_and_reliability_hand():
    # perfectly calibrated: 0.75-confidence bin 3/4 right, 0.5-confidence bin 1/2 right
    conf = [0.75, 0.75, 0.75, 0.75, 0.5, 0.5]
    corr = [1, 1, 1, 0, 1, 0]
    assert metrics.expected_calibration_error(conf, corr) == pytest.approx(0.0, abs=1e-12)
    # miscalibrated: bin 9 (conf .95, acc .5) weight 4/6, bin 6 (conf .65, acc .5) weight 2/6
    conf = [0.95, 0.95, 0.95, 0.95, 0.65, 0.65]
    corr = [1, 1, 0, 0, 1, 0]
    assert metrics.expected_calibration_error(conf, corr) == pytest.approx(4 / 6 * 0.45 + 2 / 6 * 0.15)
    t = metrics.reliability_table(conf, corr, n_bins=10)
    assert isinstance(t, pd.DataFrame) and len(t) == 10
    assert list(t.columns[:6]) == ["bin", "lower", "upper", "mean_confidence", "accuracy", "count"]
    assert t["count"].tolist() == [0, 0, 0, 0, 0, 0, 2, 0, 0, 4]
    assert t.loc[9, "mean_confidence"] == pytest.approx(0.95) and t.loc[9, "accuracy"] == 0.5
    assert metrics.reliability_table([1.0], [1]).loc[9, "count"] == 1  # 1.0 lands in the last bin


def test_summarize_reports_the_metrics_of_its_own_prediction(informative):
    rng = np.random.default_rng(6)
    R, L = synth(rng, 10, 100, 5, 3.0)
    post = posterior.posterior_batch(informative, R, mode="recursive")
    s = posterior.summarize(post, L)
    ident = posterior.identify(post)  # the same tie-breaking stream (rng 0) as summarize's
    correct = ident.prediction == L
    acc = metrics.accuracy(ident.prediction, L)
    assert (s["accuracy"], s["accuracy_low"], s["accuracy_high"], s["n"]) == (acc.accuracy, acc.low, acc.high, 10)
    assert s["accuracy"] == pytest.approx(correct.mean())
    assert s["ece"] == pytest.approx(metrics.expected_calibration_error(ident.confidence, correct, 10))
    assert s["brier"] == pytest.approx(metrics.brier_score(post, L))
    assert s["mean_confidence_correct"] == pytest.approx(ident.confidence[correct].mean())


# --------------------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------------------
def _ds(is_leader):
    n = len(is_leader)
    return features.InteractionDataset(step=np.arange(n), time=np.linspace(0, 1, n), proportion=np.full(n, .5),
                                  feature=np.linspace(0, 2, n), is_leader=np.array(is_leader, bool),
                                  episode=np.zeros(n, int), num_visible=np.full(n, 2), horizon=n)


@pytest.mark.parametrize("call, match", [
    (lambda: kde.fit_likelihood(_ds([])), "empty"),
    (lambda: kde.fit_likelihood(_ds([False] * 5)), "no leader rows"),
    (lambda: kde.fit_likelihood(_ds([True] * 5)), "no follower rows"),
    (lambda: features.dataset_from_episodes([], [], feature="raw"), "no episodes"),
    (lambda: features.dataset_from_episodes(np.zeros((2, 5, 3)), [0], feature="raw"), "leaders has 1"),
    (lambda: features.dataset_from_episodes(np.zeros((1, 5, 3)), [3], feature="raw"), r"leaders\[0\] = 3"),
    (lambda: features.dataset_from_episodes(np.zeros((1, 5, 3)), [0], masks=np.ones((1, 5, 2)), feature="raw"), "masks"),
    (lambda: features.dataset_from_episodes(np.zeros((1, 0, 3)), [0], feature="raw"), "K = 0"),
    (lambda: features.dataset_from_episodes(np.zeros((1, 5, 3)), [0], masks=np.zeros((1, 5, 3)), feature="raw"), "empty"),
    (lambda: features.dataset_from_episodes(np.full((1, 5, 3), np.nan), [0], feature="raw"), "finite"),
    (lambda: features.dataset_from_episodes(np.zeros((1, 5, 3)), [0], feature="log"), "'log'"),
    (lambda: posterior.posterior(hand_table(), np.zeros((0, 3)), mode="recursive"), "K = 0"),
    (lambda: posterior.posterior(hand_table(), np.zeros((4, 3)), np.ones((4, 2)), mode="recursive"), r"mask has shape \(4, 2\)"),
    (lambda: posterior.posterior(hand_table(), np.zeros((4, 3)), prior=[0.5, 0.5], mode="recursive"), "prior has 2"),
    (lambda: posterior.posterior(hand_table(), np.zeros((4, 3)), temperature=-1.0, mode="recursive"), "-1.0"),
    (lambda: posterior.posterior_batch(hand_table(), np.zeros((4, 3)), mode="recursive"), "3 dims"),
    (lambda: posterior.posterior(hand_table(), np.zeros((4, 3)), mode="online"), "'online'"),
    (lambda: features.dataset_from_episodes(np.zeros((1, 5, 3)), [0], time_scale="log", feature="raw"), "'log'"),
    (lambda: posterior.fit_temperature(hand_table(), np.zeros((2, 4, 3)), [0], mode="recursive"), "leaders has 1"),
    (lambda: metrics.time_to_identification([0.5, 0.9], threshold=1.0), "1.0"),
    (lambda: metrics.time_to_identification([0.5, 0.9], threshold=0.0), "0.0"),
    (lambda: metrics.time_to_identification([], threshold=0.9), "K = 0"),
    (lambda: metrics.accuracy([0, 1], [0]), "leaders has 1"),
    (lambda: metrics.accuracy([], []), "empty"),
    (lambda: metrics.wilson_interval(3, 0), "n must be > 0, got 0"),
    (lambda: metrics.brier_score(np.ones((2, 3)) / 3, [0, 3]), r"\[0, 3\)"),
    (lambda: metrics.expected_calibration_error([0.5, 1.2], [1, 0]), r"\[0, 1\]"),
    (lambda: metrics.expected_calibration_error([0.5], [1, 0]), "1 entries"),
])
def test_bad_inputs_raise(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_brier_per_episode_by_hand():
    p = np.array([[0.5, 0.25, 0.25], [0.0, 1.0, 0.0]])
    # episode 0, leader 0: 0.25 + 0.0625 + 0.0625; episode 1, leader 2: 0 + 1 + 1
    assert metrics.brier_per_episode(p, [0, 2]).tolist() == [0.375, 2.0]
    assert metrics.brier_score(p, [0, 2]) == pytest.approx(1.1875)
