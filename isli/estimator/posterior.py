"""The recursive Bayes posterior over who leads, its temperature, and the identification read from it
(paper, policy.tex "Final leader identification task"; sim_results.tex "Leader identification").

Choices the paper leaves open
-----------------------------
* Posterior: ``mode="recursive"`` is the paper's literal recursion, where the posterior becomes the prior;
  ``mode="snapshot"`` is Bayes' rule with the fixed prior p(L_0) and the likelihood of the current
  cumulative feature, which counts each interaction once. Neither is a default here: the caller passes
  ``eval.estimator.mode`` (isli/evaluate/schema.py: snapshot). See ``posterior``; the synthetic
  comparison is in bench/RESULTS.md, "The estimator's feature, time axis and posterior".
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy import special
from scipy.optimize import minimize_scalar

from isli.estimator.metrics import accuracy, brier_score, expected_calibration_error, time_to_identification_batch
from isli.estimator.features import interaction_feature, check_proportions
from isli.estimator.kde import KDELikelihood
from isli.estimator.names import MODES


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
    x = interaction_feature(r, vis, feature=likelihood.feature_name)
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
    check_proportions(r)
    vis = np.ones(r.shape, bool) if mask is None else np.asarray(mask, bool)
    if vis.shape != r.shape:
        raise ValueError(f"mask has shape {vis.shape}, proportions has {r.shape}")
    return r, vis



def _check_temperature(temperature: float) -> float:
    if not (np.isfinite(temperature) and temperature >= 0):
        raise ValueError(f"temperature must be finite and >= 0, got {temperature!r}")
    return float(temperature)


def _check_mode(mode: str) -> str:
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    return mode


def posterior(likelihood: KDELikelihood, proportions, mask=None, prior=None,
              temperature: float = 1.0, *, mode: str) -> np.ndarray:
    """Bayes posterior p(L_k = j | q_{0:k}) per step: proportions (K, N) -> (K, N).

    mode="recursive" (the paper's literal scheme): the posterior becomes the prior,
        log p_k(j) = log p_{k-1}(j) + temperature * e_k(j) - log Z_k,
    with p_{-1} the prior (uniform over the visible agents by default: the paper's 1/N) and e_k the
    step evidence (``step_evidence``: agent j's log ratio); row k already holds step k's evidence.
    Z_k is one constant per step, so this is log p_{-1} + temperature * cumsum(e), normalised with
    logsumexp over the visible agents.

    mode="snapshot": log p_k(j) = log p_{-1}(j) + temperature * e_k(j) - log Z_k. This is Bayes'
    rule as the paper writes it with the fixed prior p(L_0): the feature at k is computed from the
    whole history q_{0:k}, so the step-k likelihood already is p(q_{0:k} | L). The recursion
    re-counts q_{0:k-1} at every step. The snapshot is also a recursion in the paper's sense (the
    posterior becomes the prior) once each step multiplies in the likelihood of what is new,
    p(q_{0:k} | L) / p(q_{0:k-1} | L), that is evidence e_k - e_{k-1}: the increments telescope to e_k.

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
                    temperature: float = 1.0, *, mode: str, chunk_size: int = 64) -> np.ndarray:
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


# chosen: the fit's search interval; the lower end is evidence 1000x weaker than the paper's recursion, which an
# uninformative prober's noise reaches, the upper end 10x stronger (an informative prober's fit reaches it)
TEMPERATURE_BOUNDS = (1e-3, 10.0)


def fit_temperature(likelihood: KDELikelihood, proportions, leaders, masks=None, *, mode: str,
                    bounds: tuple[float, float] = TEMPERATURE_BOUNDS) -> float:
    """The evidence temperature minimising the mean -log final posterior of the true leader.

    proportions: (E, K, N), or a list of (K_e, N_e) for episodes of different lengths and swarm sizes; masks
    likewise (None: all visible). Each episode's evidence is summed over its own steps ("recursive") or read
    at its own last step ("snapshot"), so each trial temperature costs O(E N). An episode whose true leader
    is out of view at its end is left out; with none left the evidence keeps temperature 1. Fit it on
    episodes not used to fit the likelihood.
    """
    mode = _check_mode(mode)
    episodes = list(proportions)
    views = [None] * len(episodes) if masks is None else list(masks)
    leaders = np.asarray(leaders).reshape(-1).astype(np.intp)
    if leaders.shape[0] != len(episodes):
        raise ValueError(f"leaders has {leaders.shape[0]} entries, proportions have E = {len(episodes)}")
    lo, hi = bounds
    if not 0 < lo < hi:
        raise ValueError(f"bounds must satisfy 0 < low < high, got {bounds!r}")
    width = max(np.shape(p)[-1] for p in episodes)  # several swarm sizes: pad to the largest N
    ev = np.zeros((len(episodes), width))  # padded agents are never visible
    final_vis = np.zeros((len(episodes), width), bool)
    for e, (p, m) in enumerate(zip(episodes, views)):
        r, vis = _check_posterior_inputs(p, m, 2)
        n = r.shape[-1]
        if not 0 <= leaders[e] < n:
            raise ValueError(f"leaders[{e}] = {leaders[e]} must be in [0, {n})")
        evidence = step_evidence(likelihood, r, vis)
        ev[e, :n] = evidence.sum(0) if mode == "recursive" else evidence[-1]
        final_vis[e, :n] = vis[-1]
    keep = final_vis[np.arange(len(leaders)), leaders]
    if not keep.any():
        return 1.0
    ev, final_vis, lead = ev[keep], final_vis[keep], leaders[keep]
    rows = np.arange(len(lead))

    def nll(log_t: float) -> float:
        a = np.where(final_vis, np.exp(log_t) * ev, -np.inf)
        return float(np.mean(special.logsumexp(a, axis=-1) - a[rows, lead]))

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
