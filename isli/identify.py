"""Bayesian leader estimator with a Gaussian-KDE likelihood (paper, policy.tex "Final leader
identification task"; sim_results.tex "Leader identification").

Pipeline::

    episodes (R[k, i], visibility V[k, i], leader) --dataset_from_episodes--> InteractionDataset
    --fit_likelihood--> KDELikelihood (a tabulated log f_L - log f_F on a (time, feature) grid)
    --posterior / posterior_batch--> p(L_k = j | q_{0:k}) per step  --identify--> prediction, confidence
    --accuracy / brier_score / expected_calibration_error / time_to_identification (isli.metrics)--> metrics

Shapes: E episodes, K steps, N agents (the prober is not an agent here).

Choices the paper leaves open, and what this module does
--------------------------------------------------------
* Feature (``feature="raw"``, the default): x_i = R_i / sum_{visible} R, agent i's share of the
  interactions with the visible agents. ``feature="scaled"`` gives N_vis * x_i, the share relative
  to the average visible agent (1 = average; its mean over the visible agents is 1 for every N).
  Scaling looks like the way to let one likelihood serve every N, because it keeps the followers on
  one scale. It also widens their spread ~ N (Var ~ N / #interactions), though, and moves the
  leader's value with N. On synthetic episodes (tests/test_identify.py's generator and its fit
  settings, 600 held-out episodes each, likelihood fit on two swarm sizes) the two features tied
  when the test N was
  inside the training range. Trained on N = 10 and 15 and tested on N = 19 (the paper's setting),
  they tied too: 0.66 vs 0.64 with the recursion, 0.74 vs 0.74 with the snapshot. Tested far
  outside it (trained on N = 5 and 7, tested on N = 19), raw won: 0.64 vs 0.52 for a prober that
  favours the leader 3:1, and 0.97 vs 0.43 for a prober that puts a fixed 25% of its interactions
  on the leader, whose raw share is then the same for every N. So raw is the default, and
  ``scaled`` stays one argument away; compare them on the trained prober's own data. Before any
  interaction (sum R = 0) every visible agent gets the uniform value (1/N_vis, or 1 for
  "scaled"), so that step carries no evidence. Shares are renormalised over the visible agents, so
  raw counts q can be passed in place of R: only ratios matter.
* Time: a fixed horizon in steps (default the longest training episode) maps step k to
  k / (horizon - 1) in [0, 1], then ``time_scale="sqrt"`` (default) takes its square root. The
  horizon is fixed rather than per-episode K because episodes end early at the goal and the
  estimator runs online without knowing when its episode will end; steps past the horizon use the
  last time column. Why time matters: a young episode's shares are noise (one interaction gives one
  agent x = N) and late shares are concentrated, so the densities depend strongly on k. Why sqrt:
  interactions accrue ~ k and the densities change fastest early, so one KDE bandwidth on a linear
  axis smears later, more decisive evidence into the first steps. On synthetic data with a known
  answer (a single interaction at step 0, true posterior 3/8 for that agent) the linear axis gave
  0.93 and the sqrt axis 0.39 (raw feature), with the same final accuracy.
* Conditioning on time: one 2-D Gaussian KDE per class over (time, feature), each time column then
  normalised over the feature to give f(x | t) = f(t, x) / int f(t, x') dx'. Compared with 1-D KDEs
  per time bin this shares data between neighbouring times (smooth in t, no bin edges, no empty
  bins) and the column normalisation removes any difference in the two classes' time marginals
  (masking can make them differ). ``time_bins=1`` gives the unconditioned 1-D likelihood. The
  feature is reflected at 0 (x >= 0; never-interacted agents sit exactly at 0), so the KDE loses no
  mass across the boundary.
* Floor: f~ = (1 - epsilon) f(x | t) + epsilon / (x_max - x_min): an epsilon mass spread uniformly
  over the grid, so the log ratio is finite and bounded everywhere.
  Where neither class has data (their mean density is below the floor's level), the table holds
  the nearest supported log ratio of the same time row instead of the floors' ratio of ~1.
* Posterior: ``mode="recursive"`` (default) is the paper's literal recursion, where the posterior
  becomes the prior. ``mode="snapshot"`` is Bayes' rule with the fixed prior p(L_0) and the
  likelihood of the current cumulative feature. With the raw feature, across the 12 synthetic
  settings above (3 probers, including an uninformative one; 2 training ranges; 2 test sizes), the
  snapshot was never less accurate than the recursion and matched the argmax of the final share.
  At temperature 1 its ECE was lower in 11 of the 12 (median 0.03, against 0.36 for the
  recursion). The exception was the far extrapolation with the focused prober: 0.25 against 0.03.
  See ``posterior``.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pandas as pd
from scipy import special, stats
from scipy.optimize import minimize_scalar

from isli.metrics import accuracy, brier_score, expected_calibration_error, time_to_identification_batch

FEATURES = ("scaled", "raw")
TIME_SCALES = ("sqrt", "linear")


# --------------------------------------------------------------------------------------------------
# Features
# --------------------------------------------------------------------------------------------------
def interaction_feature(proportions, mask=None, feature: str = "raw") -> np.ndarray:
    """Per-agent feature from shares R (or counts q): (..., N) -> (..., N); 0 where hidden."""
    if feature not in FEATURES:
        raise ValueError(f"feature must be one of {FEATURES}, got {feature!r}")
    r = np.asarray(proportions, dtype=np.float64)
    vis = np.ones(r.shape, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    r = np.where(vis, r, 0.0)
    total = r.sum(axis=-1, keepdims=True)
    n_vis = vis.sum(axis=-1, keepdims=True).astype(np.float64)
    safe_total = np.where(total > 0, total, 1.0)
    share = np.where(total > 0, r / safe_total, 1.0 / np.maximum(n_vis, 1.0))
    x = share * n_vis if feature == "scaled" else share
    return np.where(vis, x, 0.0)


def _check_proportions(r: np.ndarray, name: str = "proportions") -> None:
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


def dataset_from_episodes(proportions, leaders, masks=None, num_agents=None, horizon: int | None = None,
                          feature: str = "raw", step_stride: int = 1,
                          time_scale: str = "sqrt") -> InteractionDataset:
    """Rows over visible agents from episodes: proportions (E, K, N) or a list of (K_e, N_e).

    masks: same layout as proportions (True = visible), or None for all visible.
    num_agents: (E,) real swarm sizes when episodes are padded to a common N; agents with index
        >= num_agents[e] are treated as absent.
    step_stride: keep every step_stride-th step (rows of one episode are strongly correlated;
        1000 episodes x 2000 steps x 19 agents is 38M rows).
    """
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
    horizon = int(horizon)
    cols = {k: [] for k in ("step", "proportion", "feature", "is_leader", "episode", "num_visible")}
    for e, (r, m) in enumerate(zip(eps, mks)):
        k_e, n_e = r.shape
        if k_e == 0:
            raise ValueError(f"episode {e} has K = 0 steps")
        if n_e == 0:
            raise ValueError(f"episode {e} has N = 0 agents")
        r = r.astype(np.float64)
        _check_proportions(r, f"proportions[{e}]")
        vis = np.ones((k_e, n_e), dtype=bool) if m is None else np.asarray(m, dtype=bool)
        if vis.shape != r.shape:
            raise ValueError(f"masks[{e}] has shape {vis.shape}, proportions[{e}] has {r.shape}")
        if num_agents is not None:
            n_real = int(num_agents[e])
            if not 1 <= n_real <= n_e:
                raise ValueError(f"num_agents[{e}] = {n_real} is outside [1, {n_e}]")
            vis = vis & (np.arange(n_e) < n_real)[None, :]
            n_e = n_real
        lead = int(leaders[e])
        if not 0 <= lead < n_e:
            raise ValueError(f"leaders[{e}] = {lead} is outside [0, {n_e})")
        share = interaction_feature(r, vis, "raw")
        share = np.where((np.where(vis, r, 0.0).sum(-1, keepdims=True) > 0) & vis, share, 0.0)
        x = interaction_feature(r, vis, feature)
        keep = np.zeros(k_e, dtype=bool)
        keep[::int(step_stride)] = True
        sel = vis & keep[:, None]
        kk, ii = np.nonzero(sel)
        cols["step"].append(kk.astype(np.int64))
        cols["proportion"].append(share[kk, ii])
        cols["feature"].append(x[kk, ii])
        cols["is_leader"].append(ii == lead)
        cols["episode"].append(np.full(kk.shape, e, dtype=np.int64))
        cols["num_visible"].append(vis.sum(-1)[kk].astype(np.int64))
    data = {k: np.concatenate(v) for k, v in cols.items()}
    if data["step"].shape[0] == 0:
        raise ValueError("the dataset is empty: no visible agent in any kept step")
    data["time"] = _time_of_step(data["step"], horizon, time_scale)
    return InteractionDataset(horizon=horizon, feature_name=feature, time_scale=time_scale, **data)


def _time_of_step(step, horizon: int, time_scale: str = "sqrt") -> np.ndarray:
    if time_scale not in TIME_SCALES:
        raise ValueError(f"time_scale must be one of {TIME_SCALES}, got {time_scale!r}")
    frac = np.asarray(step, dtype=np.float64) / max(horizon - 1, 1)
    return np.sqrt(frac) if time_scale == "sqrt" else frac


# --------------------------------------------------------------------------------------------------
# Likelihood
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class KDELikelihood:
    """Tabulated likelihoods on a regular (time, feature) grid; evaluation is bilinear interpolation.

    time_grid:    (T,) in [0, 1], the time coordinate (see ``time_scale``); T = 1: not conditioned
    feature_grid: (X,) regular, from 0 to the largest training feature (or feature_max)
    log_leader:   (T, X) log f_L(x | t), floored
    log_follower: (T, X) log f_F(x | t), floored
    log_ratio_table: (T, X) log_leader - log_follower where supported; elsewhere the nearest
                     supported value in the same time row (see ``fit_likelihood``)
    supported:    (T, X) bool, where the training data outweigh the floor (all True if not given)
    Values outside the grid are clamped to its edge.
    """

    time_grid: np.ndarray
    feature_grid: np.ndarray
    log_leader: np.ndarray
    log_follower: np.ndarray
    log_ratio_table: np.ndarray
    horizon: int
    supported: np.ndarray | None = None
    feature_name: str = "raw"
    time_scale: str = "sqrt"
    epsilon: float = 1e-3
    n_leader: int = 0
    n_follower: int = 0

    def __post_init__(self):
        t, x = np.asarray(self.time_grid, np.float64), np.asarray(self.feature_grid, np.float64)
        tab = np.asarray(self.log_ratio_table, np.float64)
        if t.ndim != 1 or x.ndim != 1 or t.size < 1 or x.size < 2:
            raise ValueError(f"grids must be 1-D with T >= 1, X >= 2; got {t.shape}, {x.shape}")
        if tab.shape != (t.size, x.size):
            raise ValueError(f"log_ratio_table has shape {tab.shape}, expected {(t.size, x.size)}")
        for name, g in (("time_grid", t), ("feature_grid", x)):
            d = np.diff(g)
            if d.size and not (np.all(d > 0) and np.allclose(d, d[0], rtol=1e-9, atol=0)):
                raise ValueError(f"{name} must be increasing and evenly spaced; got {g!r}")
        if not np.all(np.isfinite(tab)):
            raise ValueError("log_ratio_table must be finite")
        if self.feature_name not in FEATURES:
            raise ValueError(f"feature_name must be one of {FEATURES}, got {self.feature_name!r}")
        if self.time_scale not in TIME_SCALES:
            raise ValueError(f"time_scale must be one of {TIME_SCALES}, got {self.time_scale!r}")
        for name in ("time_grid", "feature_grid", "log_leader", "log_follower", "log_ratio_table"):
            a = np.array(getattr(self, name), dtype=np.float64)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        sup = np.ones(tab.shape, bool) if self.supported is None else np.array(self.supported, bool)
        if sup.shape != tab.shape:
            raise ValueError(f"supported has shape {sup.shape}, expected {tab.shape}")
        sup.setflags(write=False)
        object.__setattr__(self, "supported", sup)

    @classmethod
    def from_table(cls, time_grid, feature_grid, log_ratio_table, horizon: int,
                   feature_name: str = "raw", time_scale: str = "sqrt") -> "KDELikelihood":
        """A likelihood from a hand-set log-ratio table (log_leader = table, log_follower = 0)."""
        tab = np.asarray(log_ratio_table, np.float64)
        return cls(time_grid=time_grid, feature_grid=feature_grid, log_leader=tab,
                   log_follower=np.zeros_like(tab), log_ratio_table=tab, horizon=int(horizon),
                   feature_name=feature_name, time_scale=time_scale, epsilon=0.0)

    def log_ratio(self, time, feature) -> np.ndarray:
        """log f_L(x | t) - log f_F(x | t) at broadcast (time, feature), by bilinear interpolation."""
        return _bilinear(self.time_grid, self.feature_grid, self.log_ratio_table,
                         np.asarray(time, np.float64), np.asarray(feature, np.float64))

    def time_of_step(self, step) -> np.ndarray:
        """The likelihood's time coordinate for step indices."""
        return _time_of_step(step, self.horizon, self.time_scale)

    def save(self, path) -> None:
        """Write to an .npz file (numpy appends ".npz" to a path without it)."""
        np.savez(path, time_grid=self.time_grid, feature_grid=self.feature_grid,
                 log_leader=self.log_leader, log_follower=self.log_follower,
                 log_ratio_table=self.log_ratio_table, supported=self.supported,
                 horizon=np.int64(self.horizon),
                 feature_name=np.str_(self.feature_name), time_scale=np.str_(self.time_scale),
                 epsilon=np.float64(self.epsilon),
                 n_leader=np.int64(self.n_leader), n_follower=np.int64(self.n_follower))

    @classmethod
    def load(cls, path) -> "KDELikelihood":
        """Read a file written by ``save``."""
        with np.load(path, allow_pickle=False) as z:
            return cls(time_grid=z["time_grid"], feature_grid=z["feature_grid"],
                       log_leader=z["log_leader"], log_follower=z["log_follower"],
                       log_ratio_table=z["log_ratio_table"], supported=z["supported"],
                       horizon=int(z["horizon"]),
                       feature_name=str(z["feature_name"]), time_scale=str(z["time_scale"]),
                       epsilon=float(z["epsilon"]),
                       n_leader=int(z["n_leader"]), n_follower=int(z["n_follower"]))


def _axis_weights(grid: np.ndarray, v: np.ndarray):
    """Lower index and weight of v on a regular grid (clamped to the ends)."""
    n = grid.shape[0]
    if n == 1:
        i0 = np.zeros(v.shape, dtype=np.intp)
        return i0, i0, np.zeros(v.shape)
    u = np.clip((v - grid[0]) / (grid[1] - grid[0]), 0.0, n - 1)
    i0 = np.minimum(u.astype(np.intp), n - 2)
    return i0, i0 + 1, u - i0


def _bilinear(tg, xg, tab, t, x) -> np.ndarray:
    t, x = np.broadcast_arrays(t, x)
    ti0, ti1, wt = _axis_weights(tg, t)
    xi0, xi1, wx = _axis_weights(xg, x)
    a = tab[ti0, xi0] * (1 - wx) + tab[ti0, xi1] * wx
    b = tab[ti1, xi0] * (1 - wx) + tab[ti1, xi1] * wx
    return a * (1 - wt) + b * wt


def _subsample(rng, idx: np.ndarray, max_points: int) -> np.ndarray:
    return idx if idx.size <= max_points else rng.choice(idx, size=max_points, replace=False)


def _conditional_density(points: np.ndarray, tg: np.ndarray, xg: np.ndarray, bandwidth) -> np.ndarray:
    """f(x | t) on the grid, (T, X), from a KDE of points (2, n) = (time, feature); x reflected at 0."""
    try:
        if tg.size == 1:
            kde = stats.gaussian_kde(points[1], bw_method=bandwidth)
            dens = (kde(xg) + kde(-xg))[None, :]
        else:
            kde = stats.gaussian_kde(points, bw_method=bandwidth)
            tt, xx = np.meshgrid(tg, xg, indexing="ij")
            q = np.stack([tt.ravel(), xx.ravel()])
            qr = np.stack([tt.ravel(), -xx.ravel()])
            dens = (kde(q) + kde(qr)).reshape(tt.shape)
    except np.linalg.LinAlgError as err:
        raise ValueError("KDE failed: the (time, feature) data of a class are degenerate "
                         "(zero variance or collinear); add varied episodes") from err
    col = np.trapezoid(dens, xg, axis=1)[:, None]
    return np.where(col > 0, dens / np.where(col > 0, col, 1.0), 0.0)


def _fill_unsupported(table: np.ndarray, supported: np.ndarray) -> np.ndarray:
    """Per time row, replace unsupported cells by the nearest supported cell's value (along x)."""
    out = table.copy()
    cols = np.arange(table.shape[1])
    for i in range(table.shape[0]):
        s = np.flatnonzero(supported[i])
        if s.size == 0 or s.size == cols.size:
            continue
        pos = np.clip(np.searchsorted(s, cols), 1, max(s.size - 1, 1))
        lo, hi = s[pos - 1], s[np.minimum(pos, s.size - 1)]
        near = np.where(np.abs(cols - lo) <= np.abs(hi - cols), lo, hi)
        out[i] = table[i, near]
    return out


def fit_likelihood(dataset: InteractionDataset, time_bins: int = 24, grid_size: int = 96,
                   max_points: int = 4000, bandwidth: float | str | None = None, seed: int = 0,
                   epsilon: float = 1e-3, feature_max: float | None = None) -> KDELikelihood:
    """Fit leader and follower KDEs over (time, feature) and tabulate their floored log ratio.

    time_bins: T time nodes on [0, 1] (1 = no conditioning on time).
    grid_size: X feature nodes on [0, feature_max] (default: the largest feature in the data).
    max_points: rows per class kept (uniformly at random) for the KDE, for speed.
    bandwidth: scipy's bw_method (None = Scott's rule; a float is a factor on the data covariance).
    epsilon: mass of the uniform floor mixed into each conditional density.

    Support: where the two classes' mean (unfloored) density is below the floor's own level,
    epsilon / (x_max - x_min), the data say nothing and the floored ratio falls back towards 0; there
    the table takes the log ratio of the nearest supported feature value in the same time row
    instead (constant extrapolation). Without it an agent far above every training share (a larger
    swarm, a more focused prober) would get less evidence than one at the edge of the data.
    """
    if len(dataset) == 0:
        raise ValueError("the dataset is empty (0 rows)")
    if int(time_bins) < 1:
        raise ValueError(f"time_bins must be >= 1, got {time_bins!r}")
    if int(grid_size) < 2:
        raise ValueError(f"grid_size must be >= 2, got {grid_size!r}")
    if int(max_points) < 2:
        raise ValueError(f"max_points must be >= 2, got {max_points!r}")
    if not 0.0 < epsilon < 1.0:
        raise ValueError(f"epsilon must be in (0, 1), got {epsilon!r}")
    lead = np.flatnonzero(dataset.is_leader)
    foll = np.flatnonzero(~dataset.is_leader)
    if lead.size == 0:
        raise ValueError("the dataset has no leader rows (is_leader is all False)")
    if foll.size == 0:
        raise ValueError("the dataset has no follower rows (is_leader is all True)")
    if lead.size < 2 or foll.size < 2:
        raise ValueError(f"need >= 2 rows per class for a KDE; got {lead.size} leader, {foll.size} follower")
    x_max = float(dataset.feature.max()) if feature_max is None else float(feature_max)
    if not x_max > 0:
        raise ValueError(f"feature_max must be > 0, got {x_max!r}")
    tg = np.linspace(0.0, 1.0, int(time_bins)) if int(time_bins) > 1 else np.zeros(1)
    xg = np.linspace(0.0, x_max, int(grid_size))
    rng = np.random.default_rng(seed)
    pts = np.stack([dataset.time, dataset.feature])
    uniform = 1.0 / (xg[-1] - xg[0])
    dens, logs = [], []
    for idx in (lead, foll):
        sub = _subsample(rng, idx, int(max_points))
        dens.append(_conditional_density(pts[:, sub], tg, xg, bandwidth))
        logs.append(np.log((1.0 - epsilon) * dens[-1] + epsilon * uniform))
    supported = 0.5 * (dens[0] + dens[1]) >= epsilon * uniform
    table = _fill_unsupported(logs[0] - logs[1], supported)
    return KDELikelihood(time_grid=tg, feature_grid=xg, log_leader=logs[0], log_follower=logs[1],
                         log_ratio_table=table, supported=supported, horizon=dataset.horizon,
                         feature_name=dataset.feature_name, time_scale=dataset.time_scale,
                         epsilon=float(epsilon),
                         n_leader=int(min(lead.size, max_points)), n_follower=int(min(foll.size, max_points)))


# --------------------------------------------------------------------------------------------------
# Posterior
# --------------------------------------------------------------------------------------------------
def step_evidence(likelihood: KDELikelihood, proportions, mask=None) -> np.ndarray:
    """Per-step log evidence e[k, j] for "agent j is the leader": (..., K, N); 0 where hidden.

    With the agents' features conditionally independent given the leader,
        p(x_1..x_N | L = j) = f_L(x_j) prod_{i != j} f_F(x_i) = [f_L(x_j) / f_F(x_j)] prod_i f_F(x_i),
    and prod_i f_F(x_i) is the same for every j, so it cancels when the posterior is normalised:
    up to a constant, the evidence is the log ratio of agent j. A hidden agent's feature is not
    observed and marginalises out, so L = j hidden explains the data as well as "all followers": 0.
    """
    r = np.asarray(proportions, np.float64)
    vis = np.ones(r.shape, bool) if mask is None else np.asarray(mask, bool)
    x = interaction_feature(r, vis, likelihood.feature_name)
    t = likelihood.time_of_step(np.arange(r.shape[-2]))[:, None]
    return np.where(vis, likelihood.log_ratio(t, x), 0.0)


def _normalise_visible(acc: np.ndarray, vis: np.ndarray) -> np.ndarray:
    """softmax of acc over the visible agents (last axis); hidden -> 0; no visible agent -> all 0."""
    acc = np.where(vis, acc, -np.inf)
    m = acc.max(axis=-1, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    p = np.exp(acc - m)
    s = p.sum(axis=-1, keepdims=True)
    return np.where(s > 0, p / np.where(s > 0, s, 1.0), 0.0)


def _log_prior(prior, n: int, lead_shape) -> np.ndarray:
    if prior is None:
        return np.zeros(lead_shape + (n,))
    p = np.asarray(prior, np.float64)
    if p.shape[-1] != n:
        raise ValueError(f"prior has {p.shape[-1]} agents, proportions have N = {n}")
    if not np.all(np.isfinite(p)) or np.any(p < 0) or np.any(p.sum(-1) <= 0):
        raise ValueError("prior must be finite, >= 0, with positive mass")
    with np.errstate(divide="ignore"):
        return np.broadcast_to(np.log(p), lead_shape + (n,))


def _check_posterior_inputs(proportions, mask, ndim: int):
    r = np.asarray(proportions, np.float64)
    if r.ndim != ndim:
        raise ValueError(f"proportions must have {ndim} dims ({'(E, K, N)' if ndim == 3 else '(K, N)'}); "
                         f"got shape {r.shape}")
    if r.shape[-2] == 0:
        raise ValueError("proportions has K = 0 steps")
    if r.shape[-1] == 0:
        raise ValueError("proportions has N = 0 agents")
    _check_proportions(r)
    vis = np.ones(r.shape, bool) if mask is None else np.asarray(mask, bool)
    if vis.shape != r.shape:
        raise ValueError(f"mask has shape {vis.shape}, proportions has {r.shape}")
    return r, vis


MODES = ("recursive", "snapshot")


def _check_temperature(temperature: float) -> float:
    if not (np.isfinite(temperature) and temperature >= 0):
        raise ValueError(f"temperature must be finite and >= 0, got {temperature!r}")
    return float(temperature)


def _check_mode(mode: str) -> str:
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    return mode


def posterior(likelihood: KDELikelihood, proportions, mask=None, prior=None,
              temperature: float = 1.0, mode: str = "recursive") -> np.ndarray:
    """Bayes posterior p(L_k = j | q_{0:k}) per step: proportions (K, N) -> (K, N).

    mode="recursive" (the paper's literal scheme, the default): the posterior becomes the prior,
        log p_k(j) = log p_{k-1}(j) + temperature * e_k(j) - log Z_k,
    with p_{-1} the prior (uniform over the visible agents by default: the paper's 1/N) and e_k the
    step evidence (``step_evidence``: agent j's log ratio); row k already holds step k's evidence.
    Z_k is one constant per step, so this is log p_{-1} + temperature * cumsum(e), normalised with
    logsumexp over the visible agents.

    mode="snapshot": log p_k(j) = log p_{-1}(j) + temperature * e_k(j) - log Z_k. This is Bayes'
    rule as the paper writes it with the fixed prior p(L_0): the feature at k is computed from the
    whole history q_{0:k}, so the step-k likelihood already is p(q_{0:k} | L). The recursion
    re-counts q_{0:k-1} at every step.

    The recursion over correlated steps is overconfident: the shares are cumulative, consecutive
    steps carry nearly the same information, and multiplying their likelihoods as if independent
    makes the log odds grow ~ K. That is why calibration is measured. ``temperature`` scales the
    per-step evidence (1 = the paper's literal recursion); ``fit_temperature`` fits it on held-out
    episodes. On the synthetic test data the recursion wanted a temperature of about 1/100 at
    K = 200. The snapshot mode was about as accurate as the argmax of the final share and roughly
    calibrated at temperature 1; the recursion was less accurate (module docstring).

    Visibility: only visible agents carry probability. The estimator keeps its belief over all N
    agents (a hidden agent gets evidence 0, so its belief is frozen) and reports it conditioned on
    "the leader is among the visible agents at k": hidden agents get 0 and the visible renormalise.
    For a permanent disconnection (the paper's experiment) this is exactly "drop the hidden agents'
    log-mass at the step they vanish and renormalise"; an agent that reappears gets its frozen
    belief back. A step with no visible agent gives a row of zeros. Rows never hold NaN.
    """
    r, vis = _check_posterior_inputs(proportions, mask, 2)
    return _posterior_core(likelihood, r[None], vis[None], _log_prior(prior, r.shape[-1], (1,)),
                           _check_temperature(temperature), _check_mode(mode))[0]


def _posterior_core(likelihood, r, vis, log_prior, temperature, mode) -> np.ndarray:
    e = step_evidence(likelihood, r, vis)
    ev = np.cumsum(e, axis=1) if mode == "recursive" else e
    return _normalise_visible(log_prior[:, None, :] + temperature * ev, vis)


def posterior_batch(likelihood: KDELikelihood, proportions, masks=None, prior=None,
                    temperature: float = 1.0, mode: str = "recursive", chunk_size: int = 64) -> np.ndarray:
    """``posterior`` over episodes: proportions (E, K, N) -> (E, K, N), vectorised in chunks.

    prior: None (uniform over the visible), (N,) for all episodes, or (E, N).
    chunk_size: episodes per vectorised chunk (bounds the temporaries' memory).
    """
    r, vis = _check_posterior_inputs(proportions, masks, 3)
    temperature, mode = _check_temperature(temperature), _check_mode(mode)
    E, _, N = r.shape
    if prior is not None and np.ndim(prior) == 2 and np.shape(prior)[0] != E:
        raise ValueError(f"prior has {np.shape(prior)[0]} episodes, proportions have E = {E}")
    lp = _log_prior(prior, N, (E,))
    out = np.empty(r.shape, np.float64)
    step = max(int(chunk_size), 1)
    for s in range(0, E, step):
        out[s:s + step] = _posterior_core(likelihood, r[s:s + step], vis[s:s + step], lp[s:s + step],
                                          temperature, mode)
    return out


def fit_temperature(likelihood: KDELikelihood, proportions, leaders, masks=None, prior=None,
                    mode: str = "recursive", bounds: tuple[float, float] = (1e-4, 10.0)) -> float:
    """Temperature minimising the mean -log final posterior of the true leader over (E, K, N).

    Fit it on episodes not used to fit the likelihood. Only the final evidence (cumulative for
    "recursive", last step for "snapshot") is needed, so each trial temperature costs O(E N).
    """
    r, vis = _check_posterior_inputs(proportions, masks, 3)
    mode = _check_mode(mode)
    E, _, N = r.shape
    leaders = np.asarray(leaders).reshape(-1).astype(np.intp)
    if leaders.shape[0] != E:
        raise ValueError(f"leaders has {leaders.shape[0]} entries, proportions have E = {E}")
    if np.any((leaders < 0) | (leaders >= N)):
        raise ValueError(f"leaders must be in [0, {N}); got {leaders.min()}..{leaders.max()}")
    lo, hi = bounds
    if not 0 < lo < hi:
        raise ValueError(f"bounds must satisfy 0 < low < high, got {bounds!r}")
    if mode == "recursive":  # (E, N) final cumulative evidence, in chunks
        ev = np.concatenate([step_evidence(likelihood, r[s:s + 64], vis[s:s + 64]).sum(axis=1)
                             for s in range(0, E, 64)])
    else:
        ev = step_evidence(likelihood, r[:, -1:], vis[:, -1:])[:, 0]
    final_vis = vis[:, -1, :]
    rows = np.arange(E)
    if not np.all(final_vis[rows, leaders]):
        raise ValueError("every true leader must be visible at the final step to fit a temperature")
    lp = _log_prior(prior, N, (E,))

    def nll(log_t: float) -> float:
        a = np.where(final_vis, lp + np.exp(log_t) * ev, -np.inf)
        return float(np.mean(special.logsumexp(a, axis=-1) - a[rows, leaders]))

    res = minimize_scalar(nll, bounds=(np.log(lo), np.log(hi)), method="bounded")
    return float(np.exp(res.x))


# --------------------------------------------------------------------------------------------------
# Metrics
# --------------------------------------------------------------------------------------------------
class Identification(NamedTuple):
    prediction: np.ndarray  # argmax of the final posterior (ties broken at random); -1 if no agent is visible
    confidence: np.ndarray  # the final posterior of the predicted agent (paper's confidence score)


TIE_RTOL = 1e-9  # posteriors this close to the maximum count as tied


def identify(posteriors, rng: np.random.Generator | int = 0) -> Identification:
    """Prediction and confidence from the final step: (K, N) -> scalars, (E, K, N) -> (E,) arrays.

    Agents tied for the largest posterior (a prober that touched nobody leaves all of them tied)
    are split uniformly at random by `rng`: np.argmax would always name the lowest index, which
    makes accuracy depend on how often agent 0 happens to lead in the test episodes.
    """
    p = np.asarray(posteriors, np.float64)
    if p.ndim not in (2, 3):
        raise ValueError(f"posteriors must be (K, N) or (E, K, N); got shape {p.shape}")
    if p.shape[-2] == 0 or p.shape[-1] == 0:
        raise ValueError(f"posteriors has an empty axis: shape {p.shape}")
    final = p[..., -1, :]
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    tied = final >= final.max(axis=-1, keepdims=True) * (1.0 - TIE_RTOL)
    pred = np.argmax(np.where(tied, rng.random(final.shape), -1.0), axis=-1)
    conf = np.take_along_axis(final, pred[..., None], axis=-1)[..., 0]
    pred = np.where(final.sum(-1) > 0, pred, -1)
    return Identification(pred, conf)


def true_leader_posterior(posteriors, leaders) -> np.ndarray:
    """The true leader's posterior trajectory: (E, K, N), (E,) -> (E, K)."""
    p = np.asarray(posteriors, np.float64)
    leaders = np.asarray(leaders).reshape(-1).astype(np.intp)
    if p.ndim != 3 or leaders.shape[0] != p.shape[0]:
        raise ValueError(f"need posteriors (E, K, N) and leaders (E,); got {p.shape} and {leaders.shape}")
    if np.any((leaders < 0) | (leaders >= p.shape[-1])):
        raise ValueError(f"leaders must be in [0, {p.shape[-1]})")
    return p[np.arange(p.shape[0]), :, leaders]


def summarize(posteriors, leaders, threshold: float = 0.9, dt: float = 0.05, n_bins: int = 10) -> dict:
    """Headline metrics of a batch (E, K, N): accuracy + Wilson CI, Brier, ECE, confidences, times."""
    ident = identify(posteriors)
    leaders = np.asarray(leaders).reshape(-1)
    acc = accuracy(ident.prediction, leaders)
    correct = ident.prediction == leaders
    tti = time_to_identification_batch(true_leader_posterior(posteriors, leaders), threshold, dt)
    return {
        "accuracy": acc.accuracy, "accuracy_low": acc.low, "accuracy_high": acc.high, "n": acc.n,
        "brier": brier_score(posteriors, leaders),
        "ece": expected_calibration_error(ident.confidence, correct, n_bins),
        "mean_confidence_correct": float(ident.confidence[correct].mean()) if correct.any() else float("nan"),
        "mean_confidence_wrong": (float(ident.confidence[~correct].mean()) if (~correct).any()
                                  else float("nan")),
        "identified_fraction": float(tti.found.mean()),
        "median_time_to_identification_s": float(np.median(tti.seconds[tti.found])) if tti.found.any()
        else float("nan"),
    }
