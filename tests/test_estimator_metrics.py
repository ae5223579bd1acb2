"""isli.estimator.metrics: time to identification, accuracy with its Wilson interval, Brier score, ECE, reliability."""
import numpy as np
import pandas as pd
import pytest

from isli.estimator import metrics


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


def test_brier_per_episode_by_hand():
    p = np.array([[0.5, 0.25, 0.25], [0.0, 1.0, 0.0]])
    # episode 0, leader 0: 0.25 + 0.0625 + 0.0625; episode 1, leader 2: 0 + 1 + 1
    assert metrics.brier_per_episode(p, [0, 2]).tolist() == [0.375, 2.0]
    assert metrics.brier_score(p, [0, 2]) == pytest.approx(1.1875)


@pytest.mark.parametrize("call, match", [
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
def test_bad_metric_inputs_raise(call, match):
    with pytest.raises(ValueError, match=match):
        call()
