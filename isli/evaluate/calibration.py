"""The calibration an evaluation fits before it scores: each prober's KDE likelihood (and temperature) per
trained seed, and the motion classifier, each on calibration episodes (SPLIT_FIT) disjoint from the test
episodes. Each fit is a value computed from a rollout function, the estimator config and the grid; the loop
(isli.evaluate.loop) caches it per condition and nothing here reads the loop's state.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from isli.probers.policy import KINDS

SPLIT_TEST, SPLIT_FIT = 0, 1  # disjoint key streams: test episodes never serve the fit


@dataclass(frozen=True)
class FitGrid:
    """Where calibration episodes are played, and their length: the likelihoods at fit_ns x fit_vs, the motion
    classifier at the test grid ns x vs; max_steps K (the KDE's horizon) and dt s."""

    fit_ns: tuple
    fit_vs: tuple
    ns: tuple
    vs: tuple
    max_steps: int
    dt: float


Rollouts = Callable[..., tuple]
"""rollouts(kind, setting, n, vs, episodes, split, action_repeat, hide=, observed=) -> (Rollouts, policy, env, key)
(isli.evaluate.loop.Evaluation.rollouts)."""


def episodes_of(ro, s):
    """Trimmed per-episode (K_e, N) shares and masks of seed s, flattened over (V, E)."""
    lengths = ro.length[s].reshape(-1)
    prop = ro.proportions[s].reshape((-1,) + ro.counts.shape[-2:])
    vis = ro.visible[s].reshape(prop.shape)
    return ([prop[i, :max(int(lengths[i]), 1)] for i in range(prop.shape[0])],
            [vis[i, :max(int(lengths[i]), 1)] for i in range(prop.shape[0])], ro.leader[s].reshape(-1))


def episode_ids(split: int, n: int, ro) -> list:
    """(split, N, v_max, episode) of every episode of a rollout: the classifier refuses to score its own."""
    return [(split, n, round(float(v), 6), int(e)) for v in ro.v_max for e in ro.episode]


def fit_action_repeat(est, action_repeat: int) -> int:
    """The action repeat of the calibration episodes: eval.estimator.fit_action_repeat, else the test's."""
    return int(est.fit_action_repeat) if est.fit_action_repeat is not None else action_repeat


def _flat_likelihood(est, max_steps: int):
    from isli.estimator.kde import KDELikelihood

    return KDELikelihood.from_table(np.zeros(1), np.array([0.0, 1.0]), np.zeros((1, 2)), max_steps,
                                    feature_name=est.feature, time_scale=est.time_scale)


def _fit_kde(ds, est, seed: int):
    from isli.estimator.kde import fit_likelihood

    return fit_likelihood(ds, time_bins=est.time_bins, grid_size=est.grid_size, max_points=est.max_points,
                          bandwidth=est.bandwidth, seed=seed, epsilon=est.epsilon), None


def _fit_conditional_logit(ds, est, seed: int):
    from isli.estimator.logit import fit_conditional_logit

    lik, strength = fit_conditional_logit(ds, time_bins=est.time_bins, grid_size=est.grid_size, seed=seed)
    return lik, f"conditional logit, smoothness {strength:g} chosen on half of the episodes"


EVIDENCE_FITTERS = {"kde": _fit_kde, "conditional_logit": _fit_conditional_logit}
"""eval.estimator.evidence -> fit(dataset, est, seed) -> (the evidence table as a KDELikelihood, a note or None)."""


def fit_likelihoods(rollouts: Rollouts, est, grid: FitGrid, kind: str, setting: str, action_repeat: int, *,
                    num_seeds: int, seed_label: Callable[[int], int], save_dir: Path, log=print,
                    at_num_agents: int | None = None) -> tuple[list, list]:
    """([(likelihood, temperature, note)] per seed, notes): one KDE likelihood per trained seed (1 for a scripted
    prober), fitted on SPLIT_FIT episodes at grid.fit_ns x grid.fit_vs, with its temperature fitted on every other
    episode when est.fit_temperature; each saved as likelihood-<kind>-<setting>-ar<k>-seed<s>.npz in save_dir.
    at_num_agents = n (est.fit_per_num_agents): fitted at N = n alone instead of grid.fit_ns, saved as
    likelihood-<kind>-<setting>-ar<k>-n<n>-seed<s>.npz, its notes naming N = n (<kind>/<setting>/N = n/seed s: ...)."""
    from isli.estimator.features import dataset_from_episodes
    from isli.estimator.posterior import fit_temperature

    fit_ar = fit_action_repeat(est, action_repeat)
    if at_num_agents is not None:
        grid = replace(grid, fit_ns=(int(at_num_agents),))
    where = f"{kind}/{setting}" + (f"/N = {at_num_agents}" if at_num_agents is not None else "")
    stem = f"likelihood-{kind}-{setting}-ar{fit_ar}" + (f"-n{at_num_agents}" if at_num_agents is not None else "")
    if KINDS[kind].ghost:  # no interaction by construction: the KDE has nothing to fit
        flat = (_flat_likelihood(est, grid.max_steps), 1.0, "flat: the passive prober never interacts")
        return [flat] * num_seeds, []
    t0 = time.perf_counter()
    per_seed = [([], [], []) for _ in range(num_seeds)]
    for n in grid.fit_ns:
        ro, *_ = rollouts(kind, setting, n, list(grid.fit_vs), est.fit_episodes, SPLIT_FIT, fit_ar, hide=False)
        for s in range(num_seeds):
            p, m, lead = episodes_of(ro, s)
            per_seed[s][0].extend(p)
            per_seed[s][1].extend(m)
            per_seed[s][2].extend(lead.tolist())
    out, notes = [], []
    for s, (props, masks, leaders) in enumerate(per_seed):
        note = "kde"
        try:
            fit_idx = list(range(0, len(props), 2)) if est.fit_temperature else list(range(len(props)))
            ds = dataset_from_episodes([props[i] for i in fit_idx], [leaders[i] for i in fit_idx],
                                       masks=[masks[i] for i in fit_idx], horizon=grid.max_steps,
                                       feature=est.feature, step_stride=est.step_stride,
                                       time_scale=est.time_scale)
            lik, fit_note = EVIDENCE_FITTERS[est.evidence](ds, est, s)
            if fit_note:
                notes.append(f"{where}/seed {seed_label(s)}: {fit_note}")
                log(f"[eval] {notes[-1]}")
        except ValueError as err:  # e.g. no interaction at all in the calibration episodes
            lik = _flat_likelihood(est, grid.max_steps)
            note = f"flat: {err}"
            notes.append(f"{where}/seed {seed_label(s)}: likelihood is flat ({err})")
        temp = float(est.temperature)
        if est.fit_temperature and note == "kde":
            held = list(range(1, len(props), 2))
            temp = fit_temperature(lik, [props[i] for i in held], [leaders[i] for i in held],
                                   [masks[i] for i in held], mode=est.mode)
            # the record keeps the fitted value: a confidence is read only beside the temperature that made it
            notes.append(f"{where}/seed {seed_label(s)}: evidence temperature {temp:.4g}, fitted "
                         f"({est.mode}) on {len(held)} calibration episodes")
            log(f"[eval] {notes[-1]}")
        lik.save(Path(save_dir) / f"{stem}-seed{seed_label(s)}.npz")
        out.append((lik, temp, note))
    log(f"[eval] fitted the {kind} likelihood ({setting}, action repeat {fit_ar}) on "
        f"{len(per_seed[0][0])} episodes/seed at N = {list(grid.fit_ns)}, v_max = {list(grid.fit_vs)} "
        f"in {time.perf_counter() - t0:.0f} s")
    return out, notes


def fit_motion_classifier(rollouts: Rollouts, est, baselines, grid: FitGrid, setting: str, action_repeat: int, *,
                          log=print) -> tuple:
    """(the motion-classifier baseline's logistic regression, notes), trained on the passive prober's SPLIT_FIT
    episodes at the test grid ns x vs."""
    from isli.probers.motion import MotionClassifier

    t0 = time.perf_counter()
    feats, valid, leaders, ids = [], [], [], []
    for n in grid.ns:
        ro, *_ = rollouts("passive", setting, n, list(grid.vs), est.fit_episodes, SPLIT_FIT, action_repeat,
                          observed=True)
        f, ok = motion_features_of(ro, stride=baselines.motion_stride, dt=grid.dt)
        feats.append(f)
        valid.append(ok)
        leaders.append(ro.leader[0].reshape(-1))
        ids += episode_ids(SPLIT_FIT, n, ro)
    width = max(f.shape[1] for f in feats)
    pad = lambda a, fill: np.pad(a, [(0, 0), (0, width - a.shape[1])] + [(0, 0)] * (a.ndim - 2),  # noqa: E731
                                 constant_values=fill)
    mc = MotionClassifier(c=baselines.motion_c).fit(
        np.concatenate([pad(f, 0.0) for f in feats]), np.concatenate([pad(v, False) for v in valid]),
        np.concatenate(leaders), ids)
    notes = [f"motion_classifier/{setting}: no visible leader and follower in the calibration episodes; it "
             "scores every visible agent alike (chance)"] if mc.constant else []
    log(f"[eval] trained the motion classifier ({setting}) on {len(ids)} calibration episodes "
        f"in {time.perf_counter() - t0:.0f} s")
    return mc, notes


def motion_features_of(ro, *, stride: int, dt: float):
    """The motion classifier's (features, valid) of a rollout recorded with observed=True, 16 episodes at a time."""
    from isli.probers.motion import motion_features

    shape = ro.observed.shape  # (1, V, E, K, N, 2)
    obs = ro.observed[0].reshape((-1,) + shape[3:])
    vis = ro.visible[0].reshape((-1,) + shape[3:5])
    alive = ro.alive[0].reshape((-1, shape[3]))
    fs, oks = [], []
    for s in range(0, obs.shape[0], 16):
        f, ok = motion_features(obs[s:s + 16], vis[s:s + 16], alive[s:s + 16], stride=stride, dt=dt)
        fs.append(f)
        oks.append(ok)
    return np.concatenate(fs), np.concatenate(oks)
