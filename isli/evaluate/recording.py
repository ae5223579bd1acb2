"""What an evaluation keeps beyond its episode rows: the posterior of a few recorded episodes per N (the
posterior timeline figure) and one replayed trajectory with its meta.json (the episode figures).

Both read the `Evaluation` (isli.evaluate.loop) they serve: its grid, record folder and source run.
"""
from __future__ import annotations

import numpy as np

from isli.evaluate.scoring import episode_uid, posterior_frame
from isli.probers.registry import rollout_prober


def keep_posteriors(evaluation, condition: dict, ro, post, vis) -> None:
    """Keep the posterior rows of the first `record.posterior_episodes` episodes at the speed nearest the
    trained one, once per recorded N."""
    rec, n = evaluation.ev.record, condition["num_agents"]
    wanted = [m for m in rec.posterior_num_agents if m in evaluation.ns] or [min(evaluation.ns)]
    if n not in wanted or rec.posterior_episodes <= 0 or any(r[0] == n for r in evaluation.recorded):
        return
    E = ro.episode.size
    lengths, leader = ro.length[0].reshape(-1), ro.leader[0].reshape(-1)
    vi = int(np.argmin(np.abs(ro.v_max - evaluation.source.train_v_max)))
    cand = np.arange(vi * E, (vi + 1) * E)
    if evaluation.hide_step >= 0:  # prefer episodes still running when the agents vanish
        alive = cand[lengths[cand] > evaluation.hide_step]
        cand = np.concatenate([alive, np.setdiff1d(cand, alive)])
    seed = evaluation.seed_label(condition["prober"], 0)
    v = round(float(ro.v_max[vi]), 6)
    for i in cand[:rec.posterior_episodes]:
        e = int(ro.episode[i - vi * E])
        uid = episode_uid(n, v, seed, e)
        evaluation.posterior_rows.append(posterior_frame(condition, uid, post[i], vis[i], leader[i], lengths[i], v,
                                                         seed, evaluation.dt))
        evaluation.recorded.append((n, v, e, uid, condition["prober"], condition["env_setting"],
                                    condition["action_repeat"]))


def write_trajectory(evaluation) -> None:
    """trajectory.npz and meta.json of the first recorded episode (replayed: same key, same episode)."""
    from isli.evaluate.rollout import trajectory_of

    if not evaluation.recorded:
        return
    n, v, e, uid, name, setting, ar = evaluation.recorded[0]
    policy, envp, key = evaluation.policy(rollout_prober(name), setting, n, ar)
    hiding = evaluation.hide_step >= 0
    traj = trajectory_of(policy, evaluation.source.params if policy.seeded else None, envp, v, e, key,
                         action_repeat=ar, hide_step=evaluation.hide_step if hiding else -1,
                         hide_followers=evaluation.ev.disconnect.num_hidden if hiding else 0,
                         batch_size=evaluation.batch)
    length = int(traj["length"][0])
    hidden = [int(i) for i in np.flatnonzero(traj["hidden"][0])] if (hiding or envp.hide_mask is not None) else []
    if evaluation.ev.record.trajectory:
        np.savez_compressed(
            evaluation.record.path / "trajectory.npz", positions=traj["positions"][0, :length].astype(np.float32),
            headings=traj["headings"][0, :length].astype(np.float32),
            prober=traj["prober"][0, :length].astype(np.float32), goal=traj["goal"][0].astype(np.float32),
            leader=np.int64(traj["leader"][0]), r_p=np.float64(envp.r_p), dt=np.float64(evaluation.dt),
            hidden_agents=np.asarray(hidden, np.int64), episode=np.int64(uid))
    hide_time = evaluation.hide_step * evaluation.dt if hiding else None
    evaluation.meta = {"experiment": evaluation.ev.name, "num_agents": n, "v_max": v, "episode": uid, "prober": name,
                 "env_setting": setting, "action_repeat": ar, "control_hz": 1.0 / (evaluation.dt * ar),
                 "leader": int(traj["leader"][0]), "hide_time_s": hide_time, "hidden_agents": hidden,
                 # False when this episode ended (goal reached or prober lost) before the hiding time
                 "hidden_in_episode": bool(hiding and length > evaluation.hide_step),
                 "episode_length_s": length * evaluation.dt, "dt": evaluation.dt, "r_p": float(envp.r_p),
                 "seed": evaluation.seed_label(name, 0)}
