"""The KDE likelihood of the estimator: log f_L - log f_F tabulated on a (time, feature) grid (paper,
policy.tex "Final leader identification task").

Choices the paper leaves open, and what this module does
--------------------------------------------------------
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
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from isli.estimator.features import FEATURES, TIME_SCALES, InteractionDataset, step_time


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
        return step_time(step, self.horizon, self.time_scale)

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


def axis_weights(grid: np.ndarray, v: np.ndarray):
    """(i0, i1, w): the grid indices either side of each v and the weight of i1, on a regular grid (clamped to the
    ends): the bilinear lookup's one axis, shared by KDELikelihood.log_ratio and isli.estimator.logit."""
    n = grid.shape[0]
    if n == 1:
        i0 = np.zeros(v.shape, dtype=np.intp)
        return i0, i0, np.zeros(v.shape)
    u = np.clip((v - grid[0]) / (grid[1] - grid[0]), 0.0, n - 1)
    i0 = np.minimum(u.astype(np.intp), n - 2)
    return i0, i0 + 1, u - i0


def _bilinear(tg, xg, tab, t, x) -> np.ndarray:
    t, x = np.broadcast_arrays(t, x)
    ti0, ti1, wt = axis_weights(tg, t)
    xi0, xi1, wx = axis_weights(xg, x)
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


