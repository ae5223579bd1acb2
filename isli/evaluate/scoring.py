"""Scoring one batch of test rollouts: a row per episode with what the prober did and what its
estimator (or the motion classifier) concluded, and the posterior rows kept for the figures.

Every function takes the rollouts of one (prober, env setting, action repeat, N) condition and one trained
seed index `s`; `dt` is the sim step in s. Row k of a posterior is env step k + 1.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from isli.estimator.batch import posterior_to_end, recovery_times, tie_breaker
from isli.estimator.metrics import argmax_correct, brier_per_episode, first_stay_above
from isli.estimator.posterior import identify


def episode_uid(num_agents: int, v_max: float, seed: int, episode: int) -> int:
    """A readable id, unique per (N, v_max, seed, episode): NN VVV SS EEEEE (v in mm/s)."""
    return ((int(num_agents) * 1000 + int(round(v_max * 1000))) * 100 + int(seed)) * 100_000 + int(episode)


def episode_rows(condition: dict, ro, s: int, seed_label: int, dt: float) -> pd.DataFrame:
    """What every prober's episode reports whatever scores it: return, length, outcome, leader share, argmax q.

    condition: experiment, prober, env_setting, num_agents, action_repeat."""
    V, E = ro.v_max.size, ro.episode.size
    lengths = ro.length[s].reshape(-1)
    counts = ro.counts[s].reshape((V * E,) + ro.counts.shape[-2:])
    final_q = counts[np.arange(V * E), np.maximum(lengths - 1, 0)]
    leader = ro.leader[s].reshape(-1)
    q_tot = final_q.sum(-1)
    ar = condition["action_repeat"]
    return pd.DataFrame({
        "experiment": condition["experiment"], "prober": condition["prober"],
        "env_setting": condition["env_setting"], "num_agents": condition["num_agents"],
        "v_max": np.repeat(ro.v_max.astype(float).round(6), E), "seed": seed_label,
        "episode": np.tile(ro.episode, V), "leader": leader,
        "episode_return": ro.returns[s].reshape(-1).astype(float),
        "episode_length_s": lengths * dt, "reached_goal": ro.reached_goal[s].reshape(-1),
        "prober_lost": ro.prober_lost[s].reshape(-1),
        "leader_share": np.where(q_tot > 0, final_q[np.arange(V * E), leader] / np.maximum(q_tot, 1), 0.0),
        "argmax_correct": argmax_correct(final_q.astype(float), leader),
        "action_repeat": ar, "control_hz": 1.0 / (dt * ar),
    })


def estimator_posterior(ro, s: int, likelihood, temperature: float, tie_parts: tuple, *, mode: str):
    """(posterior (V*E, K, N), visible (V*E, K, N), Identification) of seed s's test episodes."""
    V, E = ro.v_max.size, ro.episode.size
    prop = ro.proportions[s].reshape((V * E,) + ro.counts.shape[-2:])
    vis = ro.visible[s].reshape(prop.shape)
    post = posterior_to_end(likelihood, prop, vis, ro.length[s].reshape(-1), temperature, mode=mode)
    return post, vis, identify(post, tie_breaker(*tie_parts))


def estimator_rows(rows: pd.DataFrame, ro, s: int, post, ident, threshold: float, dt: float,
                   hide_step: int) -> pd.DataFrame:
    """`rows` (episode_rows) with the estimator's verdict: prediction, confidence, time to identification,
    Brier, and, under disconnection (hide_step >= 0), the posterior's recovery after the agents vanish."""
    n = ro.counts.shape[-1]
    leader = ro.leader[s].reshape(-1)
    p_true = post[np.arange(len(leader)), :, leader]
    step = first_stay_above(p_true, threshold)
    found = step < post.shape[1]
    rows["prediction"] = ident.prediction
    rows["confidence"] = ident.confidence
    rows["correct"] = ident.prediction == leader
    rows["identified"] = found
    rows["time_to_id_s"] = np.where(found, (step + 1) * dt, np.inf)
    rows["brier"] = brier_per_episode(post[:, -1], leader)
    if hide_step >= 0:
        b, lo, rec = recovery_times(p_true, ro.length[s].reshape(-1), hide_step - 1, dt)
        rows["leader_posterior_before_hide"], rows["leader_posterior_min_after_hide"] = b, lo
        rows["recovery_time_s"] = rec
        hidden = ro.hidden[s].reshape(len(leader), n)
        rows["hidden_agents"] = [",".join(str(i) for i in np.flatnonzero(h)) for h in hidden]
    return rows


OTHER_POSTERIOR_COLUMNS = ("prediction", "confidence", "correct", "brier")
"""What an episode row also reports under each posterior mode but the evaluated one, as `<column>_<mode>`."""


def other_posterior_rows(rows: pd.DataFrame, ro, s: int, post, ident, mode: str) -> pd.DataFrame:
    """`rows` with the verdict of a second posterior `mode` on the same episodes and likelihood, side by side with the
    evaluated one (the paper's recursion beside Bayes' rule on the counts): prediction_<mode>, confidence_<mode>,
    correct_<mode>, brier_<mode>."""
    leader = ro.leader[s].reshape(-1)
    verdict = {"prediction": ident.prediction, "confidence": ident.confidence, "correct": ident.prediction == leader,
               "brier": brier_per_episode(post[:, -1], leader)}
    for column in OTHER_POSTERIOR_COLUMNS:
        rows[f"{column}_{mode}"] = verdict[column]
    return rows


def classifier_rows(rows: pd.DataFrame, leader, pred, conf, prob, threshold: float) -> pd.DataFrame:
    """`rows` with the motion classifier's verdict; it decides after watching the whole episode."""
    p_true = prob[np.arange(len(leader)), leader]
    found = p_true > threshold
    rows["prediction"], rows["confidence"], rows["correct"] = pred, conf, pred == leader
    rows["identified"] = found
    rows["time_to_id_s"] = np.where(found, rows["episode_length_s"], np.inf)
    rows["brier"] = brier_per_episode(prob, leader)
    return rows


def posterior_frame(condition: dict, uid: int, post_i, vis_i, leader: int, length: int, v: float, seed: int,
                    dt: float) -> pd.DataFrame:
    """The long table of one recorded episode's posterior: a row per (step, agent) for its first `length` steps."""
    n = post_i.shape[-1]
    k = int(max(length, 1))
    steps = np.arange(k)
    return pd.DataFrame({
        "experiment": condition["experiment"], "episode": uid,
        "step": np.repeat(steps + 1, n), "time_s": np.repeat((steps + 1) * dt, n),
        "agent": np.tile(np.arange(n), k), "posterior": post_i[:k].reshape(-1),
        "is_leader": np.tile(np.arange(n) == leader, k), "visible": vis_i[:k].reshape(-1),
        "num_agents": condition["num_agents"], "v_max": v, "seed": seed,
        "prober": condition["prober"], "env_setting": condition["env_setting"],
        "action_repeat": condition["action_repeat"],
    })
