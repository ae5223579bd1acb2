"""What an evaluation keeps beyond its episode rows: the posterior of a few recorded episodes per N (the
posterior timeline figure) and one replayed trajectory with its meta.json (the episode figures).

`Recording` owns them; the loop (isli.evaluate.loop) hands it each scored condition and, at the end, a function
that replays one episode. Nothing here reads the loop's state.
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from isli.evaluate.scoring import episode_uid, posterior_frame


class Recording:
    """The recorded posteriors (posterior_rows: frames of isli.evaluate.scoring.posterior_frame), the episodes they
    came from (recorded: (N, v, episode, uid, prober, setting, action repeat)) and the meta.json of the replayed
    one (meta), for one evaluation.

    record_cfg: eval.record; ns: the test swarm sizes; train_v_max: the trained speed (the recorded episodes are
    at the grid speed nearest it); hide_step: the step the disconnection hides agents at (-1: none); dt: s.
    """

    def __init__(self, record_cfg, ns, train_v_max: float, hide_step: int, dt: float):
        self.cfg, self.ns, self.train_v_max, self.hide_step, self.dt = record_cfg, list(ns), train_v_max, hide_step, dt
        self.posterior_rows: list = []
        self.recorded: list = []
        self.meta: dict | None = None

    def keep_posteriors(self, condition: dict, ro, post, vis, seed: int) -> None:
        """Keep the posterior rows of the first `record.posterior_episodes` episodes at the speed nearest the
        trained one, once per recorded N (seed: the trained seed of rollout seed index 0)."""
        rec, n = self.cfg, condition["num_agents"]
        wanted = [m for m in rec.posterior_num_agents if m in self.ns] or [min(self.ns)]
        if n not in wanted or rec.posterior_episodes <= 0 or any(r[0] == n for r in self.recorded):
            return
        E = ro.episode.size
        lengths, leader = ro.length[0].reshape(-1), ro.leader[0].reshape(-1)
        vi = int(np.argmin(np.abs(ro.v_max - self.train_v_max)))
        cand = np.arange(vi * E, (vi + 1) * E)
        if self.hide_step >= 0:  # prefer episodes still running when the agents vanish
            alive = cand[lengths[cand] > self.hide_step]
            cand = np.concatenate([alive, np.setdiff1d(cand, alive)])
        v = round(float(ro.v_max[vi]), 6)
        for i in cand[:rec.posterior_episodes]:
            e = int(ro.episode[i - vi * E])
            uid = episode_uid(n, v, seed, e)
            self.posterior_rows.append(posterior_frame(condition, uid, post[i], vis[i], leader[i], lengths[i], v,
                                                       seed, self.dt))
            self.recorded.append((n, v, e, uid, condition["prober"], condition["env_setting"],
                                  condition["action_repeat"]))

    def write_trajectory(self, replay: Callable, folder: Path, experiment: str, seed_label: Callable[[str], int],
                         ) -> None:
        """trajectory.npz (when record.trajectory) and meta of the first recorded episode, replayed with the same key:
        replay(prober, setting, n, v, episode, action_repeat) -> (isli.evaluate.rollout.trajectory_of's dict, env
        params)."""
        if not self.recorded:
            return
        n, v, e, uid, name, setting, ar = self.recorded[0]
        traj, envp = replay(name, setting, n, v, e, ar)
        hiding = self.hide_step >= 0
        length = int(traj["length"][0])
        hidden = [int(i) for i in np.flatnonzero(traj["hidden"][0])] if (hiding or envp.hide_mask is not None) else []
        if self.cfg.trajectory:
            np.savez_compressed(
                Path(folder) / "trajectory.npz", positions=traj["positions"][0, :length].astype(np.float32),
                headings=traj["headings"][0, :length].astype(np.float32),
                prober=traj["prober"][0, :length].astype(np.float32), goal=traj["goal"][0].astype(np.float32),
                leader=np.int64(traj["leader"][0]), r_p=np.float64(envp.r_p), dt=np.float64(self.dt),
                hidden_agents=np.asarray(hidden, np.int64), episode=np.int64(uid))
        hide_time = self.hide_step * self.dt if hiding else None
        self.meta = {"experiment": experiment, "num_agents": n, "v_max": v, "episode": uid, "prober": name,
                     "env_setting": setting, "action_repeat": ar, "control_hz": 1.0 / (self.dt * ar),
                     "leader": int(traj["leader"][0]), "hide_time_s": hide_time, "hidden_agents": hidden,
                     # False when this episode ended (goal reached or prober lost) before the hiding time
                     "hidden_in_episode": bool(hiding and length > self.hide_step),
                     "episode_length_s": length * self.dt, "dt": self.dt, "r_p": float(envp.r_p),
                     "seed": seed_label(name)}
