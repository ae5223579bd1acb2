"""The per-agent evidence fitted to the posterior itself: a conditional logit over the agents (paper, policy.tex
"Final leader identification task", Bayes' rule; the alternative to its KDE likelihood).

Why
---
For any model of the interaction shares in which the followers are exchangeable, Bayes' rule with the uniform
prior p(L_0) = 1/N gives

    p(L_k = j | x_1..x_N) = exp g(t_k, x_j) / sum_{i visible} exp g(t_k, x_i),

one function g of an agent's own feature and the time, the same for every agent. The KDE estimator
(isli.estimator.kde) takes g = log f_L - log f_F from the two classes' marginal densities, which is exact only if
the agents' features are independent given the leader. They are not: the shares sum to one (N_vis for the scaled
feature), so one agent's large share makes every other share small, and the product over agents counts that once
per agent. ``fit_conditional_logit`` fits g directly, by maximising the mean log posterior of the true leader over
the calibration steps (McFadden's conditional logit, with g tabulated on the KDE's own (time, feature) grid and
read by the same bilinear interpolation), so the result is a ``KDELikelihood`` that the posterior reads unchanged.

Measured against the KDE on eight trained seeds of three encoders at N = 19, v 0.3: results/README.md,
"Calibration".
"""
from __future__ import annotations

import dataclasses

import numpy as np
from scipy import sparse
from scipy.optimize import minimize

from isli.estimator.features import InteractionDataset
from isli.estimator.kde import KDELikelihood, axis_weights

# chosen: the smoothness strengths the held-out half chooses from, a decade apart, from a table that follows the
# data cell by cell to one that is nearly linear; on make train's seed 0 (N 6..19, 128 episodes) a grid ending at
# 0.1 chose 0.1, its upper end
PENALTIES = (1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0)
RIDGE = 1e-6  # pins the constant per time row that the softmax cannot see (it cancels within a step)


def leader_steps(dataset: InteractionDataset):
    """The dataset's rows grouped by (episode, step): (row order, group starts, leader row per group).

    Only steps that show the true leader and at least one other agent are kept: a step without the leader in view
    says nothing about which visible agent leads, and a lone agent is its own softmax.
    """
    order = np.lexsort((dataset.step, dataset.episode))
    ep, st, lead = dataset.episode[order], dataset.step[order], dataset.is_leader[order]
    new = np.ones(order.size, bool)
    new[1:] = (ep[1:] != ep[:-1]) | (st[1:] != st[:-1])
    starts = np.flatnonzero(new)
    sizes = np.diff(np.append(starts, order.size))
    has_leader = np.add.reduceat(lead.astype(np.int64), starts) == 1
    keep_group = has_leader & (sizes >= 2)
    keep_row = np.repeat(keep_group, sizes)
    order, lead = order[keep_row], lead[keep_row]
    sizes = sizes[keep_group]
    starts = (np.cumsum(sizes) - sizes).astype(np.intp)
    return order, starts, np.flatnonzero(lead)


def bilinear_design(time_grid: np.ndarray, feature_grid: np.ndarray, t: np.ndarray, x: np.ndarray):
    """The sparse (M, T X) matrix B with (B theta)[m] = the bilinear interpolation of the table theta (row-major
    (T, X)) at (t[m], x[m]), clamped to the grid: KDELikelihood.log_ratio as a linear map of its table."""
    t0, t1, wt = axis_weights(time_grid, t)
    x0, x1, wx = axis_weights(feature_grid, x)
    X = feature_grid.size
    cols = np.concatenate([t0 * X + x0, t0 * X + x1, t1 * X + x0, t1 * X + x1])
    vals = np.concatenate([(1 - wt) * (1 - wx), (1 - wt) * wx, wt * (1 - wx), wt * wx])
    rows = np.tile(np.arange(t.size), 4)
    return sparse.csr_matrix((vals, (rows, cols)), shape=(t.size, time_grid.size * X))


def smoothness_penalty(time_bins: int, grid_size: int) -> sparse.csr_matrix:
    """P with theta' P theta = the sum of squared second differences of the table along the feature and along
    time: zero for a table linear in both, so the penalty shrinks towards straight lines, not towards 0."""
    def second_difference(n):
        if n < 3:
            return sparse.csr_matrix((0, n))
        return sparse.diags([np.ones(n - 2), -2 * np.ones(n - 2), np.ones(n - 2)], [0, 1, 2], shape=(n - 2, n))

    dx = sparse.kron(sparse.identity(time_bins), second_difference(grid_size))
    dt = sparse.kron(second_difference(time_bins), sparse.identity(grid_size))
    return (dx.T @ dx + dt.T @ dt).tocsr()


def mean_leader_log_loss(g: np.ndarray, starts: np.ndarray, leader_rows: np.ndarray):
    """(mean over steps of -log p(true leader), its gradient in g): g (M,) per row, rows of a step contiguous
    from starts[s]; p is the softmax of g within each step."""
    sizes = np.diff(np.append(starts, g.size))
    top = np.maximum.reduceat(g, starts)
    z = np.exp(g - np.repeat(top, sizes))
    total = np.add.reduceat(z, starts)
    loss = np.mean(np.log(total) + top - g[leader_rows])
    grad = z / np.repeat(total, sizes)
    grad[leader_rows] -= 1.0
    return float(loss), grad / starts.size


def _fit_table(B, starts, leader_rows, penalty_matrix, strength: float, start: np.ndarray) -> np.ndarray:
    P = strength * penalty_matrix + RIDGE * sparse.identity(B.shape[1], format="csr")

    def objective(theta):
        loss, grad_g = mean_leader_log_loss(B @ theta, starts, leader_rows)
        Ptheta = P @ theta
        return loss + float(theta @ Ptheta), B.T @ grad_g + 2.0 * Ptheta

    return minimize(objective, start, jac=True, method="L-BFGS-B", options={"maxiter": 500}).x


def _subset(order, starts, leader_rows, groups):
    """The rows (into order) and the starts / leader rows of the chosen steps, renumbered."""
    sizes = np.diff(np.append(starts, order.size))[groups]
    new_starts = (np.cumsum(sizes) - sizes).astype(np.intp)
    rows = np.arange(sizes.sum()) + np.repeat(starts[groups] - new_starts, sizes)
    return rows, new_starts, leader_rows[groups] - starts[groups] + new_starts


def fit_conditional_logit(dataset: InteractionDataset, time_bins: int = 24, grid_size: int = 96,
                          feature_max: float | None = None, penalties: tuple = PENALTIES,
                          seed: int = 0) -> tuple[KDELikelihood, float]:
    """g(t, x) on a (time_bins, grid_size) grid maximising the mean log posterior of the true leader.

    The smoothness strength is chosen from ``penalties`` by the log loss on half of the episodes with the table
    fitted on the other half (a split drawn with ``seed``), then the table is refitted on every episode at that
    strength. The grids are the KDE's: time on [0, 1], the feature on [0, feature_max] (default: the largest
    feature in the data). Returns (a KDELikelihood whose log_ratio_table is g (log_follower = 0), the strength).
    """
    if len(dataset) == 0:
        raise ValueError("the dataset is empty (0 rows)")
    if int(time_bins) < 1 or int(grid_size) < 2:
        raise ValueError(f"need time_bins >= 1 and grid_size >= 2; got {time_bins!r}, {grid_size!r}")
    if not penalties or any(not (np.isfinite(p) and p > 0) for p in penalties):
        raise ValueError(f"penalties must be finite numbers > 0; got {penalties!r}")
    order, starts, leader_rows = leader_steps(dataset)
    if starts.size == 0:
        raise ValueError("no step shows the leader beside another agent: the conditional logit has nothing to fit")
    x_max = float(dataset.feature.max()) if feature_max is None else float(feature_max)
    if not x_max > 0:
        raise ValueError(f"feature_max must be > 0, got {x_max!r}")
    tg = np.linspace(0.0, 1.0, int(time_bins)) if int(time_bins) > 1 else np.zeros(1)
    xg = np.linspace(0.0, x_max, int(grid_size))
    B = bilinear_design(tg, xg, dataset.time[order], dataset.feature[order])
    P = smoothness_penalty(tg.size, xg.size)
    theta0 = np.zeros(B.shape[1])
    episodes = np.unique(dataset.episode)
    half = np.random.default_rng(seed).permutation(episodes)[: episodes.size // 2]
    in_half = np.isin(dataset.episode[order][starts], half)
    strength = float(penalties[0])
    if len(penalties) > 1 and in_half.any() and (~in_half).any():
        fit_rows, fit_starts, fit_lead = _subset(order, starts, leader_rows, np.flatnonzero(in_half))
        val_rows, val_starts, val_lead = _subset(order, starts, leader_rows, np.flatnonzero(~in_half))
        losses = []
        for p in penalties:
            theta = _fit_table(B[fit_rows], fit_starts, fit_lead, P, float(p), theta0)
            losses.append(mean_leader_log_loss(B[val_rows] @ theta, val_starts, val_lead)[0])
        strength = float(penalties[int(np.argmin(losses))])
    table = _fit_table(B, starts, leader_rows, P, strength, theta0).reshape(tg.size, xg.size)
    fitted = KDELikelihood.from_table(tg, xg, table, dataset.horizon, feature_name=dataset.feature_name,
                                      time_scale=dataset.time_scale)
    n_lead = int(dataset.is_leader.sum())
    return dataclasses.replace(fitted, n_leader=n_lead, n_follower=len(dataset) - n_lead), strength
