"""The calibration an evaluation fits before it scores: each prober's KDE likelihood (and temperature) per
trained seed, and the motion classifier, each on calibration episodes (SPLIT_FIT) disjoint from the test
episodes, cached on the `Evaluation` (isli.evaluate.loop) they serve.
"""
from __future__ import annotations

import time

import numpy as np

from isli.probers.policy import KINDS

SPLIT_TEST, SPLIT_FIT = 0, 1  # disjoint key streams: test episodes never serve the fit


def episodes_of(ro, s):
    """Trimmed per-episode (K_e, N) shares and masks of seed s, flattened over (V, E)."""
    lengths = ro.length[s].reshape(-1)
    prop = ro.proportions[s].reshape((-1,) + ro.counts.shape[-2:])
    vis = ro.visible[s].reshape(prop.shape)
    return ([prop[i, :max(int(lengths[i]), 1)] for i in range(prop.shape[0])],
            [vis[i, :max(int(lengths[i]), 1)] for i in range(prop.shape[0])], ro.leader[s].reshape(-1))

# --- estimator
def likelihoods(evaluation, kind: str, setting: str, action_repeat: int) -> list:
    """One fitted KDE likelihood (and temperature) per trained seed (1 for a scripted prober)."""
    from isli.estimator.kde import KDELikelihood, fit_likelihood
    from isli.estimator.features import dataset_from_episodes
    from isli.estimator.posterior import fit_temperature

    est = evaluation.ev.estimator
    fit_ar = int(est.fit_action_repeat) if est.fit_action_repeat is not None else action_repeat
    key = (kind, setting, fit_ar)
    if key in evaluation._liks:
        return evaluation._liks[key]
    num_seeds = len(evaluation.source.seeds) if KINDS[kind].seeded else 1
    if KINDS[kind].ghost:  # no interaction by construction: the KDE has nothing to fit
        flat = KDELikelihood.from_table(np.zeros(1), np.array([0.0, 1.0]), np.zeros((1, 2)), evaluation.max_steps,
                                        feature_name=est.feature, time_scale=est.time_scale)
        evaluation._liks[key] = [(flat, 1.0, "flat: the passive prober never interacts")] * num_seeds
        return evaluation._liks[key]
    t0 = time.perf_counter()
    per_seed = [([], [], []) for _ in range(num_seeds)]
    for n in evaluation.fit_ns:
        ro, *_ = evaluation.rollouts(kind, setting, n, evaluation.fit_vs, est.fit_episodes, SPLIT_FIT, fit_ar, hide=False)
        for s in range(num_seeds):
            p, m, lead = episodes_of(ro, s)
            per_seed[s][0].extend(p)
            per_seed[s][1].extend(m)
            per_seed[s][2].extend(lead.tolist())
    out = []
    for s, (props, masks, leaders) in enumerate(per_seed):
        note = "kde"
        try:
            fit_idx = list(range(0, len(props), 2)) if est.fit_temperature else list(range(len(props)))
            ds = dataset_from_episodes([props[i] for i in fit_idx], [leaders[i] for i in fit_idx],
                                       masks=[masks[i] for i in fit_idx], horizon=evaluation.max_steps,
                                       feature=est.feature, step_stride=est.step_stride,
                                       time_scale=est.time_scale)
            lik = fit_likelihood(ds, time_bins=est.time_bins, grid_size=est.grid_size, max_points=est.max_points,
                                 bandwidth=est.bandwidth, seed=s, epsilon=est.epsilon)
        except ValueError as err:  # e.g. no interaction at all in the calibration episodes
            lik = KDELikelihood.from_table(np.zeros(1), np.array([0.0, 1.0]), np.zeros((1, 2)), evaluation.max_steps,
                                           feature_name=est.feature, time_scale=est.time_scale)
            note = f"flat: {err}"
            evaluation.notes.append(f"{kind}/{setting}/seed {s}: likelihood is flat ({err})")
        temp = float(est.temperature)
        if est.fit_temperature and note == "kde":
            held = list(range(1, len(props), 2))
            temp = fit_temperature(lik, [props[i] for i in held], [leaders[i] for i in held],
                                   [masks[i] for i in held], mode=est.mode)
        lik.save(evaluation.record.path / f"likelihood-{kind}-{setting}-ar{fit_ar}-seed{evaluation.seed_label(kind, s)}.npz")
        out.append((lik, temp, note))
    evaluation.log(f"[eval] fitted the {kind} likelihood ({setting}, action repeat {fit_ar}) on "
             f"{len(per_seed[0][0])} episodes/seed at N = {evaluation.fit_ns}, v_max = {evaluation.fit_vs} "
             f"in {time.perf_counter() - t0:.0f} s")
    evaluation._liks[key] = out
    return out

def motion_classifier(evaluation, setting: str, action_repeat: int):
    """The logistic regression of the motion-classifier baseline, trained on calibration episodes."""
    from isli.probers.motion import MotionClassifier

    key = (setting, action_repeat)
    if key in evaluation._mcs:
        return evaluation._mcs[key]
    t0 = time.perf_counter()
    feats, valid, leaders, ids = [], [], [], []
    est = evaluation.ev.estimator
    for n in evaluation.ns:
        ro, *_ = evaluation.rollouts("passive", setting, n, evaluation.vs, est.fit_episodes, SPLIT_FIT, action_repeat,
                               observed=True)
        f, ok = motion_features_of(evaluation, ro)
        feats.append(f)
        valid.append(ok)
        leaders.append(ro.leader[0].reshape(-1))
        ids += evaluation._ids(SPLIT_FIT, n, ro)
    width = max(f.shape[1] for f in feats)
    pad = lambda a, fill: np.pad(a, [(0, 0), (0, width - a.shape[1])] + [(0, 0)] * (a.ndim - 2),  # noqa: E731
                                 constant_values=fill)
    mc = MotionClassifier(c=evaluation.ev.baselines.motion_c).fit(
        np.concatenate([pad(f, 0.0) for f in feats]), np.concatenate([pad(v, False) for v in valid]),
        np.concatenate(leaders), ids)
    if mc.constant:
        evaluation.notes.append(f"motion_classifier/{setting}: no visible leader and follower in the calibration "
                          "episodes; it scores every visible agent alike (chance)")
    evaluation.log(f"[eval] trained the motion classifier ({setting}) on {len(ids)} calibration episodes "
             f"in {time.perf_counter() - t0:.0f} s")
    evaluation._mcs[key] = mc
    return mc

def motion_features_of(evaluation, ro):
    from isli.probers.motion import motion_features

    shape = ro.observed.shape  # (1, V, E, K, N, 2)
    obs = ro.observed[0].reshape((-1,) + shape[3:])
    vis = ro.visible[0].reshape((-1,) + shape[3:5])
    alive = ro.alive[0].reshape((-1, shape[3]))
    fs, oks = [], []
    for s in range(0, obs.shape[0], 16):
        f, ok = motion_features(obs[s:s + 16], vis[s:s + 16], alive[s:s + 16],
                                stride=evaluation.ev.baselines.motion_stride, dt=evaluation.dt)
        fs.append(f)
        oks.append(ok)
    return np.concatenate(fs), np.concatenate(oks)
