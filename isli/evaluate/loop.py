"""The evaluation of one trained run, as a flat loop over conditions: roll out every prober in every env
setting and swarm size, fit each prober's KDE likelihood on calibration episodes disjoint from the test
episodes, score the test episodes, and keep the recorded posteriors and one trajectory. The record's
lifecycle and the command line are isli.evaluate.cli's; the definitions are in its docstring.
"""
from __future__ import annotations

import itertools
import time

import numpy as np
import pandas as pd

from isli.evaluate.config import action_repeats, grid_num_agents, grid_v_max
from isli.estimator.batch import fit_temperature_ragged
from isli.evaluate import recording, scoring
from isli.evaluate.scoring import episode_uid
from isli.probers.policy import KINDS
from isli.probers.registry import WATCHES, make_policy, rollout_prober
from isli.evaluate.source import EvalError, Source
from isli.runs.record import RunRecord


SPLIT_TEST, SPLIT_FIT = 0, 1  # disjoint key streams: test episodes never serve the fit


# ------------------------------------------------------------------------------------------- the evaluation
class Evaluation:
    """Every rollout, fit and score of one eval config on one source run."""

    def __init__(self, source: Source, ev, record: RunRecord, log=print):
        self.source, self.ev, self.record, self.log = source, ev, record, log
        self.ns = grid_num_agents(ev)
        self.vs = grid_v_max(ev)
        self.ars = action_repeats(ev)
        est = ev.estimator
        self.fit_ns = sorted(dict.fromkeys(int(n) for n in est.fit_num_agents))
        self.fit_vs = [float(v) for v in est.fit_v_max] if est.fit_v_max is not None else [source.train_v_max]
        self.base_env = dict(source.container["env"])
        self.base_env.update(dict(ev.env))
        self.batch = int(min(ev.batch_size, max(len(self.vs) * ev.episodes, len(self.fit_vs) * est.fit_episodes)))
        self.dt = None
        self.hide_step = -1
        self._liks: dict = {}
        self._mcs: dict = {}
        self.posterior_rows: list = []
        self.recorded: list = []  # (N, v, seed index, episode) of recorded episodes, primary condition
        self.meta: dict | None = None
        self.notes: list = []
        self._check_envs()

    # --- envs
    def env_config(self, setting: str, n: int) -> dict:
        cfg = dict(self.base_env)
        cfg.update(dict(self.ev.settings.get(setting, {}) or {}))
        cfg["num_agents"] = int(n)
        return cfg

    def env_params(self, setting: str, n: int):
        from isli.env import make_params

        try:
            return make_params(self.env_config(setting, n))
        except ValueError as err:
            where = f"eval.settings.{setting}" if setting in self.ev.settings else "eval.env"
            raise EvalError(f"{err} (env of setting {setting!r}, N = {n}; set by the trained run, {where})") from None

    def _check_envs(self) -> None:
        timing = {}
        for setting in self.ev.env_settings:
            for n in sorted(set(self.ns) | set(self.fit_ns)):
                p = self.env_params(setting, n)
                timing[setting] = (float(p.dt), int(p.max_steps))
        if len(set(timing.values())) > 1:
            raise EvalError(f"the env settings {sorted(timing)} differ in (dt, max_steps) = {timing}: one "
                            "evaluation needs one episode length; set it for all of them with eval.env")
        self.dt, self.max_steps = next(iter(timing.values()))
        d = self.ev.disconnect
        if d.hide_time_s is not None:
            self.hide_step = int(round(d.hide_time_s / self.dt))
            if self.hide_step >= self.max_steps:
                raise EvalError(f"eval.disconnect.hide_time_s = {d.hide_time_s} s is at or after the episode's "
                                f"end (env.max_steps x dt = {self.max_steps * self.dt:g} s): raise eval.env.max_steps")

    # --- rollouts
    def policy(self, kind: str, setting: str, n: int, action_repeat: int, split: int = SPLIT_TEST):
        """(policy, env params, key) of a rollout prober at one condition; the key depends on (split, N) only."""
        import jax

        envp = self.env_params(setting, n)
        b = self.ev.baselines
        policy = make_policy(kind, envp, net=self.source.net, greedy=b.greedy, passive_follow=b.passive_follow,
                             passive_standoff=b.passive_standoff, sweep_dwell_s=b.sweep_dwell_s,
                             action_repeat=action_repeat)
        key = jax.random.fold_in(jax.random.fold_in(jax.random.PRNGKey(self.ev.seed), split), n)
        return policy, envp, key

    def rollouts(self, kind: str, setting: str, n: int, vs, episodes: int, split: int, action_repeat: int,
                 first_episode: int = 0, hide: bool = True, observed: bool = False):
        from isli.evaluate.rollout import evaluate_policy

        policy, envp, key = self.policy(kind, setting, n, action_repeat, split)
        hiding = hide and self.hide_step >= 0
        return evaluate_policy(policy, self.source.params if policy.seeded else None, envp, vs, episodes, key,
                               first_episode=first_episode, action_repeat=action_repeat,
                               hide_step=self.hide_step if hiding else -1,
                               hide_followers=self.ev.disconnect.num_hidden if hiding else 0,
                               batch_size=self.batch, record_observed=observed), policy, envp, key

    def seed_label(self, kind: str, s: int) -> int:
        """The trained seed a rollout's seed index s stands for (0 for a prober without trained seeds)."""
        return self.source.seeds[s] if KINDS[rollout_prober(kind)].seeded else 0

    @staticmethod
    def _episodes_of(ro, s):
        """Trimmed per-episode (K_e, N) shares and masks of seed s, flattened over (V, E)."""
        lengths = ro.length[s].reshape(-1)
        prop = ro.proportions[s].reshape((-1,) + ro.counts.shape[-2:])
        vis = ro.visible[s].reshape(prop.shape)
        return ([prop[i, :max(int(lengths[i]), 1)] for i in range(prop.shape[0])],
                [vis[i, :max(int(lengths[i]), 1)] for i in range(prop.shape[0])], ro.leader[s].reshape(-1))

    # --- estimator
    def likelihoods(self, kind: str, setting: str, action_repeat: int) -> list:
        """One fitted KDE likelihood (and temperature) per trained seed (1 for a scripted prober)."""
        from isli.estimator.kde import KDELikelihood, fit_likelihood
        from isli.estimator.features import dataset_from_episodes

        est = self.ev.estimator
        fit_ar = int(est.fit_action_repeat) if est.fit_action_repeat is not None else action_repeat
        key = (kind, setting, fit_ar)
        if key in self._liks:
            return self._liks[key]
        num_seeds = len(self.source.seeds) if KINDS[kind].seeded else 1
        if KINDS[kind].ghost:  # no interaction by construction: the KDE has nothing to fit
            flat = KDELikelihood.from_table(np.zeros(1), np.array([0.0, 1.0]), np.zeros((1, 2)), self.max_steps,
                                            feature_name=est.feature, time_scale=est.time_scale)
            self._liks[key] = [(flat, 1.0, "flat: the passive prober never interacts")] * num_seeds
            return self._liks[key]
        t0 = time.perf_counter()
        per_seed = [([], [], []) for _ in range(num_seeds)]
        for n in self.fit_ns:
            ro, *_ = self.rollouts(kind, setting, n, self.fit_vs, est.fit_episodes, SPLIT_FIT, fit_ar, hide=False)
            for s in range(num_seeds):
                p, m, lead = self._episodes_of(ro, s)
                per_seed[s][0].extend(p)
                per_seed[s][1].extend(m)
                per_seed[s][2].extend(lead.tolist())
        out = []
        for s, (props, masks, leaders) in enumerate(per_seed):
            note = "kde"
            try:
                fit_idx = list(range(0, len(props), 2)) if est.fit_temperature else list(range(len(props)))
                ds = dataset_from_episodes([props[i] for i in fit_idx], [leaders[i] for i in fit_idx],
                                           masks=[masks[i] for i in fit_idx], horizon=self.max_steps,
                                           feature=est.feature, step_stride=est.step_stride,
                                           time_scale=est.time_scale)
                lik = fit_likelihood(ds, time_bins=est.time_bins, grid_size=est.grid_size, max_points=est.max_points,
                                     bandwidth=est.bandwidth, seed=s, epsilon=est.epsilon)
            except ValueError as err:  # e.g. no interaction at all in the calibration episodes
                lik = KDELikelihood.from_table(np.zeros(1), np.array([0.0, 1.0]), np.zeros((1, 2)), self.max_steps,
                                               feature_name=est.feature, time_scale=est.time_scale)
                note = f"flat: {err}"
                self.notes.append(f"{kind}/{setting}/seed {s}: likelihood is flat ({err})")
            temp = float(est.temperature)
            if est.fit_temperature and note == "kde":
                held = list(range(1, len(props), 2))
                temp = fit_temperature_ragged(lik, [props[i] for i in held], [masks[i] for i in held],
                                              [leaders[i] for i in held])
            lik.save(self.record.path / f"likelihood-{kind}-{setting}-ar{fit_ar}-seed{self.seed_label(kind, s)}.npz")
            out.append((lik, temp, note))
        self.log(f"[eval] fitted the {kind} likelihood ({setting}, action repeat {fit_ar}) on "
                 f"{len(per_seed[0][0])} episodes/seed at N = {self.fit_ns}, v_max = {self.fit_vs} "
                 f"in {time.perf_counter() - t0:.0f} s")
        self._liks[key] = out
        return out

    def motion_classifier(self, setting: str, action_repeat: int):
        """The logistic regression of the motion-classifier baseline, trained on calibration episodes."""
        from isli.probers.motion import MotionClassifier

        key = (setting, action_repeat)
        if key in self._mcs:
            return self._mcs[key]
        t0 = time.perf_counter()
        feats, valid, leaders, ids = [], [], [], []
        est = self.ev.estimator
        for n in self.ns:
            ro, *_ = self.rollouts("passive", setting, n, self.vs, est.fit_episodes, SPLIT_FIT, action_repeat,
                                   observed=True)
            f, ok = self._motion(ro)
            feats.append(f)
            valid.append(ok)
            leaders.append(ro.leader[0].reshape(-1))
            ids += self._ids(SPLIT_FIT, n, ro)
        width = max(f.shape[1] for f in feats)
        pad = lambda a, fill: np.pad(a, [(0, 0), (0, width - a.shape[1])] + [(0, 0)] * (a.ndim - 2),  # noqa: E731
                                     constant_values=fill)
        mc = MotionClassifier(c=self.ev.baselines.motion_c).fit(
            np.concatenate([pad(f, 0.0) for f in feats]), np.concatenate([pad(v, False) for v in valid]),
            np.concatenate(leaders), ids)
        if mc.constant:
            self.notes.append(f"motion_classifier/{setting}: no visible leader and follower in the calibration "
                              "episodes; it scores every visible agent alike (chance)")
        self.log(f"[eval] trained the motion classifier ({setting}) on {len(ids)} calibration episodes "
                 f"in {time.perf_counter() - t0:.0f} s")
        self._mcs[key] = mc
        return mc

    def _motion(self, ro):
        from isli.probers.motion import motion_features

        shape = ro.observed.shape  # (1, V, E, K, N, 2)
        obs = ro.observed[0].reshape((-1,) + shape[3:])
        vis = ro.visible[0].reshape((-1,) + shape[3:5])
        alive = ro.alive[0].reshape((-1, shape[3]))
        fs, oks = [], []
        for s in range(0, obs.shape[0], 16):
            f, ok = motion_features(obs[s:s + 16], vis[s:s + 16], alive[s:s + 16],
                                    stride=self.ev.baselines.motion_stride, dt=self.dt)
            fs.append(f)
            oks.append(ok)
        return np.concatenate(fs), np.concatenate(oks)

    @staticmethod
    def _ids(split, n, ro):
        return [(split, n, round(float(v), 6), int(e)) for v in ro.v_max for e in ro.episode]

    # --- scoring
    def _condition(self, name, setting, ar, n) -> dict:
        return {"experiment": self.ev.name, "prober": name, "env_setting": setting, "num_agents": n,
                "action_repeat": ar}

    def score_estimator(self, name, setting, ar, n, ro, liks, primary):
        """Episode rows of a prober scored by its KDE estimator; records posteriors of the primary condition."""
        condition = self._condition(name, setting, ar, n)
        frames = []
        for s in range(ro.counts.shape[0]):
            lik, temp, _ = liks[s]
            post, vis, ident = scoring.estimator_posterior(ro, s, lik, temp, (name, setting, ar, n, s))
            rows = scoring.episode_rows(condition, ro, s, self.seed_label(name, s), self.dt)
            frames.append(scoring.estimator_rows(rows, ro, s, post, ident, self.ev.estimator.threshold, self.dt,
                                                 self.hide_step))
            if primary and s == 0:
                self._record(condition, ro, post, vis)
        return frames

    def score_motion(self, setting, ar, n, ro):
        """Episode rows of the motion classifier on held-out (test) episodes."""
        mc = self.motion_classifier(setting, ar)
        f, ok = self._motion(ro)
        pred, conf, prob = mc.predict(f, ok, self._ids(SPLIT_TEST, n, ro))
        rows = scoring.episode_rows(self._condition("motion_classifier", setting, ar, n), ro, 0, 0, self.dt)
        return [scoring.classifier_rows(rows, ro.leader[0].reshape(-1), pred, conf, prob,
                                        self.ev.estimator.threshold)]

    def _record(self, condition: dict, ro, post, vis):
        recording.keep_posteriors(self, condition, ro, post, vis)

    def write_trajectory(self) -> None:
        """trajectory.npz and meta.json of the first recorded episode (replayed: same key, same episode)."""
        recording.write_trajectory(self)

    # --- the whole run
    def conditions(self):
        """The flat grid: (env setting, action repeat, rollout prober, the probers that read its rollouts)."""
        kinds = list(dict.fromkeys(rollout_prober(p) for p in self.ev.probers))
        for setting, ar, kind in itertools.product(self.ev.env_settings, self.ars, kinds):
            yield setting, ar, kind, [p for p in self.ev.probers if rollout_prober(p) == kind]

    def run_condition(self, setting, ar, kind, names, n, primary) -> list:
        """Roll out `kind` on the test episodes at N = n in chunks and score them for every prober in `names`."""
        ev = self.ev
        watchers = [p for p in names if p in WATCHES]
        liks = {p: self.likelihoods(kind, setting, ar) for p in names if p not in WATCHES}
        per_call = max(1, (2 * self.batch) // len(self.vs))
        frames = []
        for e0 in range(0, ev.episodes, per_call):
            ro, *_ = self.rollouts(kind, setting, n, self.vs, min(per_call, ev.episodes - e0), SPLIT_TEST, ar,
                                   first_episode=e0, observed=bool(watchers))
            for name in names:
                frames += (self.score_motion(setting, ar, n, ro) if name in WATCHES else
                           self.score_estimator(name, setting, ar, n, ro, liks[name], (name, setting, ar) == primary))
            del ro
        return frames

    def run(self) -> pd.DataFrame:
        ev = self.ev
        frames = []
        primary = (ev.probers[0], ev.env_settings[0], self.ars[0])
        for setting, ar, kind, names in self.conditions():
            if any(name not in WATCHES for name in names):  # fitted first, on their own calibration episodes
                self.likelihoods(kind, setting, ar)
            if any(name in WATCHES for name in names):
                self.motion_classifier(setting, ar)
            for n in self.ns:
                t0 = time.perf_counter()
                new = self.run_condition(setting, ar, kind, names, n, primary)
                acc = pd.concat(new).groupby("prober", sort=False)["correct"].mean()
                self.log(f"[eval] {ev.name}: N = {n}, {len(self.vs)} speeds x {ev.episodes} episodes, "
                         f"setting {setting}, {1 / (self.dt * ar):g} Hz: accuracy "
                         + ", ".join(f"{p} {a:.0%}" for p, a in acc.items())
                         + f" ({time.perf_counter() - t0:.0f} s)")
                frames += new
        episodes = pd.concat(frames, ignore_index=True)
        episodes.insert(episodes.columns.get_loc("episode") + 1, "episode_uid",
                        [episode_uid(n, v, s, e) for n, v, s, e in
                         zip(episodes["num_agents"], episodes["v_max"], episodes["seed"], episodes["episode"])])
        self.write_trajectory()
        return episodes
