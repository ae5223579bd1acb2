"""Interaction features and the estimator's training set (paper, policy.tex "Final leader identification
task"): an agent's share of the interactions, at a time on a fixed horizon.

Choices the paper leaves open
-----------------------------
* Feature: ``feature="raw"`` gives x_i = R_i / sum_{visible} R, agent i's share of the interactions with
  the visible agents; ``feature="scaled"`` gives N_vis * x_i, the share relative to the average visible
  agent (1 = average). Neither is a default here: the caller passes ``eval.estimator.feature``
  (isli/evaluate/schema.py: scaled, 1.5 points more accurate on the trained prober's own data).
  Before any interaction every visible agent gets the uniform value (1/N_vis, or 1 for "scaled"), so
  that step carries no evidence; shares are renormalised over the visible agents, so counts q may be
  passed in place of R.
* Time: a fixed horizon in steps maps step k to k / (horizon - 1) in [0, 1], and ``time_scale="sqrt"``
  takes its square root, because interactions accrue ~ k and the densities change fastest early; the
  horizon is fixed because the estimator runs online without knowing when its episode will end, and
  steps past it use the last time column.
The measurements behind both choices (synthetic episodes with a known answer, and the trained prober's
interactions): bench/RESULTS.md, "The estimator's feature, time axis and posterior".
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pandas as pd

from isli.estimator.names import FEATURES, TIME_SCALES


# --------------------------------------------------------------------------------------------------
# Features
# --------------------------------------------------------------------------------------------------
def visible_shares(counts, mask=None) -> np.ndarray:
    """q_i / sum_visible q over the last axis, (..., N), in the input's float type (float64 for integer counts):
    isli.env.contact.visible_share on the host, for recorded counts. 0 for hidden agents, and for every agent
    before any interaction (never 0/0)."""
    q = np.asarray(counts)
    q = q if np.issubdtype(q.dtype, np.floating) else q.astype(np.float64)
    q = q if mask is None else np.where(np.asarray(mask, dtype=bool), q, 0.0)
    total = q.sum(axis=-1, keepdims=True)
    return q / np.where(total > 0, total, 1.0)


def interaction_feature(proportions, mask=None, *, feature: str) -> np.ndarray:
    """Per-agent feature from shares R (or counts q): (..., N) -> (..., N); 0 where hidden."""
    if feature not in FEATURES:
        raise ValueError(f"feature must be one of {FEATURES}, got {feature!r}")
    r = np.asarray(proportions, dtype=np.float64)
    vis = np.ones(r.shape, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    share = visible_shares(r, vis)
    n_vis = vis.sum(axis=-1, keepdims=True).astype(np.float64)
    share = np.where(share.sum(axis=-1, keepdims=True) > 0, share, 1.0 / np.maximum(n_vis, 1.0))
    x = share * n_vis if feature == "scaled" else share
    return np.where(vis, x, 0.0)


def check_proportions(r: np.ndarray, name: str = "proportions") -> None:
    if not np.all(np.isfinite(r)):
        raise ValueError(f"{name} must be finite; found NaN or inf")
    if np.any(r < 0):
        raise ValueError(f"{name} must be >= 0; found min {r.min()!r}")


# --------------------------------------------------------------------------------------------------
# Dataset
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class InteractionDataset:
    """Rows (one per visible agent per kept step) for fitting the likelihood.

    step:        (M,) int   step index k within its episode
    time:        (M,) float the likelihood's time coordinate: sqrt(k / (horizon - 1)) ("sqrt")
                           or k / (horizon - 1) ("linear")
    proportion:  (M,) float R_i renormalised over the visible agents (0 before any interaction)
    feature:     (M,) float the fitted feature (see ``feature_name``)
    is_leader:   (M,) bool
    episode:     (M,) int   episode index
    num_visible: (M,) int   visible agents at that step
    horizon:     episode length the time axis spans: step horizon - 1 is time 1 (default: longest episode)
    feature_name: "scaled" (N_vis * share) or "raw" (share)
    time_scale:  "sqrt" or "linear"
    """

    step: np.ndarray
    time: np.ndarray
    proportion: np.ndarray
    feature: np.ndarray
    is_leader: np.ndarray
    episode: np.ndarray
    num_visible: np.ndarray
    horizon: int
    feature_name: str = "raw"
    time_scale: str = "sqrt"

    def __len__(self) -> int:
        return int(self.step.shape[0])

    def to_frame(self) -> pd.DataFrame:
        """The rows as a DataFrame."""
        return pd.DataFrame({f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                             if isinstance(getattr(self, f.name), np.ndarray)})


def _as_episode_list(x, name: str) -> list[np.ndarray]:
    if isinstance(x, np.ndarray) or not isinstance(x, (list, tuple)):
        arr = np.asarray(x)
        if arr.ndim != 3:
            raise ValueError(f"{name} must be (E, K, N) or a list of (K, N) arrays; got shape {arr.shape}")
        return [arr[e] for e in range(arr.shape[0])]
    out = [np.asarray(a) for a in x]
    for e, a in enumerate(out):
        if a.ndim != 2:
            raise ValueError(f"{name}[{e}] must be (K, N); got shape {a.shape}")
    return out


def _check_dataset_inputs(proportions, leaders, masks, num_agents, horizon, feature, step_stride, time_scale):
    """The episodes as lists, checked: (proportions, leaders (E,), masks, num_agents (E,) or None, horizon)."""
    if feature not in FEATURES:
        raise ValueError(f"feature must be one of {FEATURES}, got {feature!r}")
    if time_scale not in TIME_SCALES:
        raise ValueError(f"time_scale must be one of {TIME_SCALES}, got {time_scale!r}")
    if int(step_stride) < 1:
        raise ValueError(f"step_stride must be >= 1, got {step_stride!r}")
    eps = _as_episode_list(proportions, "proportions")
    if len(eps) == 0:
        raise ValueError("no episodes: proportions is empty (E = 0)")
    leaders = np.asarray(leaders).reshape(-1)
    if leaders.shape[0] != len(eps):
        raise ValueError(f"leaders has {leaders.shape[0]} entries but there are {len(eps)} episodes")
    mks = [None] * len(eps) if masks is None else _as_episode_list(masks, "masks")
    if len(mks) != len(eps):
        raise ValueError(f"masks has {len(mks)} episodes but proportions has {len(eps)}")
    if num_agents is not None:
        num_agents = np.asarray(num_agents).reshape(-1)
        if num_agents.shape[0] != len(eps):
            raise ValueError(f"num_agents has {num_agents.shape[0]} entries "
                             f"but there are {len(eps)} episodes")
    lengths = [a.shape[0] for a in eps]
    for e, k_e in enumerate(lengths):
        if k_e == 0:
            raise ValueError(f"episode {e} has K = 0 steps")
    if horizon is None:
        horizon = max(lengths)
    if int(horizon) < 1:
        raise ValueError(f"horizon must be >= 1, got {horizon!r}")
    return eps, leaders, mks, num_agents, int(horizon)


def _episode_rows(e: int, r, m, n_real, lead: int, feature: str, step_stride: int) -> dict:
    """The dataset's columns for episode e: one row per visible agent and kept step."""
    k_e, n_e = r.shape
    if n_e == 0:
        raise ValueError(f"episode {e} has N = 0 agents")
    r = r.astype(np.float64)
    check_proportions(r, f"proportions[{e}]")
    vis = np.ones((k_e, n_e), dtype=bool) if m is None else np.asarray(m, dtype=bool)
    if vis.shape != r.shape:
        raise ValueError(f"masks[{e}] has shape {vis.shape}, proportions[{e}] has {r.shape}")
    if n_real is not None:
        if not 1 <= n_real <= n_e:
            raise ValueError(f"num_agents[{e}] = {n_real} is outside [1, {n_e}]")
        vis = vis & (np.arange(n_e) < n_real)[None, :]
        n_e = n_real
    if not 0 <= lead < n_e:
        raise ValueError(f"leaders[{e}] = {lead} is outside [0, {n_e})")
    share = interaction_feature(r, vis, feature="raw")
    share = np.where((np.where(vis, r, 0.0).sum(-1, keepdims=True) > 0) & vis, share, 0.0)
    x = interaction_feature(r, vis, feature=feature)
    keep = np.zeros(k_e, dtype=bool)
    keep[::int(step_stride)] = True
    kk, ii = np.nonzero(vis & keep[:, None])
    return {"step": kk.astype(np.int64), "proportion": share[kk, ii], "feature": x[kk, ii], "is_leader": ii == lead,
            "episode": np.full(kk.shape, e, dtype=np.int64), "num_visible": vis.sum(-1)[kk].astype(np.int64)}


def dataset_from_episodes(proportions, leaders, masks=None, num_agents=None, horizon: int | None = None, *,
                          feature: str, step_stride: int = 1,
                          time_scale: str = "sqrt") -> InteractionDataset:
    """Rows over visible agents from episodes: proportions (E, K, N) or a list of (K_e, N_e).

    masks: same layout as proportions (True = visible), or None for all visible.
    num_agents: (E,) real swarm sizes when episodes are padded to a common N; agents with index
        >= num_agents[e] are treated as absent.
    step_stride: keep every step_stride-th step (rows of one episode are strongly correlated;
        1000 episodes x 2000 steps x 19 agents is 38M rows).
    """
    eps, leaders, mks, num_agents, horizon = _check_dataset_inputs(proportions, leaders, masks, num_agents, horizon,
                                                                   feature, step_stride, time_scale)
    per_episode = [_episode_rows(e, r, m, None if num_agents is None else int(num_agents[e]), int(leaders[e]),
                                 feature, step_stride) for e, (r, m) in enumerate(zip(eps, mks))]
    data = {k: np.concatenate([rows[k] for rows in per_episode]) for k in per_episode[0]}
    if data["step"].shape[0] == 0:
        raise ValueError("the dataset is empty: no visible agent in any kept step")
    data["time"] = step_time(data["step"], horizon, time_scale)
    return InteractionDataset(horizon=horizon, feature_name=feature, time_scale=time_scale, **data)


def step_time(step, horizon: int, time_scale: str = "sqrt") -> np.ndarray:
    if time_scale not in TIME_SCALES:
        raise ValueError(f"time_scale must be one of {TIME_SCALES}, got {time_scale!r}")
    frac = np.asarray(step, dtype=np.float64) / max(horizon - 1, 1)
    return np.sqrt(frac) if time_scale == "sqrt" else frac


