"""The frozen pieces of a PPO run: its config checked, the network, the optimiser, the env params and
the curriculum (Setup), and the types the update carries (Transition, RunnerState).

Shapes: T = ppo.num_steps (rollout length = S5 training sequence), B = ppo.num_envs.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import flax.linen as nn
import jax
import jax.numpy as jnp
import optax
from flax.training.train_state import TrainState

from isli import env as isli_env
from isli.config import PPOConfig, check_leader_head, validate_ppo
from isli.env.types import Graph
from isli.models import make_actor_critic
from isli.train.curriculum import validate_curriculum

# per-step quantities averaged over the episodes that end inside an update
EPISODE_METRICS = ("episode_return", "episode_length", "leader_share", "argmax_correct")
STEP_METRICS = ("r_mli", "r_ld", "r_as")
LOSS_METRICS = ("loss_total", "loss_actor", "loss_value", "entropy", "approx_kl", "clip_frac", "loss_leader",
                "loss_imitation")


class Transition(NamedTuple):
    """One rollout step of all B envs."""

    obs: Graph  # leaves (B, ...)
    reset: jnp.ndarray  # (B,) obs is the first of an episode: the S5 state is zeroed before it
    action: jnp.ndarray  # (B, 2) int32
    log_prob: jnp.ndarray  # (B,)
    value: jnp.ndarray  # (B,)
    reward: jnp.ndarray  # (B,) with gamma * V(final obs) added where the episode was truncated
    done: jnp.ndarray  # (B,) terminated | truncated
    info: dict  # (B,) episode and reward-term metrics
    leader_offset: jnp.ndarray  # (B, 2) m, the true leader relative to the prober in its frame at `obs` (aux label)
    teacher_action: jnp.ndarray  # (B, 2) int32, the action of ppo.imitation_teacher at `obs` (imitation label)


class RunnerState(NamedTuple):
    """Everything the training loop carries; a checkpoint is exactly this."""

    train_state: TrainState
    env_state: Any  # isli.env.EnvState with leaves (B, ...)
    obs: Graph
    reset: jnp.ndarray  # (B,)
    carry: Any  # S5 state before `obs`
    key: jnp.ndarray
    update: jnp.ndarray  # () int32: updates done so far


@dataclass(frozen=True)
class Setup:
    """The frozen pieces every PPO function takes first (bound with functools.partial)."""

    ppo: PPOConfig
    net: nn.Module
    env_params: Any
    tx: optax.GradientTransformation
    num_updates: int
    curriculum: Any = None  # isli.config.CurriculumConfig or None: training aids that fade into env_params

    @property
    def minibatch_envs(self) -> int:
        return self.ppo.num_envs // self.ppo.num_minibatches


def make_setup(cfg) -> Setup:
    """Build the frozen setup from a composed config, validating the PPO sizes."""
    ppo = cfg.ppo if isinstance(cfg.ppo, PPOConfig) else PPOConfig(**dict(cfg.ppo))
    validate_ppo(ppo)
    steps_per_update = ppo.num_envs * ppo.num_steps
    num_updates = max(1, ppo.total_timesteps // steps_per_update)
    grad_steps = num_updates * ppo.update_epochs * ppo.num_minibatches
    lr = optax.linear_schedule(ppo.lr, 0.0, grad_steps) if ppo.anneal_lr else ppo.lr
    tx = optax.chain(optax.clip_by_global_norm(ppo.max_grad_norm), optax.adam(lr, eps=1e-5))
    net = make_actor_critic(cfg.arch, cfg.model)
    check_leader_head(ppo, net)
    curriculum = cfg.get("curriculum") if hasattr(cfg, "get") else getattr(cfg, "curriculum", None)
    curriculum = validate_curriculum(curriculum)
    return Setup(ppo=ppo, net=net, env_params=isli_env.make_params(cfg.env), tx=tx, num_updates=num_updates,
                 curriculum=curriculum)


def seed_keys(seed: int, num_seeds: int):
    """One PRNG key per seed, reproducible from the base seed."""
    base = jax.random.PRNGKey(seed)
    return jax.vmap(lambda s: jax.random.fold_in(base, s))(jnp.arange(num_seeds))
