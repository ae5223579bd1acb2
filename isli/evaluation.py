"""The evaluation of one trained run, as a flat loop over conditions: roll out every prober in every env
setting and swarm size, fit each prober's KDE likelihood on calibration episodes disjoint from the test
episodes, score the test episodes, and keep the recorded posteriors and one trajectory. The record's
lifecycle and the command line are isli.evaluate's; the definitions are in its docstring.
"""
from __future__ import annotations

import hashlib
import json
import time

import numpy as np
import pandas as pd

from isli.eval_config import action_repeats, grid_num_agents, grid_v_max
from isli.estimator_batch import fit_temperature_ragged, posterior_to_end, recovery_times, tie_breaker
from isli.eval_source import EvalError, Source
from isli.tracking import RunRecord


SPLIT_TEST, SPLIT_FIT = 0, 1  # disjoint key streams: test episodes never serve the fit


# ------------------------------------------------------------------------------------------- identity
def eval_identity(source_run: str, ev: dict, drop=()) -> str:
    """10 hex of sha256(source run id + the resolved eval config, less `drop` keys)."""
    body = {k: v for k, v in ev.items() if k not in drop}
    text = json.dumps({"source_run": source_run, "eval": body}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:10]


def episode_uid(num_agents: int, v_max: float, seed: int, episode: int) -> int:
    """A readable id, unique per (N, v_max, seed, episode): NN VVV SS EEEEE (v in mm/s)."""
    return ((int(num_agents) * 1000 + int(round(v_max * 1000))) * 100 + int(seed)) * 100_000 + int(episode)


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
    def rollouts(self, kind: str, setting: str, n: int, vs, episodes: int, split: int, action_repeat: int,
                 first_episode: int = 0, hide: bool = True, observed: bool = False):
        import jax

        from isli.baselines import make_policy
        from isli.rollout import evaluate_policy

        envp = self.env_params(setting, n)
        b = self.ev.baselines
        policy = make_policy(kind, envp, net=self.source.net, greedy=b.greedy, passive_follow=b.passive_follow,
                             passive_standoff=b.passive_standoff, sweep_dwell_s=b.sweep_dwell_s,
                             action_repeat=action_repeat)
        key = jax.random.fold_in(jax.random.fold_in(jax.random.PRNGKey(self.ev.seed), split), n)
        hiding = hide and self.hide_step >= 0
        return evaluate_policy(policy, self.source.params if kind == "learned" else None, envp, vs, episodes, key,
                               first_episode=first_episode, action_repeat=action_repeat,
                               hide_step=self.hide_step if hiding else -1,
                               hide_followers=self.ev.disconnect.num_hidden if hiding else 0,
                               batch_size=self.batch, record_observed=observed), policy, envp, key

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
        from isli.identify import KDELikelihood, dataset_from_episodes, fit_likelihood

        est = self.ev.estimator
        fit_ar = int(est.fit_action_repeat) if est.fit_action_repeat is not None else action_repeat
        key = (kind, setting, fit_ar)
        if key in self._liks:
            return self._liks[key]
        num_seeds = len(self.source.seeds) if kind == "learned" else 1
        if kind == "passive":  # no interaction by construction: the KDE has nothing to fit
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
            seed_label = self.source.seeds[s] if kind == "learned" else 0
            lik.save(self.record.path / f"likelihood-{kind}-{setting}-ar{fit_ar}-seed{seed_label}.npz")
            out.append((lik, temp, note))
        self.log(f"[eval] fitted the {kind} likelihood ({setting}, action repeat {fit_ar}) on "
                 f"{len(per_seed[0][0])} episodes/seed at N = {self.fit_ns}, v_max = {self.fit_vs} "
                 f"in {time.perf_counter() - t0:.0f} s")
        self._liks[key] = out
        return out

    def motion_classifier(self, setting: str, action_repeat: int):
        """The logistic regression of the motion-classifier baseline, trained on calibration episodes."""
        from isli.baselines import MotionClassifier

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
        from isli.baselines import motion_features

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
    def _base_rows(self, name, setting, ar, n, ro, s, seed_label):
        V, E = ro.v_max.size, ro.episode.size
        lengths = ro.length[s].reshape(-1)
        from isli.identifiability import argmax_correct  # lazy, like every JAX-side import here

        counts = ro.counts[s].reshape((V * E,) + ro.counts.shape[-2:])
        final_q = counts[np.arange(V * E), np.maximum(lengths - 1, 0)]
        leader = ro.leader[s].reshape(-1)
        q_tot = final_q.sum(-1)
        return pd.DataFrame({
            "experiment": self.ev.name, "prober": name, "env_setting": setting, "num_agents": n,
            "v_max": np.repeat(ro.v_max.astype(float).round(6), E), "seed": seed_label,
            "episode": np.tile(ro.episode, V), "leader": leader,
            "episode_return": ro.returns[s].reshape(-1).astype(float),
            "episode_length_s": lengths * self.dt, "reached_goal": ro.reached_goal[s].reshape(-1),
            "prober_lost": ro.prober_lost[s].reshape(-1),
            "leader_share": np.where(q_tot > 0, final_q[np.arange(V * E), leader] / np.maximum(q_tot, 1), 0.0),
            "argmax_correct": argmax_correct(final_q.astype(float), leader),
            "action_repeat": ar, "control_hz": 1.0 / (self.dt * ar),
        })

    def score_estimator(self, name, setting, ar, n, ro, liks, primary):
        """Episode rows of a prober scored by its KDE estimator; records posteriors of the primary condition."""
        from isli.identify import identify
        from isli.metrics import brier_per_episode, first_stay_above

        est = self.ev.estimator
        V, E = ro.v_max.size, ro.episode.size
        frames = []
        for s in range(ro.counts.shape[0]):
            lik, temp, _ = liks[s]
            seed_label = self.source.seeds[s] if name == "learned" else 0
            lengths = ro.length[s].reshape(-1)
            prop = ro.proportions[s].reshape((V * E,) + ro.counts.shape[-2:])
            vis = ro.visible[s].reshape(prop.shape)
            post = posterior_to_end(lik, prop, vis, lengths, temp)
            ident = identify(post, tie_breaker(name, setting, ar, n, s))
            leader = ro.leader[s].reshape(-1)
            p_true = post[np.arange(V * E), :, leader]
            step = first_stay_above(p_true, est.threshold)  # row k of post is env step k + 1
            found = step < post.shape[1]
            rows = self._base_rows(name, setting, ar, n, ro, s, seed_label)
            rows["prediction"] = ident.prediction
            rows["confidence"] = ident.confidence
            rows["correct"] = ident.prediction == leader
            rows["identified"] = found
            rows["time_to_id_s"] = np.where(found, (step + 1) * self.dt, np.inf)
            rows["brier"] = brier_per_episode(post[:, -1], leader)
            if self.hide_step >= 0:
                b, lo, rec = recovery_times(p_true, lengths, self.hide_step - 1, self.dt)
                rows["leader_posterior_before_hide"], rows["leader_posterior_min_after_hide"] = b, lo
                rows["recovery_time_s"] = rec
                hidden = ro.hidden[s].reshape(V * E, n)
                rows["hidden_agents"] = [",".join(str(i) for i in np.flatnonzero(h)) for h in hidden]
            frames.append(rows)
            if primary and s == 0:
                self._record(name, setting, ar, n, ro, post, vis, lengths, leader)
        return frames

    def score_motion(self, setting, ar, n, ro):
        """Episode rows of the motion classifier on held-out (test) episodes."""
        from isli.metrics import brier_per_episode

        mc = self.motion_classifier(setting, ar)
        f, ok = self._motion(ro)
        pred, conf, prob = mc.predict(f, ok, self._ids(SPLIT_TEST, n, ro))
        leader = ro.leader[0].reshape(-1)
        rows = self._base_rows("motion_classifier", setting, ar, n, ro, 0, 0)
        p_true = prob[np.arange(len(leader)), leader]
        found = p_true > self.ev.estimator.threshold
        rows["prediction"], rows["confidence"], rows["correct"] = pred, conf, pred == leader
        rows["identified"] = found
        # it decides after watching the whole episode
        rows["time_to_id_s"] = np.where(found, rows["episode_length_s"], np.inf)
        rows["brier"] = brier_per_episode(prob, leader)
        return [rows]

    def _record(self, name, setting, ar, n, ro, post, vis, lengths, leader):
        rec = self.ev.record
        wanted = [m for m in rec.posterior_num_agents if m in self.ns] or [min(self.ns)]
        if n not in wanted or rec.posterior_episodes <= 0:
            return
        if any(r[0] == n for r in self.recorded):
            return
        E = ro.episode.size
        vi = int(np.argmin(np.abs(ro.v_max - self.source.train_v_max)))
        cand = np.arange(vi * E, (vi + 1) * E)
        if self.hide_step >= 0:  # prefer episodes still running when the agents vanish
            alive = cand[lengths[cand] > self.hide_step]
            cand = np.concatenate([alive, np.setdiff1d(cand, alive)])
        for i in cand[:rec.posterior_episodes]:
            k = int(max(lengths[i], 1))
            v = round(float(ro.v_max[vi]), 6)
            e = int(ro.episode[i - vi * E])
            uid = episode_uid(n, v, self.source.seeds[0] if name == "learned" else 0, e)
            steps = np.arange(k)
            self.posterior_rows.append(pd.DataFrame({
                "experiment": self.ev.name, "episode": uid,
                "step": np.repeat(steps + 1, n), "time_s": np.repeat((steps + 1) * self.dt, n),
                "agent": np.tile(np.arange(n), k), "posterior": post[i, :k].reshape(-1),
                "is_leader": np.tile(np.arange(n) == leader[i], k), "visible": vis[i, :k].reshape(-1),
                "num_agents": n, "v_max": v, "seed": self.source.seeds[0] if name == "learned" else 0,
                "prober": name, "env_setting": setting, "action_repeat": ar,
            }))
            self.recorded.append((n, v, e, uid, name, setting, ar))

    def write_trajectory(self) -> None:
        """trajectory.npz and meta.json of the first recorded episode (replayed: same key, same episode)."""
        from isli.rollout import trajectory_of

        if not self.recorded:
            return
        n, v, e, uid, name, setting, ar = self.recorded[0]
        _, policy, envp, key = self._policy_for(name, setting, n, ar)
        hiding = self.hide_step >= 0
        traj = trajectory_of(policy, self.source.params if policy.seeded else None, envp, v, e, key,
                             action_repeat=ar, hide_step=self.hide_step if hiding else -1,
                             hide_followers=self.ev.disconnect.num_hidden if hiding else 0, batch_size=self.batch)
        length = int(traj["length"][0])
        hidden = [int(i) for i in np.flatnonzero(traj["hidden"][0])] if (hiding or envp.hide_mask is not None) else []
        if self.ev.record.trajectory:
            np.savez_compressed(
                self.record.path / "trajectory.npz", positions=traj["positions"][0, :length].astype(np.float32),
                headings=traj["headings"][0, :length].astype(np.float32),
                prober=traj["prober"][0, :length].astype(np.float32), goal=traj["goal"][0].astype(np.float32),
                leader=np.int64(traj["leader"][0]), r_p=np.float64(envp.r_p), dt=np.float64(self.dt),
                hidden_agents=np.asarray(hidden, np.int64), episode=np.int64(uid))
        hide_time = self.hide_step * self.dt if hiding else None
        self.meta = {"experiment": self.ev.name, "num_agents": n, "v_max": v, "episode": uid, "prober": name,
                     "env_setting": setting, "action_repeat": ar, "control_hz": 1.0 / (self.dt * ar),
                     "leader": int(traj["leader"][0]), "hide_time_s": hide_time, "hidden_agents": hidden,
                     # False when this episode ended (goal reached or prober lost) before the hiding time
                     "hidden_in_episode": bool(hiding and length > self.hide_step),
                     "episode_length_s": length * self.dt, "dt": self.dt, "r_p": float(envp.r_p),
                     "seed": self.source.seeds[0] if name == "learned" else 0}

    def _policy_for(self, name, setting, n, ar):
        import jax

        from isli.baselines import make_policy, rollout_prober

        envp = self.env_params(setting, n)
        b = self.ev.baselines
        policy = make_policy(rollout_prober(name), envp, net=self.source.net, greedy=b.greedy,
                             passive_follow=b.passive_follow, passive_standoff=b.passive_standoff,
                             sweep_dwell_s=b.sweep_dwell_s, action_repeat=ar)
        key = jax.random.fold_in(jax.random.fold_in(jax.random.PRNGKey(self.ev.seed), SPLIT_TEST), n)
        return None, policy, envp, key

    # --- the whole run
    def run(self) -> pd.DataFrame:
        from isli.baselines import rollout_prober

        ev = self.ev
        frames = []
        primary = (ev.probers[0], ev.env_settings[0], self.ars[0])
        for setting in ev.env_settings:
            for ar in self.ars:
                kinds = list(dict.fromkeys(rollout_prober(p) for p in ev.probers))
                for kind in kinds:
                    names = [p for p in ev.probers if rollout_prober(p) == kind]
                    liks = {p: self.likelihoods(kind, setting, ar) for p in names if p != "motion_classifier"}
                    if "motion_classifier" in names:
                        self.motion_classifier(setting, ar)
                    for n in self.ns:
                        t0 = time.perf_counter()
                        new = []
                        per_call = max(1, (2 * self.batch) // len(self.vs))
                        for e0 in range(0, ev.episodes, per_call):
                            ro, *_ = self.rollouts(kind, setting, n, self.vs, min(per_call, ev.episodes - e0),
                                                   SPLIT_TEST, ar, first_episode=e0,
                                                   observed="motion_classifier" in names)
                            for name in names:
                                if name == "motion_classifier":
                                    new += self.score_motion(setting, ar, n, ro)
                                else:
                                    new += self.score_estimator(name, setting, ar, n, ro, liks[name],
                                                                (name, setting, ar) == primary)
                            del ro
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
