"""The KDE estimator (isli.estimator) over batches of episodes of different lengths, as the evaluation scores
them: the posterior held to each episode's end, the tie breaker, and the disconnection recovery times
(definitions: isli/evaluate/cli.py's docstring). The temperature fit takes ragged episodes itself
(isli.estimator.posterior.fit_temperature)."""
from __future__ import annotations

import hashlib

import numpy as np


def posterior_to_end(likelihood, proportions, visible, lengths, temperature=1.0, chunk=64, *, mode: str):
    """The posterior (E, K, N) over each episode's own steps (isli.estimator.posterior.posterior: the paper's
    recursion, or the snapshot); after its end, its final row is held.

    A step at which the prober sees no agent holds the last belief it had (isli.estimator gives such a
    row zeros); before it has seen anyone, the belief is uniform over all N (chance).
    """
    from isli.estimator.posterior import posterior_batch

    E, K, N = proportions.shape
    out = np.empty(proportions.shape, np.float64)
    for s in range(0, E, chunk):
        out[s:s + chunk] = posterior_batch(likelihood, proportions[s:s + chunk], visible[s:s + chunk],
                                           temperature=temperature, mode=mode)
    seen = out.sum(-1) > 0  # (E, K)
    if not seen.all():
        last = np.maximum.accumulate(np.where(seen, np.arange(K)[None, :], -1), axis=1)
        out = np.take_along_axis(out, np.maximum(last, 0)[..., None], axis=1)
        out = np.where((last < 0)[..., None], 1.0 / N, out)
    lengths = np.clip(np.asarray(lengths).astype(int), 1, K)
    rows = np.arange(K)[None, :, None]
    final = out[np.arange(E), lengths - 1][:, None, :]
    return np.where(rows >= lengths[:, None, None], final, out)


def tie_breaker(*parts) -> np.random.Generator:
    """The generator that splits tied posteriors, fixed by (prober, setting, rate, N, seed): reruns agree."""
    return np.random.default_rng(int(hashlib.sha256("/".join(map(str, parts)).encode()).hexdigest()[:15], 16))


def recovery_times(p_true, lengths, hide_row, dt, cap=0.9):
    """Disconnection metrics per episode (see the module docstring); NaN where the episode ended first."""
    E, K = p_true.shape
    before = np.full(E, np.nan)
    low = np.full(E, np.nan)
    rec = np.full(E, np.nan)
    if hide_row is None or hide_row < 1:
        return before, low, rec
    for e in range(E):
        n = int(lengths[e])
        if n <= hide_row:
            continue
        pb = p_true[e, hide_row - 1]
        after = p_true[e, hide_row:n]
        thr = min(pb, cap)
        before[e], low[e] = pb, after.min()
        if after.min() >= thr:
            rec[e] = 0.0
            continue
        r_min = int(np.argmin(after))
        back = np.flatnonzero(after[r_min:] >= thr)
        # row hide_row + i is env step hide_row + i + 1, i.e. i * dt after the hiding (env step hide_row + 1)
        rec[e] = (r_min + back[0]) * dt if back.size else np.inf
    return before, low, rec
