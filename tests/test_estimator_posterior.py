"""isli.estimator.posterior: the recursive and snapshot posteriors, the temperature fit, identify and summarize."""
import numpy as np
import pytest

from estimator_fixtures import synth, hand_table, informative, uninformative  # noqa: F401 (pytest fixtures among them)
from isli.estimator import posterior
from isli.estimator import metrics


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


@pytest.mark.parametrize("call, match", [
    (lambda: posterior.posterior(hand_table(), np.zeros((0, 3)), mode="recursive"), "K = 0"),
    (lambda: posterior.posterior(hand_table(), np.zeros((4, 3)), np.ones((4, 2)), mode="recursive"), r"mask has shape \(4, 2\)"),
    (lambda: posterior.posterior(hand_table(), np.zeros((4, 3)), prior=[0.5, 0.5], mode="recursive"), "prior has 2"),
    (lambda: posterior.posterior(hand_table(), np.zeros((4, 3)), temperature=-1.0, mode="recursive"), "-1.0"),
    (lambda: posterior.posterior_batch(hand_table(), np.zeros((4, 3)), mode="recursive"), "3 dims"),
    (lambda: posterior.posterior(hand_table(), np.zeros((4, 3)), mode="online"), "'online'"),
    (lambda: posterior.fit_temperature(hand_table(), np.zeros((2, 4, 3)), [0], mode="recursive"), "leaders has 1"),
])
def test_bad_posterior_inputs_raise(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_temperature_fit_on_ragged_episodes_tempers_misleading_evidence():
    from isli.estimator.posterior import fit_temperature
    from isli.estimator.kde import KDELikelihood

    lik = KDELikelihood.from_table(np.zeros(1), np.array([0.0, 3.0]), np.array([[0.0, 3.0]]), horizon=10)
    props = [np.tile([1.0, 0.0, 0.0], (k, 1)) for k in (4, 7, 10, 5)]  # agent 0 always holds the interactions
    masks = [np.ones_like(p, bool) for p in props]
    honest = fit_temperature(lik, props, [0, 0, 0, 0], masks, mode="recursive")
    misled = fit_temperature(lik, props, [0, 1, 0, 2], masks, mode="recursive")  # half the time it is someone else
    assert misled < 1.0 < honest <= 10.0


def test_temperature_fit_takes_episodes_of_several_swarm_sizes():
    """The calibration episodes of an evaluation span several N (eval.estimator.fit_num_agents); the fit
    once stacked their (N,) evidence and crashed ('all input arrays must have the same shape')."""
    from isli.estimator.posterior import fit_temperature
    from isli.estimator.kde import KDELikelihood

    lik = KDELikelihood.from_table(np.zeros(1), np.array([0.0, 3.0]), np.array([[0.0, 3.0]]), horizon=10)
    small = [np.tile([1.0, 0.0, 0.0], (k, 1)) for k in (4, 7, 10, 5)]
    leaders = [0, 1, 0, 2]
    alone = fit_temperature(lik, small, leaders, [np.ones_like(p, bool) for p in small], mode="recursive")
    # the same episodes with two more agents that are never in view: they add no evidence, so the fit is unchanged
    padded = [np.concatenate([p, np.zeros((len(p), 2))], 1) for p in small[:2]] + small[2:]
    masks = [np.concatenate([np.ones_like(p, bool), np.zeros((len(p), 2), bool)], 1) for p in small[:2]]
    masks += [np.ones_like(p, bool) for p in small[2:]]
    assert fit_temperature(lik, padded, leaders, masks, mode="recursive") == pytest.approx(alone, rel=1e-6)
    wide = [np.tile([1.0, 0.0, 0.0, 0.0, 0.0], (6, 1))] + small  # a visible 5-agent episode beside 3-agent ones
    honest = fit_temperature(lik, wide, [0, 0, 0, 0, 0], [np.ones_like(p, bool) for p in wide], mode="recursive")
    assert 1.0 < honest <= 10.0


def test_the_snapshot_temperature_reads_the_last_step_at_its_own_time():
    """A likelihood that carries evidence only late in the episode (time 1, none at time 0): the snapshot
    fit once read the last row as if it were step 0, saw no evidence and returned an arbitrary temperature."""
    from isli.estimator.kde import KDELikelihood
    from isli.estimator.posterior import fit_temperature

    lik = KDELikelihood.from_table(np.array([0.0, 1.0]), np.array([0.0, 1.0]), np.array([[0.0, 0.0], [0.0, 2.0]]),
                                   horizon=10, time_scale="linear")
    props = np.tile([1.0, 0.0, 0.0], (4, 10, 1))  # agent 0 holds every interaction; raw share 1 at the last step
    # by hand, at the last step (time 1): evidence 2 for agent 0 and 0 for the others; with agent 0 the leader
    # in 3 of 4 episodes, -log posterior = mean(log(e^{2t} + 2) - [2t, 2t, 2t, 0]) is least where e^{2t} = 3 * 2 / 1
    want = np.log(6.0) / 2
    got = fit_temperature(lik, props, [0, 0, 0, 1], mode="snapshot")
    assert got == pytest.approx(want, rel=1e-3)
    # the same episodes as a list (the ragged form an evaluation passes), with their masks
    assert fit_temperature(lik, list(props), [0, 0, 0, 1], [np.ones((10, 3), bool)] * 4,
                           mode="snapshot") == pytest.approx(want, rel=1e-3)
