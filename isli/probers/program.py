"""The compiled rollout program: B episodes of one prober at one static N in one jitted call, frozen once done.

The one rollout of the project: the evaluation drives it from the host (chunking, seeds, numpy:
isli.evaluate.rollout, whose docstring defines the axes and the rules), and the training's held-out probe and
checkpoint selection score its final counts (isli.train.heldout).
"""
from __future__ import annotations

import functools
import math
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from isli import env as isli_env
from isli.env.params import EnvParams
from isli.probers.policy import Policy


# ------------------------------------------------------------------------------------------- the program
class Batch(NamedTuple):
    """One compiled call's outputs; leading axes (S, B) (S = 1 for a scripted prober).

    counts (S, B, K, N) int32 cumulative interactions q; visible (S, B, K, N) bool; alive (S, B, K)
    bool: step k happened; returns (S, B); length (S, B) int32; leader (S, B) int32; reached_goal,
    prober_lost (S, B) bool; hidden (S, B, N) bool: the agents hidden from hide_step on; actions
    (S, B, K, 2) int32: the action applied at each sim step.
    trajectory: None or dict of batch element 0: positions (S, K, N, 2), headings (S, K, N),
    prober (S, K, 2), goal (S, 2). observed: None or (S, B, K, N, 2) observed (noisy) world positions.
    """

    counts: Any
    visible: Any
    alive: Any
    returns: Any
    length: Any
    leader: Any
    reached_goal: Any
    prober_lost: Any
    hidden: Any
    actions: Any
    trajectory: Any
    observed: Any


def episode_streams(key):
    """An episode's four independent key streams: (reset, hide, env steps, policy).

    Sim step t uses fold_in(env, t) for step_env; policy step j uses fold_in(policy, j).
    """
    k = jax.random.split(key, 4)
    return k[0], k[1], k[2], k[3]


def one_stream(key):
    """The episode key itself for all four streams: reset(key), step t's env and policy keys fold_in(key, t).
    The held-out probe's episodes since it was added, kept so that a resumed run's probe curve goes on
    scoring the same episodes (a learned prober draws nothing from its key when greedy)."""
    return key, key, key, key


KEY_STREAMS = {"independent": episode_streams, "one": one_stream}


def _tree_where(cond, a, b):
    """Per env: cond (B,) picks a's leaves over b's."""
    def pick(x, y):
        c = cond.reshape(cond.shape + (1,) * (x.ndim - cond.ndim))
        return jnp.where(c, x, y)
    return jax.tree_util.tree_map(pick, a, b)


def _hide_followers(key, leader, n: int, count: int):
    """(N,) bool: `count` agents drawn uniformly among the followers (never the leader)."""
    score = jax.random.uniform(key, (n,))
    score = jnp.where(jnp.arange(n) == leader, jnp.inf, score)
    rank = jnp.argsort(jnp.argsort(score))
    return rank < count


def _episode_envs(policy: Policy, env_params: EnvParams, v_max, k_reset, k_hide, hide_followers: int, hide_step):
    """Per-episode env params (speed; a ghost's r_p = 0; the followers it hides), first obs and state, and the
    hidden-agent masks (B, N)."""
    b, n = v_max.shape[0], env_params.num_agents

    def with_speed(v):
        p = env_params.replace(v_max=v)
        return p.replace(r_p=jnp.zeros_like(p.r_p)) if policy.ghost else p

    params_b = jax.vmap(with_speed)(v_max)
    obs, state = jax.vmap(isli_env.reset)(k_reset, params_b)
    if hide_followers > 0:
        masks = jax.vmap(lambda k, lead: _hide_followers(k, lead, n, hide_followers))(k_hide, state.leader)
        params_b = params_b.replace(hide_mask=masks, hide_step=jnp.full((b,), hide_step, jnp.int32))
    elif env_params.hide_mask is not None:
        masks = jnp.broadcast_to(env_params.hide_mask.astype(bool), (b, n))
    else:
        masks = jnp.zeros((b, n), bool)
    return params_b, obs, state, masks


def _sim_step(params_b, k_env, record_traj: bool, record_observed: bool, carry, t):
    """One sim step of every episode; a finished episode's state is frozen and it counts as not alive."""
    state, obs, done, ret, length, action = carry
    step_keys = jax.vmap(jax.random.fold_in, in_axes=(0, None))(k_env, t)
    obs_n, state_n, reward, done_n, info = jax.vmap(isli_env.step_env)(step_keys, state, action, params_b)
    alive = ~done
    state = _tree_where(done, state, state_n)
    obs = _tree_where(done, obs, obs_n)
    ret = ret + jnp.where(alive, reward, 0.0)
    length = length + alive.astype(jnp.int32)
    lost = info["prober_lost"] & alive
    goal = info["reached_goal"] & alive
    done = done | done_n
    rec = {"counts": state.q, "visible": obs.node_mask[:, :-1], "alive": alive, "goal": goal, "lost": lost,
           "actions": action}
    if record_traj:
        rec["traj"] = (state.p[0], state.theta[0], state.p_p[0])
    if record_observed:
        rec["observed"] = state.p_obs
    return (state, obs, done, ret, length, action), rec


def _policy_step(policy: Policy, policy_params, k_pol, action_repeat: int, sim_step, carry, j):
    """One policy step: act on the latest observation, then hold the action for `action_repeat` sim steps."""
    state, obs, done, ret, length, pcarry, first = carry
    k_act = jax.vmap(jax.random.fold_in, in_axes=(0, None))(k_pol, j)
    pcarry, action = policy.act(policy_params, pcarry, obs, first, k_act, state.leader)
    ts = j * action_repeat + jnp.arange(action_repeat)
    (state, obs, done, ret, length, _), rec = jax.lax.scan(sim_step, (state, obs, done, ret, length, action), ts)
    return (state, obs, done, ret, length, pcarry, jnp.zeros_like(first)), rec


def _rollout_one(policy: Policy, num_steps: int, action_repeat: int, hide_followers: int, record_traj: bool,
                 record_observed: bool, streams: str, policy_params, env_params: EnvParams, v_max, keys, hide_step):
    """One seed's rollout of B episodes; see `Batch` (without the leading S axis)."""
    b = v_max.shape[0]
    k_reset, k_hide, k_env, k_pol = jax.vmap(KEY_STREAMS[streams])(keys)
    params_b, obs, state, hidden = _episode_envs(policy, env_params, v_max, k_reset, k_hide, hide_followers, hide_step)
    sim_step = functools.partial(_sim_step, params_b, k_env, record_traj, record_observed)
    init = (state, obs, jnp.zeros((b,), bool), jnp.zeros((b,), jnp.float32), jnp.zeros((b,), jnp.int32),
            policy.init_carry(b, env_params.num_agents), jnp.ones((b,), bool))
    final, rec = jax.lax.scan(functools.partial(_policy_step, policy, policy_params, k_pol, action_repeat, sim_step),
                              init, jnp.arange(math.ceil(num_steps / action_repeat)))
    # rec leaves: (P, action_repeat, ...) -> (K, ...)
    rec = jax.tree_util.tree_map(lambda x: x.reshape((-1,) + x.shape[2:])[:num_steps], rec)
    state, _, _, ret, length, _, _ = final
    swap = lambda x: jnp.swapaxes(x, 0, 1)  # noqa: E731  (K, B, ...) -> (B, K, ...)
    traj = None
    if record_traj:
        pos, head, prober = rec["traj"]
        traj = {"positions": pos, "headings": head, "prober": prober, "goal": state.goal[0]}
    return Batch(counts=swap(rec["counts"]), visible=swap(rec["visible"]), alive=swap(rec["alive"]), returns=ret,
                 length=length, leader=state.leader, reached_goal=rec["goal"].any(axis=0),
                 prober_lost=rec["lost"].any(axis=0), hidden=hidden, actions=swap(rec["actions"]), trajectory=traj,
                 observed=swap(rec["observed"]) if record_observed else None)


@functools.lru_cache(maxsize=64)
def compiled_rollout(policy: Policy, num_steps: int, action_repeat: int = 1, hide_followers: int = 0,
                     record_traj: bool = False, record_observed: bool = False, streams: str = "independent"):
    """The jitted rollout `f(policy_params, env_params, v_max (B,), keys (B,), hide_step) -> Batch`.

    Vmapped over the leading seed axis of policy_params when the policy is learned (a scripted
    prober gets a dummy axis of 1). `streams` names how an episode's key splits (KEY_STREAMS). Cached: the
    same arguments reuse the compiled program.
    """
    if streams not in KEY_STREAMS:
        raise ValueError(f"unknown key streams {streams!r}; allowed: {', '.join(KEY_STREAMS)}")
    if num_steps < 1:
        raise ValueError(f"num_steps must be >= 1, got {num_steps}")
    if action_repeat < 1:
        raise ValueError(f"action_repeat must be >= 1, got {action_repeat}")
    one = functools.partial(_rollout_one, policy, num_steps, action_repeat, hide_followers, record_traj,
                            record_observed, streams)
    if policy.seeded:
        f = jax.vmap(one, in_axes=(0, None, None, None, None))
    else:
        def f(policy_params, env_params, v_max, keys, hide_step):
            out = one(policy_params, env_params, v_max, keys, hide_step)
            return jax.tree_util.tree_map(lambda x: x[None], out)
    return jax.jit(f)
