"""The reference probers run through the same rollout (isli.evaluate.rollout) and the same estimator as the
learned one, and the motion features and classifier of the passive view (this module).

* ``random``: uniform random actions (13 x 13) every step.
* ``passive``: a ghost observer. Its interaction radius is 0, so it never touches an agent and the
  swarm never feels it; it follows the visible centroid at ``standoff`` m (or stands still with
  ``follow=False``), which keeps the swarm in view under a sensing radius. Its interaction counts
  are all zero, so the estimator's posterior stays uniform: it measures chance.
* ``scripted_sweep``: drives at full speed to the visible agents in turn (cyclically by index),
  moving on after touching one (within 0.9 r_p) or after ``dwell_s``; all from its own observation.
* ``motion_chaser``: an interactive prober with a hand-written leader cue instead of a learned one.
  It drives to, and stays on, the visible agent with the smallest nearest-neighbour distance (the
  motion tell of docs/design.md, 99.5% as a guess at N = 15): what the KDE estimator makes of the
  interactions of a prober that has found the leader's tell. The learned prober's upper reference.
* ``motion_classifier``: no interaction at all. A logistic regression on per-agent motion features
  of the passive observer's view (its noisy observed positions; only visible steps), trained on
  calibration episodes and tested on held-out episodes. Prediction: the argmax of the classifier
  score over the visible agents; confidence: the softmax of the scores (the posterior of "exactly
  one leader" when agents' labels are independent given their features: p_j / (1 - p_j) ∝ e^{s_j}).

docs/design.md ("The leader") reports a linear classifier on 8 motion features
at about 99% at N = 15 under set A; this module is how the evaluation measures it in each setting.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

MOTION_FEATURES = ("speed_mean", "speed_std", "turn_rate", "alignment", "centroid_distance", "frontness",
                   "front_rank", "nn_distance")


# ------------------------------------------------------------------------------------------- motion features
def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def motion_features(observed, visible, alive, stride: int = 10, dt: float = 0.05):
    """Per-agent motion features from the prober's view: (E, K, N, 2), (E, K, N), (E, K) -> (E, N, F), (E, N).

    Positions are sampled every `stride` steps; velocities are differences between samples where the
    agent is visible (and the episode alive) at both. Per sample: speed, turn rate (heading change
    between consecutive velocities), alignment (cosine with the visible centroid's motion), distance
    to the visible centroid, front-ness (offset from the centroid along its motion), front rank
    (0 = rearmost .. 1 = front-most among the visible), nearest-neighbour distance. Each agent's
    features are means over its valid samples (speed also its standard deviation), then z-scored
    across the episode's agents, so one classifier serves every N and speed. valid (E, N): the agent
    had at least two valid velocity samples. Invalid agents get zeros.
    """
    obs = np.asarray(observed, np.float64)
    vis = np.asarray(visible, bool) & np.asarray(alive, bool)[..., None]
    E, K, N, _ = obs.shape
    idx = np.arange(0, K, max(int(stride), 1))
    if idx.size < 3:
        raise ValueError(f"episodes of K = {K} steps are too short for motion features at stride {stride}")
    p, v_ok = obs[:, idx], vis[:, idx]  # (E, T, N, 2), (E, T, N)
    h = stride * dt
    vel = (p[:, 1:] - p[:, :-1]) / h
    ok = v_ok[:, 1:] & v_ok[:, :-1]  # (E, T-1, N)
    speed = np.linalg.norm(vel, axis=-1)
    w = ok.astype(np.float64)
    cnt = np.maximum(w.sum(-1, keepdims=True), 1.0)
    centre = (p[:, :-1] * w[..., None]).sum(2) / cnt  # (E, T-1, 2) over agents valid at both samples
    centre_next = (p[:, 1:] * w[..., None]).sum(2) / cnt
    c_vel = centre_next - centre
    c_norm = np.linalg.norm(c_vel, axis=-1, keepdims=True)
    u = np.where(c_norm > 1e-9, c_vel / np.maximum(c_norm, 1e-9), 0.0)  # swarm direction (E, T-1, 2)
    v_unit = np.where(speed[..., None] > 1e-9, vel / np.maximum(speed[..., None], 1e-9), 0.0)
    align = np.sum(v_unit * u[:, :, None, :], axis=-1)
    rel = p[:, :-1] - centre[:, :, None, :]
    dist_c = np.linalg.norm(rel, axis=-1)
    front = np.sum(rel * u[:, :, None, :], axis=-1)
    rank = _front_rank(front, ok)
    nn = _nearest_neighbour_distance(p[:, :-1], ok)
    heading = np.arctan2(vel[..., 1], vel[..., 0])
    turn = np.abs(_wrap(heading[:, 1:] - heading[:, :-1])) / h
    turn_ok = ok[:, 1:] & ok[:, :-1] & (speed[:, 1:] > 1e-6) & (speed[:, :-1] > 1e-6)

    def mean(x, m):
        m = m.astype(np.float64)
        return (x * m).sum(1) / np.maximum(m.sum(1), 1.0)

    speed_mean = mean(speed, ok)
    speed_std = np.sqrt(np.maximum(mean(speed ** 2, ok) - speed_mean ** 2, 0.0))
    feats = np.stack([speed_mean, speed_std, mean(turn, turn_ok), mean(align, ok), mean(dist_c, ok),
                      mean(front, ok), mean(rank, ok), mean(nn, ok)], axis=-1)  # (E, N, F)
    valid = ok.sum(1) >= 2
    return _zscore_across_agents(feats, valid), valid


def _front_rank(front, ok):
    """Rank of front-ness among the valid agents of each sample, scaled to [0, 1]; (E, T, N)."""
    n = front.shape[-1]
    masked = np.where(ok, front, -np.inf)
    order = np.argsort(np.argsort(masked, axis=-1), axis=-1).astype(np.float64)
    n_ok = ok.sum(-1, keepdims=True)
    return np.where(ok, (order - (n - n_ok)) / np.maximum(n_ok - 1, 1), 0.0)


def _nearest_neighbour_distance(p, ok):
    """Distance to the nearest other valid agent (E, T, N) from positions (E, T, N, 2); 0 with none."""
    n = p.shape[-2]
    d_pair = np.linalg.norm(p[..., :, None, :] - p[..., None, :, :], axis=-1)
    pair_ok = ok[..., :, None] & ok[..., None, :] & ~np.eye(n, dtype=bool)
    nn = np.where(pair_ok, d_pair, np.inf).min(-1)
    return np.where(np.isfinite(nn), nn, 0.0)


def _zscore_across_agents(feats, valid):
    """Each feature z-scored across an episode's valid agents (E, N, F); invalid agents get zeros."""
    wv = valid[..., None].astype(np.float64)
    n_valid = np.maximum(wv.sum(1, keepdims=True), 1.0)
    mu = (feats * wv).sum(1, keepdims=True) / n_valid
    sd = np.sqrt(((feats - mu) ** 2 * wv).sum(1, keepdims=True) / n_valid)
    z = np.where(sd > 1e-9, (feats - mu) / np.maximum(sd, 1e-9), 0.0)
    return np.where(valid[..., None], z, 0.0)


@dataclass
class MotionClassifier:
    """Logistic regression on per-agent motion features; remembers its training episodes."""

    c: float = 1.0
    model: object = None
    train_ids: frozenset = field(default_factory=frozenset)
    constant: bool = False  # True when the training episodes held no visible leader or follower: chance
    fitted: bool = False

    def fit(self, features, valid, leaders, episode_ids: Sequence) -> "MotionClassifier":
        """features (E, N, F), valid (E, N), leaders (E,); episode_ids (E,) hashable ids of the episodes."""
        from sklearn.linear_model import LogisticRegression

        x, ok, lead = np.asarray(features), np.asarray(valid, bool), np.asarray(leaders).astype(int)
        y = np.zeros(ok.shape, bool)
        y[np.arange(len(lead)), lead] = True
        rows, labels = x[ok], y[ok]
        self.train_ids = frozenset(episode_ids)
        self.fitted = True
        # with no visible leader (or no visible follower) to learn from, every visible agent scores alike
        self.constant = bool(labels.all() or not labels.any())
        if not self.constant:
            self.model = LogisticRegression(C=self.c, max_iter=2000).fit(rows, labels)
        return self

    def scores(self, features, valid, episode_ids: Sequence):
        """Decision scores (E, N), -inf where invalid; refuses episodes it was trained on."""
        if not self.fitted:
            raise ValueError("the motion classifier is not fitted")
        overlap = self.train_ids.intersection(episode_ids)
        if overlap:
            raise ValueError(f"{len(overlap)} test episodes were used to train the motion classifier "
                             f"(e.g. {sorted(overlap)[:3]}): it is evaluated on held-out episodes only")
        x, ok = np.asarray(features), np.asarray(valid, bool)
        if self.constant:
            return np.where(ok, 0.0, -np.inf)
        s = self.model.decision_function(x.reshape(-1, x.shape[-1])).reshape(ok.shape)
        return np.where(ok, s, -np.inf)

    def predict(self, features, valid, episode_ids: Sequence):
        """(prediction (E,), confidence (E,), probabilities (E, N)): argmax and softmax of the scores.

        An episode with no valid agent gets the uniform 1/N (nothing was seen: chance).
        """
        s = self.scores(features, valid, episode_ids)
        m = np.max(s, axis=-1, keepdims=True)
        m = np.where(np.isfinite(m), m, 0.0)
        e = np.where(np.isfinite(s), np.exp(s - m), 0.0)
        tot = e.sum(-1, keepdims=True)
        prob = np.where(tot > 0, e / np.where(tot > 0, tot, 1.0), 1.0 / s.shape[-1])
        pred = np.argmax(prob, axis=-1)
        return pred, prob[np.arange(len(pred)), pred], prob
