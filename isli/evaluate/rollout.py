"""Evaluation rollouts: E episodes of a prober (learned or scripted) at one static N, in one jitted program.

    policy = learned_policy(net, env_params)            # isli.probers.policy; or scripted_policy("random", env_params)
    out = evaluate_policy(policy, params, env_params, v_max=[0.3, 0.5], num_episodes=8, key=key)
    out.proportions                                     # (S, V, E, K, N) interaction shares R_k per step

Axes: S trained seeds (the leading axis of a checkpoint's params; 1 for a scripted prober),
V agent speeds v_max (a traced EnvParams field, so one compile serves every speed), E episodes,
K sim steps, N agents (static: one compile per N). Inside the program the V x E episodes are one
flat batch of `batch_size` envs, so the compiled shape depends on N and the batch size only.

Episodes never auto-reset: each runs K = env.max_steps sim steps, and once it is done (terminated
or truncated) its state is frozen and `alive` is False for the remaining steps. Row k of every
per-step array is the state after sim step k + 1 (time (k + 1) * dt).

* action_repeat k holds each action for k sim steps, and the policy (and its S5 state) sees only
  every k-th observation: the 5 Hz control-rate test at a 20 Hz sim is k = 4. The observation's step
  index still counts sim steps, so k * dt stays the time in seconds, as in training.
* Disconnection: from sim step `hide_step` on, `hide_followers` agents drawn per episode among the
  followers (never the leader) vanish from the prober's view (env hide_mask / hide_step); or the
  env's own static `hide_agents`, when hide_followers is 0.
* Common random numbers: episode e's swarm (spawn, goal, leader, observation noise) depends only on
  (key, e), never on the prober or on the trained seed, so probers and seeds face the same episodes.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from isli.env.params import EnvParams
from isli.estimator.features import visible_shares
from isli.probers.program import Batch, compiled_rollout
from isli.probers.policy import Policy


@dataclass
class Rollouts:
    """Episodes of one prober at one N, on the host (numpy), axes (S, V, E, ...); see `Batch`.

    v_max: (V,); episode: (E,) episode indices (the key index: disjoint key streams per split).
    trajectory: None or a dict for episode 0 of speed 0: positions (S, K, N, 2), headings (S, K, N),
    prober (S, K, 2), goal (S, 2) (the learned prober's seeds differ; the swarm's start is shared).
    """

    counts: np.ndarray
    visible: np.ndarray
    alive: np.ndarray
    returns: np.ndarray
    length: np.ndarray
    leader: np.ndarray
    reached_goal: np.ndarray
    prober_lost: np.ndarray
    hidden: np.ndarray
    actions: np.ndarray
    v_max: np.ndarray
    episode: np.ndarray
    num_agents: int
    dt: float
    action_repeat: int = 1
    hide_step: int = -1
    trajectory: Optional[dict] = None
    observed: Optional[np.ndarray] = None

    @property
    def proportions(self) -> np.ndarray:
        """R_k = q_k / sum_i q_k,i per step (S, V, E, K, N) float32; 0 before any interaction."""
        return visible_shares(self.counts.astype(np.float32))

    @property
    def num_steps(self) -> int:
        return int(self.counts.shape[-2])


def episode_keys(key, episodes: Sequence[int]):
    """One key per episode index: fold_in(key, e), so a chunked run equals an unchunked one."""
    return jax.vmap(lambda e: jax.random.fold_in(key, e))(jnp.asarray(np.asarray(episodes), jnp.uint32))


def evaluate_policy(policy: Policy, policy_params, env_params: EnvParams, v_max: Sequence[float],
                    num_episodes: int, key, *, first_episode: int = 0, num_steps: int | None = None,
                    action_repeat: int = 1, hide_step: int = -1, hide_followers: int = 0,
                    batch_size: int = 64, record_trajectory: bool = False,
                    record_observed: bool = False) -> Rollouts:
    """Run E episodes per speed (episode indices first_episode .. + E) and gather them on the host.

    The V x E episodes are cut into batches of `batch_size` envs (the last is padded), so every
    call at this N reuses one compiled program. num_steps: K, default env_params.max_steps.
    """
    v_max = np.asarray(v_max, np.float32).reshape(-1)
    if v_max.size == 0:
        raise ValueError("v_max is empty: give at least one agent speed")
    if num_episodes < 1:
        raise ValueError(f"num_episodes must be >= 1, got {num_episodes}")
    if batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size}")
    num_steps = int(env_params.max_steps if num_steps is None else num_steps)
    if hide_followers < 0 or hide_followers >= env_params.num_agents:
        raise ValueError(f"hide_followers={hide_followers} must be in 0..{env_params.num_agents - 1} "
                         f"(N = {env_params.num_agents}; the leader is never hidden)")
    episodes = np.arange(first_episode, first_episode + num_episodes)
    flat_v = np.repeat(v_max, num_episodes)
    flat_e = np.tile(episodes, v_max.size)
    total = flat_v.size  # a batch larger than total wraps around (same program, duplicates dropped)
    # the trajectory of batch element 0 rides along in every batch (cheap), so one program serves all
    fn = compiled_rollout(policy, num_steps, int(action_repeat), int(hide_followers), True, bool(record_observed))
    parts, traj = [], None
    for start in range(0, total, batch_size):
        idx = np.arange(start, start + batch_size) % total  # pad the last batch by wrapping around
        keys = episode_keys(key, flat_e[idx])
        out = jax.device_get(fn(policy_params, env_params, jnp.asarray(flat_v[idx]), keys, jnp.int32(hide_step)))
        if start == 0 and record_trajectory:
            traj = {k: np.asarray(v) for k, v in out.trajectory.items()}
        keep = min(batch_size, total - start)  # padded duplicates are dropped
        parts.append(jax.tree_util.tree_map(lambda x: np.asarray(x)[:, :keep], out._replace(trajectory=None)))
    cat = {name: None if parts[0][i] is None else np.concatenate([p[i] for p in parts], axis=1)
           for i, name in enumerate(Batch._fields) if name != "trajectory"}

    def unflat(x):
        return None if x is None else x.reshape((x.shape[0], v_max.size, num_episodes) + x.shape[2:])

    return Rollouts(
        counts=unflat(cat["counts"]), visible=unflat(cat["visible"]), alive=unflat(cat["alive"]),
        returns=unflat(cat["returns"]), length=unflat(cat["length"]), leader=unflat(cat["leader"]),
        reached_goal=unflat(cat["reached_goal"]), prober_lost=unflat(cat["prober_lost"]),
        hidden=unflat(cat["hidden"]), actions=unflat(cat["actions"]), v_max=v_max, episode=episodes,
        num_agents=int(env_params.num_agents),
        dt=float(env_params.dt), action_repeat=int(action_repeat), hide_step=int(hide_step), trajectory=traj,
        observed=unflat(cat["observed"]),
    )


def trajectory_of(policy: Policy, policy_params, env_params: EnvParams, v_max: float, episode: int, key, *,
                  num_steps: int | None = None, action_repeat: int = 1, hide_step: int = -1,
                  hide_followers: int = 0, batch_size: int = 64) -> dict:
    """Replay one episode (same key, so the same episode) and return its trajectory, trimmed to its length.

    Returns positions (S, L, N, 2), headings (S, L, N), prober (S, L, 2), goal (S, 2), leader (S,),
    hidden (S, N), length (S,) with L the longest seed's length. Reuses the compiled program of
    `evaluate_policy` at this batch size.
    """
    num_steps = int(env_params.max_steps if num_steps is None else num_steps)
    fn = compiled_rollout(policy, num_steps, int(action_repeat), int(hide_followers), True, False)
    keys = episode_keys(key, np.full(batch_size, episode))
    out = jax.device_get(fn(policy_params, env_params, jnp.full((batch_size,), v_max, jnp.float32), keys,
                            jnp.int32(hide_step)))
    length = np.asarray(out.length)[:, 0]
    top = int(length.max())
    traj = {k: np.asarray(v)[:, :top] if k != "goal" else np.asarray(v) for k, v in out.trajectory.items()}
    traj.update(leader=np.asarray(out.leader)[:, 0], hidden=np.asarray(out.hidden)[:, 0], length=length)
    return traj
