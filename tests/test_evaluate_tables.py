"""isli.evaluate.tables and the headline: the second posterior, scored on the same episodes, side by side."""
from __future__ import annotations

import math

import pandas as pd
import pytest

from isli.evaluate.cli import other_posteriors_text
from isli.evaluate.schema import EstimatorConfig
from isli.evaluate.tables import other_posteriors


def test_the_default_posterior_counts_each_interaction_once():
    assert EstimatorConfig().mode == "snapshot"


def test_the_other_posterior_is_scored_on_its_own_rows_and_printed_beside_the_default():
    # four estimator episodes, the recursion sure of each (confidence 1) and right in two; one classifier row
    # without a posterior (NaN), which must not count
    rows = pd.DataFrame({"correct_recursive": [True, True, False, False, None],
                         "confidence_recursive": [1.0, 1.0, 1.0, 1.0, None],
                         "brier_recursive": [0.0, 0.0, 2.0, 2.0, None]})
    got = other_posteriors(rows, n_bins=10)
    # hand-worked: accuracy 2/4; one occupied bin (confidence 1) with accuracy 0.5, so ECE = |1 - 0.5| = 0.5
    assert got == {"accuracy_recursive": 0.5, "ece_recursive": pytest.approx(0.5), "brier_recursive": 1.0,
                   "mean_confidence_wrong_recursive": 1.0}
    assert other_posteriors_text(got) == "; eval.estimator.mode=recursive: accuracy 50.0%, ECE 0.500"
    assert other_posteriors(rows.iloc[4:], n_bins=10) == {}  # no posterior at all: nothing to report
    assert other_posteriors(pd.DataFrame({"correct": [True]})) == {} and not math.isnan(got["ece_recursive"])
