"""PPO for the recurrent S5 prober, in the PureJaxRL style: the rollout, GAE, epochs, minibatches and
the loss are named functions that read top to bottom, and one update is a pure function of the
runner state, so `jax.vmap` over seeds trains several independent probers in one compiled program.

Shapes: T = ppo.num_steps (rollout length = S5 training sequence), B = ppo.num_envs.
"""
from __future__ import annotations

import functools
from functools import partial
from typing import Callable

import jax
import jax.numpy as jnp
import optax
from flax.training.train_state import TrainState

from isli import env as isli_env
from isli.train.curriculum import aided_fields, curriculum_params, env_batch, imitation_weight
from isli.train.policy import entropy_of, log_prob_of, policy_step, value_of
from isli.train.privileged import leader_loss, leader_offset, teacher_action
from isli.train.setup import (EPISODE_METRICS, LOSS_METRICS, STEP_METRICS, RunnerState, Setup, Transition, make_setup,
                               optimiser, traced_values, with_traced)

# ----------------------------------------------------------------------------- rollout


def bootstrap_mask(setup: Setup, info):
    """Where an ended episode is bootstrapped with V(final obs) instead of 0, or None for nowhere.

    Truncation at the time limit is not a real end. Neither, for the learner, is the prober getting
    lost: every step's reward is a penalty until it reaches the leader, so with a zero value after
    termination the cheapest policy is to leave the swarm at once (measured: episodes got shorter
    and returns "better" while the prober learned to stray). The env still ends the episode there.
    """
    masks = []
    if setup.ppo.bootstrap_truncation:
        masks.append(info["truncated"])
    if setup.ppo.bootstrap_lost:
        masks.append(info["prober_lost"])
    if not masks:
        return None
    return functools.reduce(jnp.logical_or, masks)


def env_step(setup: Setup, env_params, runner: RunnerState, _):
    """Act in all B envs once (in env_params, the curriculum's env of this update) and record the transition."""
    key, k_act, k_env = jax.random.split(runner.key, 3)
    params = runner.train_state.params
    carry, action, log_prob, value = policy_step(setup, params, runner.carry, runner.obs, runner.reset, k_act)
    offset = jax.vmap(leader_offset)(runner.env_state)
    teacher = jax.vmap(partial(teacher_action, env_params, setup.ppo.imitation_teacher))(offset, runner.obs)
    driven = setup.driven_mask()
    if setup.driven_envs:  # the teacher acts there (ppo.teacher_drive); the policy's log-prob is kept, unused
        action = jnp.where(driven[:, None], teacher, action)
    env_keys = jax.random.split(k_env, setup.ppo.num_envs)
    params_b, axis = env_batch(env_params, setup.speeds)
    step = jax.vmap(isli_env.step, in_axes=(0, 0, 0, axis))
    obs, env_state, reward, done, info = step(env_keys, runner.env_state, action, params_b)
    reward = reward * setup.ppo.reward_scale  # the learner's units; logged returns stay the env's
    cut = bootstrap_mask(setup, info)
    if cut is not None:
        # the episode was cut, not finished: credit the value of the state it was cut in
        v_final = value_of(setup, params, carry, info["final_obs"], jnp.zeros_like(done))
        reward = reward + setup.ppo.gamma * jnp.where(cut, v_final, 0.0)
    logged = {name: info[name] for name in EPISODE_METRICS + STEP_METRICS}
    transition = Transition(runner.obs, runner.reset, action, log_prob, value, reward, done, logged, offset, teacher,
                            driven)
    runner = runner._replace(env_state=env_state, obs=obs, reset=done, carry=carry, key=key)
    return runner, transition


def compute_gae(setup: Setup, traj: Transition, last_value):
    """Generalized advantage estimates and value targets, (T, B) each, by a reverse scan."""
    gamma, lam = setup.ppo.gamma, setup.ppo.gae_lambda

    def backward(carry, t):
        gae, next_value = carry
        not_done = 1.0 - t.done.astype(jnp.float32)
        delta = t.reward + gamma * next_value * not_done - t.value
        gae = delta + gamma * lam * not_done * gae
        return (gae, t.value), gae

    _, advantages = jax.lax.scan(
        backward, (jnp.zeros_like(last_value), last_value), traj, reverse=True, unroll=8
    )
    return advantages, advantages + traj.value


# ----------------------------------------------------------------------------- update


def own_mean(setup: Setup, batch: Transition) -> Callable:
    """The mean over the policy's own steps of a (T, B) batch: the envs the teacher drives (ppo.teacher_drive) are
    off-policy, so the PPO losses leave them out. jnp.mean itself when no env is driven."""
    if not setup.driven_envs:
        return jnp.mean
    own = (~batch.driven).astype(jnp.float32)
    count = jnp.maximum(own.sum(), 1.0)  # a minibatch of driven envs alone gives no PPO loss
    return lambda x: (x * own).sum() / count


def ppo_loss(setup: Setup, params, init_carry, batch: Transition, advantages, targets, imitation=None):
    """Clipped surrogate + (clipped) value loss - entropy bonus (+ the auxiliary leader and imitation losses, the
    latter weighted by `imitation`: this update's weight, isli.train.curriculum.imitation_weight; None: the
    constant ppo.imitation_coef), re-running whole sequences."""
    if setup.ppo.leader_coef > 0:
        (_, (logits, value)), sown = setup.net.apply(params, init_carry, batch.obs, batch.reset,
                                                     mutable=["intermediates"])
        loss_leader = leader_loss(sown["intermediates"]["leader_guess"][0], batch.leader_offset)
    else:
        _, (logits, value) = setup.net.apply(params, init_carry, batch.obs, batch.reset)
        loss_leader = jnp.zeros(())
    mean = own_mean(setup, batch)
    log_prob = log_prob_of(logits, batch.action)
    ratio = jnp.exp(log_prob - batch.log_prob)
    if setup.driven_envs:
        centred = advantages - mean(advantages)
        adv = centred / (jnp.sqrt(mean(jnp.square(centred))) + 1e-8)
    else:
        adv = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
    eps = setup.ppo.clip_eps
    loss_actor = -mean(jnp.minimum(ratio * adv, jnp.clip(ratio, 1 - eps, 1 + eps) * adv))
    value_err = jnp.square(value - targets)
    if setup.ppo.clip_value:
        clipped = batch.value + jnp.clip(value - batch.value, -eps, eps)
        value_err = jnp.maximum(value_err, jnp.square(clipped - targets))
    loss_value = 0.5 * mean(value_err)
    entropy = mean(entropy_of(logits))
    total = loss_actor + setup.ppo.vf_coef * loss_value - setup.ppo.ent_coef * entropy
    total = total + setup.ppo.leader_coef * loss_leader
    loss_imitation = jnp.zeros(())
    if setup.ppo.imitation_coef > 0:  # nats per step, two action axes; skipped (0) for the paper's PPO
        loss_imitation = -log_prob_of(logits, batch.teacher_action).mean()
        total = total + (setup.ppo.imitation_coef if imitation is None else imitation) * loss_imitation
    stats = {
        "loss_total": total,
        "loss_actor": loss_actor,
        "loss_value": loss_value,
        "entropy": entropy,
        "approx_kl": mean((ratio - 1) - jnp.log(ratio)),
        "clip_frac": mean(jnp.abs(ratio - 1) > eps),
        "loss_leader": loss_leader,
        "loss_imitation": loss_imitation,
    }
    return total, stats


def update_minibatch(setup: Setup, train_state: TrainState, minibatch, imitation=None):
    """One gradient step on a minibatch of whole sequences (TrainState.apply_gradients, with the optimiser of
    the setup's traced numbers rather than the one the state was created with)."""
    init_carry, batch, advantages, targets = minibatch
    grads, stats = jax.grad(partial(ppo_loss, setup, imitation=imitation), has_aux=True)(
        train_state.params, init_carry, batch, advantages, targets
    )
    updates, opt_state = optimiser(setup.ppo, setup.num_updates).update(grads, train_state.opt_state, train_state.params)
    params = optax.apply_updates(train_state.params, updates)
    return train_state.replace(step=train_state.step + 1, params=params, opt_state=opt_state), stats


def update_epoch(setup: Setup, state, _, imitation=None):
    """Shuffle the envs, split them into minibatches (sequences stay whole), and step on each."""
    train_state, init_carry, traj, advantages, targets, key = state
    key, k_perm = jax.random.split(key)
    perm = jax.random.permutation(k_perm, setup.ppo.num_envs)
    groups = perm.reshape(setup.ppo.num_minibatches, setup.minibatch_envs)

    def take(group):
        pick_env = lambda x: jnp.take(x, group, axis=1)  # time-major (T, B, ...)
        carry = jax.tree_util.tree_map(lambda x: jnp.take(x, group, axis=0), init_carry)
        return carry, jax.tree_util.tree_map(pick_env, traj), pick_env(advantages), pick_env(targets)

    minibatches = jax.vmap(take)(groups)
    train_state, stats = jax.lax.scan(partial(update_minibatch, setup, imitation=imitation), train_state, minibatches)
    return (train_state, init_carry, traj, advantages, targets, key), stats


def update_step(setup: Setup, runner: RunnerState, _):
    """Collect T steps in B envs, compute GAE, run the PPO epochs; returns this update's metrics."""
    init_carry = runner.carry
    env_params = curriculum_params(setup.curriculum, setup.env_params, runner.update, setup.num_updates)
    runner, traj = jax.lax.scan(partial(env_step, setup, env_params), runner, None, setup.ppo.num_steps)
    advantages, targets = compute_gae(
        setup, traj, value_of(setup, runner.train_state.params, runner.carry, runner.obs, runner.reset)
    )
    key, k_epochs = jax.random.split(runner.key)
    state = (runner.train_state, init_carry, traj, advantages, targets, k_epochs)
    imitation = imitation_weight(setup.ppo, runner.update, setup.num_updates)
    state, stats = jax.lax.scan(partial(update_epoch, setup, imitation=imitation), state, None, setup.ppo.update_epochs)
    runner = runner._replace(train_state=state[0], key=key, update=runner.update + 1)
    metrics = update_metrics(setup, traj, stats)
    metrics["curriculum_r_p"], metrics["curriculum_w_ld"] = env_params.r_p, env_params.w_ld
    if "boid_arrive_share" in aided_fields(setup.curriculum):  # logged only where it is an aid: the pins keep keys
        metrics["curriculum_boid_arrive_share"] = env_params.boid_arrive_share
    if setup.ppo.imitation_fade is not None:
        metrics["imitation_weight"] = imitation
    return runner, metrics


def update_metrics(setup: Setup, traj: Transition, stats) -> dict:
    """Per-update scalars of the policy's own envs (not the teacher's, ppo.teacher_drive): episode metrics over the
    episodes that ended, step means, loss means."""
    done = traj.done.astype(jnp.float32)
    if setup.driven_envs:
        done = done * ~traj.driven
    ended = done.sum()
    out = {"episodes_done": ended}
    for name in EPISODE_METRICS:
        # NaN marks "no episode ended in this update"; the figures drop such rows, training never reads them
        out[name] = jnp.where(ended > 0, (traj.info[name] * done).sum() / jnp.maximum(ended, 1.0), jnp.nan)
    mean = own_mean(setup, traj)
    for name in STEP_METRICS:
        out[name] = mean(traj.info[name])
    out["reward"] = mean(traj.reward)
    for name in LOSS_METRICS:
        out[name] = stats[name].mean()
    return out


# ----------------------------------------------------------------------------- the train function


def staggered_steps(key, num_envs: int, max_steps: int):
    """Step counters (num_envs,) int32, uniform in [0, max_steps): each env's first episode is truncated at a
    random point, so that the envs reset out of phase. Without it all envs start and (mostly) end together and
    every update sees one phase of the episode (beyond the paper; ppo.stagger_starts)."""
    return jax.random.randint(key, (num_envs,), 0, max_steps, dtype=jnp.int32)


def init_runner(setup: Setup, key) -> RunnerState:
    """Fresh envs, network parameters and optimizer state for one seed."""
    key, k_net, k_env = jax.random.split(key, 3)
    params_b, axis = env_batch(setup.env_params, setup.speeds)
    reset = jax.vmap(isli_env.reset, in_axes=(0, axis))
    obs, env_state = reset(jax.random.split(k_env, setup.ppo.num_envs), params_b)
    if setup.ppo.stagger_starts:
        key, k_start = jax.random.split(key)
        env_state = env_state.replace(k=staggered_steps(k_start, setup.ppo.num_envs, setup.env_params.max_steps))
    carry = setup.net.initialize_carry(setup.ppo.num_envs)
    seq = jax.tree_util.tree_map(lambda x: x[None], obs)
    starts = jnp.ones((1, setup.ppo.num_envs), dtype=bool)
    params = setup.net.init(k_net, carry, seq, starts)
    # a strong int32 step, as a restored checkpoint's is: with create's weak-typed 0 a resumed run was a new program
    train_state = TrainState.create(apply_fn=setup.net.apply, params=params, tx=setup.tx).replace(
        step=jnp.zeros((), jnp.int32))
    return RunnerState(train_state, env_state, obs, starts[0], carry, key, jnp.zeros((), jnp.int32))


def train_chunk(setup: Setup, runner: RunnerState, num_updates, capacity: int):
    """`num_updates` PPO updates (traced, 1..capacity) as one loop. Metrics have a leading (capacity,) axis whose
    first num_updates rows are this chunk's: the trip count is an argument, so one compiled program serves every
    chunk length (a run's short last chunk, a resume), with the same numbers as a scan of that length."""
    rows = jax.eval_shape(partial(update_step, setup), runner, None)[1]
    buffers = jax.tree_util.tree_map(lambda row: jnp.zeros((capacity, *row.shape), row.dtype), rows)

    def one_update(i, carry):
        runner, buffers = carry
        runner, metrics = update_step(setup, runner, None)
        return runner, jax.tree_util.tree_map(lambda buffer, value: buffer.at[i].set(value), buffers, metrics)

    return jax.lax.fori_loop(0, num_updates, one_update, (runner, buffers))


def make_train(cfg) -> tuple[Setup, Callable, Callable]:
    """Return (setup, init(keys), chunk(runners, n)), vmapped over a leading seed axis; metrics (seeds, n, ...).

    One seed's training is `num_updates` calls of `update_step` from `init_runner(setup, key)`, a pure function:
    `jax.vmap` over keys gives independent seeds for free. The setup's traced numbers
    (isli.train.setup.traced_values) are arguments of both programs, so they compile once per shape, and the
    chunk's length is an argument too: `chunk` runs any n in pieces of at most train.updates_per_chunk through
    one compiled program.
    """
    setup = make_setup(cfg)
    values = traced_values(setup)
    capacity = int(cfg.train.updates_per_chunk)

    def init_one(values, key):
        return init_runner(with_traced(setup, values), key)

    def chunk_one(values, runner, num_updates):
        return train_chunk(with_traced(setup, values), runner, num_updates, capacity)

    init = jax.jit(jax.vmap(init_one, in_axes=(None, 0)))
    compiled_chunk = jax.jit(jax.vmap(chunk_one, in_axes=(None, 0, None)))

    def chunk(runners, num_updates: int):
        if num_updates < 1:
            raise ValueError(f"num_updates={num_updates!r} must be >= 1")
        pieces = []
        for start in range(0, num_updates, capacity):
            n = min(capacity, num_updates - start)
            runners, metrics = compiled_chunk(values, runners, jnp.int32(n))
            pieces.append(metrics if n == capacity else jax.tree_util.tree_map(lambda rows: rows[:, :n], metrics))
        if len(pieces) == 1:
            return runners, pieces[0]
        return runners, jax.tree_util.tree_map(lambda *rows: jnp.concatenate(rows, axis=1), *pieces)

    return setup, partial(init, values), chunk
