"""What an env setting lets interaction reveal: the upper bound for any prober (no learning involved).

For one (env setting, N, v_max) it measures, on the same episodes (common random numbers):

* oracle probers (isli.probers.scripted: pursuit, station-keeping, interception) that are told who the
  leader is: the fraction of steps in contact, the leader's share of all interactions, and how often the
  most-touched agent is the leader ("argmax q"). The best of them, `oracle_bound`, bounds the
  identification table from above.
* the push response: the station-keeping oracle aimed at the leader, and aimed at a follower,
  against a ghost that never touches anyone. The same swarm evolves identically until first
  contact, so the shift of the *other* agents `response_s` after first contact (mean distance
  from where they are in the ghost's episode) is what the push did. Cohen's d of leader-aimed
  against follower-aimed shifts says how much more a push on the leader moves the swarm.
* the passive motion classifier (isli.probers.motion): how visible the leader is without touching anyone.
"""
from __future__ import annotations

from dataclasses import dataclass

import jax
import numpy as np

from isli.probers.motion import MotionClassifier, motion_features
from isli.env.params import EnvParams
from isli.estimator.metrics import argmax_correct, leader_share
from isli.evaluate.rollout import Rollouts, evaluate_policy
from isli.probers.names import ORACLES
from isli.probers.policy import scripted_policy



@dataclass(frozen=True)
class Probe:
    """One row's conditions: episodes per prober, the seed of their keys, the response window."""

    episodes: int = 64
    seed: int = 1
    response_s: float = 2.0


def final_counts(r: Rollouts):
    """Final cumulative interaction counts (E, N) and leaders (E,) of a one-seed, one-speed rollout."""
    return r.counts[0, 0, :, -1].astype(np.float64), r.leader[0, 0].astype(int)


def contact_fraction(r: Rollouts):
    """Fraction of each episode's live steps with any interaction (E,)."""
    counts = r.counts[0, 0].astype(np.int64)  # (E, K, N) cumulative
    step_q = np.diff(counts, axis=1, prepend=0).sum(-1) > 0
    alive = r.alive[0, 0]
    return (step_q & alive).sum(-1) / np.maximum(alive.sum(-1), 1)


def cohens_d(a, b) -> float:
    """(mean a - mean b) / pooled standard deviation; nan when either sample has < 2 values."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if a.size < 2 or b.size < 2:
        return float("nan")
    pooled = np.sqrt(((a.size - 1) * a.var(ddof=1) + (b.size - 1) * b.var(ddof=1)) / (a.size + b.size - 2))
    return float((a.mean() - b.mean()) / pooled) if pooled > 0 else float("nan")


def push_shift(pushed: Rollouts, ghost: Rollouts, target, window: int):
    """Mean displacement (m) of the non-target agents `window` steps after first contact, relative to
    the ghost's episode (E,); nan where contact never came or the episode ended before the window."""
    p, g = pushed.observed[0, 0], ghost.observed[0, 0]  # (E, K, N, 2), noise-free when obs_noise_std = 0
    touched = pushed.counts[0, 0].sum(-1) > 0  # (E, K)
    first = np.where(touched.any(-1), touched.argmax(-1), -1)
    at = first + window
    alive_both = pushed.alive[0, 0] & ghost.alive[0, 0]
    e_idx = np.arange(p.shape[0])
    ok = (first >= 0) & (at < p.shape[1])
    at_c = np.clip(at, 0, p.shape[1] - 1)
    ok &= alive_both[e_idx, at_c]
    shift = np.linalg.norm(p[e_idx, at_c] - g[e_idx, at_c], axis=-1)  # (E, N)
    others = np.arange(p.shape[2])[None] != np.asarray(target)[:, None]
    mean_shift = (shift * others).sum(-1) / others.sum(-1)
    return np.where(ok, mean_shift, np.nan)


def passive_classifier_accuracy(passive: Rollouts, params: EnvParams, stride: int = 10) -> float:
    """Held-out accuracy of the motion classifier on the ghost's episodes: fit on the first half, test
    on the second."""
    obs, vis, alive = passive.observed[0, 0], passive.visible[0, 0], passive.alive[0, 0]
    feats, valid = motion_features(obs, vis, alive, stride=stride, dt=float(params.dt))
    leaders = passive.leader[0, 0]
    half = len(leaders) // 2
    if half < 1:
        return float("nan")
    ids = list(passive.episode)
    mc = MotionClassifier().fit(feats[:half], valid[:half], leaders[:half], ids[:half])
    pred, _, _ = mc.predict(feats[half:], valid[half:], ids[half:])
    return float((pred == leaders[half:]).mean())


def identifiability_row(params: EnvParams, v_max: float, probe: Probe = Probe()) -> dict:
    """Every measure of the module docstring for one env at one speed (one dict, a table row)."""
    key = jax.random.PRNGKey(probe.seed)

    def run(kind, observed=False, **options):
        policy = scripted_policy(kind, params, **options)
        return evaluate_policy(policy, None, params, [v_max], probe.episodes, key, batch_size=probe.episodes,
                               record_observed=observed)

    row = {"chance": 1.0 / params.num_agents}
    for kind in ORACLES:
        r = run(kind, observed=kind == "oracle_station")
        q, lead = final_counts(r)
        row[f"{kind}_contact"] = float(contact_fraction(r).mean())
        row[f"{kind}_share"] = float(leader_share(q, lead).mean())
        row[f"{kind}_accuracy"] = float(argmax_correct(q, lead).mean())
        if kind == "oracle_station":
            on_leader, leaders = r, lead
    row["oracle_bound"] = max(row[f"{kind}_accuracy"] for kind in ORACLES)
    chaser_q, chaser_lead = final_counts(run("motion_chaser"))
    row["motion_chaser_share"] = float(leader_share(chaser_q, chaser_lead).mean())
    row["motion_chaser_accuracy"] = float(argmax_correct(chaser_q, chaser_lead).mean())
    ghost = run("passive", observed=True)
    on_follower = run("oracle_station", observed=True, aim_follower=True)
    window = int(round(probe.response_s / float(params.dt)))
    shift_l = push_shift(on_leader, ghost, leaders, window)
    shift_f = push_shift(on_follower, ghost, (leaders + 1) % params.num_agents, window)
    row["push_shift_leader_m"] = float(np.nanmean(shift_l)) if np.isfinite(shift_l).any() else float("nan")
    row["push_shift_follower_m"] = float(np.nanmean(shift_f)) if np.isfinite(shift_f).any() else float("nan")
    row["push_response_d"] = cohens_d(shift_l, shift_f)
    row["passive_classifier_accuracy"] = passive_classifier_accuracy(ghost, params)
    return row
