"""The identification metrics, each written once (paper, sim_results.tex "Leader identification"): the leader's
share of the interactions and "argmax q = leader" (the estimator-free accuracy), accuracy
with its Wilson interval (over episodes), the Student-t interval of a mean (over trained seeds), the multiclass
Brier score, the reliability table and the expected calibration error over equal-width bins [lo, hi) (1.0 in
the last), and the time to identification (the first step from which the true leader's posterior stays above a
threshold). The evaluation's tables and the figures both call these, so a summary and its figure cannot disagree.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pandas as pd
from scipy import stats


# ------------------------------------------------------------------------------------------- interaction counts
def leader_share(q, leader):
    """q_L / sum q per episode (E,), 0 for an episode without contact; q (E, N), leader (E,)."""
    total = q.sum(-1)
    return np.where(total > 0, q[np.arange(len(leader)), leader] / np.maximum(total, 1.0), 0.0)


def argmax_correct(q, leader):
    """Per episode (E,): 1 / (agents tied at max q) if the leader is among them, else 0; 0 without contact.

    The estimator-free identification "argmax q = leader", ties split evenly (its expectation).
    """
    top = q.max(-1, keepdims=True)
    tied = (q == top).sum(-1)
    hit = q[np.arange(len(leader)), leader] == top[:, 0]
    return np.where(hit & (q.sum(-1) > 0), 1.0 / tied, 0.0)


# ------------------------------------------------------------------------------------------- accuracy
def wilson_interval(successes: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion."""
    if n <= 0:
        raise ValueError(f"n must be > 0, got {n!r}")
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in [0, n={n}], got {successes!r}")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    z = stats.norm.ppf(0.5 + level / 2)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    low = 0.0 if successes == 0 else max(centre - half, 0.0)  # exact at the ends (no round-off)
    high = 1.0 if successes == n else min(centre + half, 1.0)
    return float(low), float(high)


class Accuracy(NamedTuple):
    accuracy: float
    low: float  # Wilson interval
    high: float
    correct: int
    n: int


def t_interval(values: np.ndarray, level: float = 0.95) -> tuple[float, float]:
    """Student-t interval of the mean of `values` (NaN with fewer than two values)."""
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    if values.size < 2:
        return math.nan, math.nan
    half = stats.t.ppf(0.5 + level / 2, values.size - 1) * values.std(ddof=1) / math.sqrt(values.size)
    return float(values.mean() - half), float(values.mean() + half)


def accuracy(predictions, leaders, level: float = 0.95) -> Accuracy:
    """Fraction of correct predictions, with a Wilson interval."""
    pred = np.asarray(predictions).reshape(-1)
    lead = np.asarray(leaders).reshape(-1)
    if pred.shape != lead.shape:
        raise ValueError(f"predictions has {pred.shape[0]} entries, leaders has {lead.shape[0]}")
    if pred.size == 0:
        raise ValueError("no episodes: predictions is empty")
    c = int(np.sum(pred == lead))
    lo, hi = wilson_interval(c, pred.size, level)
    return Accuracy(c / pred.size, lo, hi, c, int(pred.size))


def brier_score(final_posteriors, leaders) -> float:
    """Multiclass Brier score, mean_e sum_j (p_ej - [j = L_e])^2: (E, N) (or (E, K, N): last step)."""
    return float(np.mean(brier_per_episode(final_posteriors, leaders)))


def brier_per_episode(final_posteriors, leaders) -> np.ndarray:
    """sum_j (p_ej - [j = L_e])^2 per episode: (E, N) (or (E, K, N): last step) -> (E,)."""
    p = np.asarray(final_posteriors, np.float64)
    if p.ndim == 3:
        p = p[:, -1, :]
    lead = np.asarray(leaders).reshape(-1).astype(np.intp)
    if p.ndim != 2 or p.shape[0] != lead.shape[0] or p.shape[0] == 0:
        raise ValueError(f"need final_posteriors (E, N) and leaders (E,), E > 0; got {p.shape}, {lead.shape}")
    if np.any((lead < 0) | (lead >= p.shape[1])):
        raise ValueError(f"leaders must be in [0, {p.shape[1]})")
    onehot = np.zeros_like(p)
    onehot[np.arange(p.shape[0]), lead] = 1.0
    return np.sum((p - onehot) ** 2, axis=1)


def _calibration_bins(confidence, correct, n_bins: int):
    conf = np.asarray(confidence, np.float64).reshape(-1)
    corr = np.asarray(correct).reshape(-1).astype(np.float64)
    if conf.shape != corr.shape:
        raise ValueError(f"confidence has {conf.size} entries, correct has {corr.size}")
    if conf.size == 0:
        raise ValueError("no episodes: confidence is empty")
    if int(n_bins) < 1:
        raise ValueError(f"n_bins must be >= 1, got {n_bins!r}")
    if not np.all(np.isfinite(conf)) or np.any((conf < 0) | (conf > 1)):
        raise ValueError("confidence must be in [0, 1]")
    b = np.clip(np.floor(conf * n_bins).astype(np.intp), 0, n_bins - 1)
    return conf, corr, b


def reliability_table(confidence, correct, n_bins: int = 10) -> pd.DataFrame:
    """Per equal-width bin [lo, hi) (1.0 in the last): bin, lower, upper, mean_confidence, accuracy, count.

    Every bin is listed; empty bins have count 0 and NaN means.
    """
    conf, corr, b = _calibration_bins(confidence, correct, n_bins)
    count = np.bincount(b, minlength=n_bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        mconf = np.bincount(b, weights=conf, minlength=n_bins) / count
        acc = np.bincount(b, weights=corr, minlength=n_bins) / count
    edges = np.linspace(0.0, 1.0, n_bins + 1)
    return pd.DataFrame({"bin": np.arange(n_bins), "lower": edges[:-1], "upper": edges[1:],
                         "mean_confidence": mconf, "accuracy": acc, "count": count})


def expected_calibration_error(confidence, correct, n_bins: int = 10) -> float:
    """ECE = sum_b (n_b / n) |accuracy_b - mean confidence_b| over equal-width bins."""
    t = reliability_table(confidence, correct, n_bins)
    t = t[t["count"] > 0]
    return float(np.sum(t["count"] / t["count"].sum() * np.abs(t["accuracy"] - t["mean_confidence"])))


class IdentificationTime(NamedTuple):
    step: np.ndarray  # first step from which the posterior stays above threshold; K when never
    seconds: np.ndarray  # step * dt (K * dt when never: censored at the episode's end)
    found: np.ndarray  # bool


def _check_threshold(threshold: float) -> None:
    if not (np.isfinite(threshold) and 0 < threshold < 1):
        raise ValueError(f"threshold must be in (0, 1), got {threshold!r}")


def first_stay_above(p: np.ndarray, threshold: float) -> np.ndarray:
    """(..., K) -> (...,) first k with p[k:] > threshold everywhere; K when p[-1] <= threshold."""
    K = p.shape[-1]
    below = p <= threshold
    # index of the last step at or below the threshold, -1 if none
    last_below = K - 1 - np.argmax(below[..., ::-1], axis=-1)
    last_below = np.where(below.any(axis=-1), last_below, -1)
    return last_below + 1


def time_to_identification(posterior_of_true_leader, threshold: float = 0.9,
                           dt: float = 0.05) -> IdentificationTime:
    """First step k after which the true leader's posterior stays strictly above threshold: (K,).

    Never identified (the final value is <= threshold): step = K, seconds = K * dt, found = False.
    dt: seconds per step (the paper's 20 Hz policy rate).
    """
    p = np.asarray(posterior_of_true_leader, np.float64)
    if p.ndim != 1:
        raise ValueError(f"posterior_of_true_leader must be (K,); got shape {p.shape}")
    r = time_to_identification_batch(p[None], threshold, dt)
    return IdentificationTime(int(r.step[0]), float(r.seconds[0]), bool(r.found[0]))


def time_to_identification_batch(posterior_of_true_leader, threshold: float = 0.9,
                                 dt: float = 0.05) -> IdentificationTime:
    """``time_to_identification`` over episodes: (E, K) -> step (E,), seconds (E,), found (E,)."""
    _check_threshold(threshold)
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be > 0, got {dt!r}")
    p = np.asarray(posterior_of_true_leader, np.float64)
    if p.ndim != 2:
        raise ValueError(f"posterior_of_true_leader must be (E, K); got shape {p.shape}")
    if p.shape[1] == 0:
        raise ValueError("posterior_of_true_leader has K = 0 steps")
    if not np.all(np.isfinite(p)):
        raise ValueError("posterior_of_true_leader must be finite")
    step = first_stay_above(p, threshold)
    found = step < p.shape[1]
    return IdentificationTime(step, step * float(dt), found)
