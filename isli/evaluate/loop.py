"""The evaluation of one trained run, as a flat loop over conditions: roll out every prober in every env
setting and swarm size, fit each prober's KDE likelihood on calibration episodes disjoint from the test
episodes, score the test episodes, and keep the recorded posteriors and one trajectory. The record's
lifecycle and the command line are isli.evaluate.cli's; the definitions are in its docstring.
"""
from __future__ import annotations

import itertools
import time

import pandas as pd

from isli.evaluate.config import action_repeats, grid_num_agents, grid_v_max
from isli.evaluate import calibration, recording, scoring
from isli.evaluate.calibration import SPLIT_TEST
from isli.evaluate.scoring import episode_uid
from isli.probers.policy import KINDS
from isli.probers.registry import WATCHES, make_policy, rollout_prober
from isli.evaluate.source import EvalError, Source
from isli.estimator.names import MODES as POSTERIOR_MODES
from isli.runs.stops import raise_if_stopped
from isli.runs.progress import remaining
from isli.runs.record import RunRecord


# ------------------------------------------------------------------------------------------- the evaluation
class Evaluation:
    """Every rollout, fit and score of one eval config on one source run."""

    def __init__(self, source: Source, ev, record: RunRecord, log=print):
        self.source, self.ev, self.record, self.log = source, ev, record, log
        self.ns = grid_num_agents(ev)
        self.vs = grid_v_max(ev)
        self.ars = action_repeats(ev)
        est = ev.estimator
        # with a fit per tested N, fit_num_agents is unused: the envs checked are the tested ones
        pooled = sorted(dict.fromkeys(int(n) for n in est.fit_num_agents))
        self.fit_ns = list(self.ns) if est.fit_per_num_agents else pooled
        self.fit_vs = [float(v) for v in est.fit_v_max] if est.fit_v_max is not None else [source.train_v_max]
        self.base_env = dict(source.container["env"])
        self.base_env.update(dict(ev.env))
        self.batch = int(min(ev.batch_size, max(len(self.vs) * ev.episodes, len(self.fit_vs) * est.fit_episodes)))
        self.dt = None
        self.hide_step = -1
        self._liks: dict = {}  # the fitted calibration, per condition (isli.evaluate.calibration)
        self._mcs: dict = {}
        self.notes: list = []
        self._check_envs()
        self.fit_grid = calibration.FitGrid(tuple(self.fit_ns), tuple(self.fit_vs), tuple(self.ns), tuple(self.vs),
                                            self.max_steps, self.dt)
        self.recording = recording.Recording(ev.record, self.ns, source.train_v_max, self.hide_step, self.dt)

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

    # --- calibration (isli.evaluate.calibration): fitted on their own episodes, cached per condition
    def likelihoods(self, kind: str, setting: str, action_repeat: int, n: int) -> list:
        """One fitted KDE likelihood (and temperature) per trained seed (1 for a scripted prober) for the test
        episodes at N = n: the one pooled fit, or n's own when est.fit_per_num_agents."""
        est = self.ev.estimator
        at_n = int(n) if est.fit_per_num_agents else None
        key = (kind, setting, calibration.fit_action_repeat(est, action_repeat), at_n)
        if key not in self._liks:
            num_seeds = len(self.source.seeds) if KINDS[kind].seeded else 1
            self._liks[key], notes = calibration.fit_likelihoods(
                self.rollouts, est, self.fit_grid, kind, setting, action_repeat, num_seeds=num_seeds,
                seed_label=lambda s: self.seed_label(kind, s), save_dir=self.record.path, log=self.log,
                at_num_agents=at_n)
            self.notes += notes
        return self._liks[key]

    def motion_classifier(self, setting: str, action_repeat: int):
        """The logistic regression of the motion-classifier baseline, trained on calibration episodes."""
        key = (setting, action_repeat)
        if key not in self._mcs:
            self._mcs[key], notes = calibration.fit_motion_classifier(
                self.rollouts, self.ev.estimator, self.ev.baselines, self.fit_grid, setting, action_repeat,
                log=self.log)
            self.notes += notes
        return self._mcs[key]

    def _motion(self, ro):
        return calibration.motion_features_of(ro, stride=self.ev.baselines.motion_stride, dt=self.dt)

    @staticmethod
    def _ids(split, n, ro):
        return calibration.episode_ids(split, n, ro)

    # --- scoring
    def _condition(self, name, setting, ar, n) -> dict:
        return {"experiment": self.ev.name, "prober": name, "env_setting": setting, "num_agents": n,
                "action_repeat": ar}

    def score_estimator(self, name, setting, ar, n, ro, liks, primary):
        """Episode rows of a prober scored by its KDE estimator; records posteriors of the primary condition."""
        condition = self._condition(name, setting, ar, n)
        mode = self.ev.estimator.mode
        frames = []
        for s in range(ro.counts.shape[0]):
            lik, temp, _ = liks[s]
            tie = (name, setting, ar, n, s)
            post, vis, ident = scoring.estimator_posterior(ro, s, lik, temp, tie, mode=mode)
            rows = scoring.episode_rows(condition, ro, s, self.seed_label(name, s), self.dt)
            rows = scoring.estimator_rows(rows, ro, s, post, ident, self.ev.estimator.threshold, self.dt,
                                          self.hide_step)
            for other in (m for m in POSTERIOR_MODES if m != mode):  # every record shows both posteriors
                other_post, _, other_ident = scoring.estimator_posterior(ro, s, lik, temp, tie, mode=other)
                rows = scoring.other_posterior_rows(rows, ro, s, other_post, other_ident, other)
            frames.append(rows)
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
        self.recording.keep_posteriors(condition, ro, post, vis, seed=self.seed_label(condition["prober"], 0))

    def replay(self, name: str, setting: str, n: int, v: float, episode: int, action_repeat: int):
        """(isli.evaluate.rollout.trajectory_of's dict, env params) of one test episode, played again with its key."""
        from isli.evaluate.rollout import trajectory_of

        policy, envp, key = self.policy(rollout_prober(name), setting, n, action_repeat)
        hiding = self.hide_step >= 0
        traj = trajectory_of(policy, self.source.params if policy.seeded else None, envp, v, episode, key,
                             action_repeat=action_repeat, hide_step=self.hide_step if hiding else -1,
                             hide_followers=self.ev.disconnect.num_hidden if hiding else 0, batch_size=self.batch)
        return traj, envp

    def write_trajectory(self) -> None:
        """trajectory.npz and meta.json of the first recorded episode (replayed: same key, same episode)."""
        self.recording.write_trajectory(self.replay, self.record.path, self.ev.name,
                                        seed_label=lambda name: self.seed_label(name, 0))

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
        liks = {p: self.likelihoods(kind, setting, ar, n) for p in names if p not in WATCHES}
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
        conditions = list(self.conditions())
        total, done, start = len(conditions) * sum(n + 1 for n in self.ns), 0, time.perf_counter()
        for setting, ar, kind, names in conditions:
            if any(name in WATCHES for name in names):
                self.motion_classifier(setting, ar)
            for n in self.ns:
                if any(name not in WATCHES for name in names):  # fitted first, on their own calibration episodes
                    self.likelihoods(kind, setting, ar, n)
                t0 = time.perf_counter()
                new = self.run_condition(setting, ar, kind, names, n, primary)
                raise_if_stopped()  # a Ctrl-C while its programs compiled
                done += n + 1
                acc = pd.concat(new).groupby("prober", sort=False)["correct"].mean()
                self.log(f"[eval] {ev.name}: N = {n}, {len(self.vs)} speeds x {ev.episodes} episodes, "
                         f"setting {setting}, {1 / (self.dt * ar):g} Hz: accuracy "
                         + ", ".join(f"{p} {a:.0%}" for p, a in acc.items())
                         + f" ({time.perf_counter() - t0:.0f} s; {remaining(time.perf_counter() - start, done, total)})")
                frames += new
        episodes = pd.concat(frames, ignore_index=True)
        episodes.insert(episodes.columns.get_loc("episode") + 1, "episode_uid",
                        [episode_uid(n, v, s, e) for n, v, s, e in
                         zip(episodes["num_agents"], episodes["v_max"], episodes["seed"], episodes["episode"])])
        self.write_trajectory()
        return episodes
