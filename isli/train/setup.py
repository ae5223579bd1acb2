"""The frozen pieces of a PPO run: its config checked, the network, the optimiser, the env params and
the curriculum (Setup), and the types the update carries (Transition, RunnerState).

The numbers that set no shape and no code path (TRACED_PPO, the env params' leaves, the number of updates)
enter the compiled programs as arguments, not as constants (`traced_values`, `with_traced`): one program then
serves every learning rate, discount, speed or run length of the same shapes, and a run whose shapes were
compiled before, in this process or in the persistent cache, compiles nothing. The per-env speeds of a speed mixture
(curriculum.v_max_mix) are the one exception: constants of the program, which a run compiles once.

Shapes: T = ppo.num_steps (rollout length = S5 training sequence), B = ppo.num_envs.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import dataclasses

import flax.linen as nn
import jax
import jax.numpy as jnp
import optax
from flax.training.train_state import TrainState

from isli import env as isli_env
from isli.config import IsliConfig, PPOConfig, check_leader_head, driven_envs, validate_ppo
from isli.env.types import Graph
from isli.models import make_actor_critic
from isli.train.curriculum import speed_mixture, validate_curriculum

# per-step quantities averaged over the episodes that end inside an update
EPISODE_METRICS = ("episode_return", "episode_length", "leader_share", "argmax_correct")
STEP_METRICS = ("r_mli", "r_ld", "r_as")
# PPO numbers that are arguments of the compiled update; the others set shapes or code paths (leader_coef and
# imitation_coef switch a loss term on at > 0) and are compiled in
TRACED_PPO = ("lr", "gamma", "gae_lambda", "clip_eps", "vf_coef", "ent_coef", "max_grad_norm", "reward_scale")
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
    driven: jnp.ndarray  # (B,) bool, the teacher acted (ppo.teacher_drive): off-policy for the PPO losses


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
    tx: optax.GradientTransformation  # the optimiser with this config's numbers (isli.train.setup.optimiser)
    num_updates: int
    curriculum: Any = None  # isli.config.CurriculumConfig or None: training aids that fade into env_params
    speeds: Any = None  # (B,) v_max of each training env (curriculum.v_max_mix), or None: env_params.v_max in all

    @property
    def minibatch_envs(self) -> int:
        return self.ppo.num_envs // self.ppo.num_minibatches

    @property
    def driven_envs(self) -> int:
        """Envs 0..driven_envs-1 are driven by the imitation teacher (ppo.teacher_drive); 0 for the paper's PPO."""
        return driven_envs(self.ppo)

    def driven_mask(self):
        """(B,) bool: the envs the imitation teacher drives."""
        return jnp.arange(self.ppo.num_envs) < self.driven_envs


def make_setup(cfg: IsliConfig) -> Setup:
    """Build the frozen setup from the typed config (isli.config.typed), validating the PPO sizes."""
    if not isinstance(cfg, IsliConfig):
        raise TypeError(f"make_setup takes the typed config (isli.config.typed(container)), not {type(cfg).__name__}")
    ppo = cfg.ppo
    validate_ppo(ppo)
    steps_per_update = ppo.num_envs * ppo.num_steps
    num_updates = max(1, ppo.total_timesteps // steps_per_update)
    tx = optimiser(ppo, num_updates)
    net = make_actor_critic(cfg.arch, cfg.model)
    check_leader_head(ppo, net)
    curriculum = validate_curriculum(cfg.curriculum, str(cfg.env.leader_rule), float(cfg.env.v_max))
    return Setup(ppo=ppo, net=net, env_params=isli_env.make_params(cfg.env), tx=tx, num_updates=num_updates,
                 curriculum=curriculum, speeds=speed_mixture(cfg.curriculum, ppo.num_envs))


def optimiser(ppo: PPOConfig, num_updates) -> optax.GradientTransformation:
    """Global-norm clip, then Adam at ppo.lr decayed linearly to 0 over all gradient steps (ppo.anneal_lr).

    lr, max_grad_norm and num_updates may be traced: the state's structure depends on anneal_lr alone."""
    grad_steps = num_updates * ppo.update_epochs * ppo.num_minibatches

    def linear_decay(count):  # optax.linear_schedule(lr, 0, grad_steps), with grad_steps allowed to be traced
        return ppo.lr * (1 - jnp.clip(count, 0, grad_steps) / grad_steps)

    lr = linear_decay if ppo.anneal_lr else ppo.lr
    return optax.chain(optax.clip_by_global_norm(ppo.max_grad_norm), optax.adam(lr, eps=1e-5))


def traced_values(setup: Setup) -> dict:
    """The setup's numbers that the compiled programs take as arguments (see the module docstring)."""
    return {"ppo": {name: jnp.float32(getattr(setup.ppo, name)) for name in TRACED_PPO},
            "env_params": setup.env_params, "num_updates": jnp.int32(setup.num_updates)}


def with_traced(setup: Setup, values: dict) -> Setup:
    """The setup with `traced_values` put back (as tracers inside a jitted function); its tx stays the
    concrete optimiser, which only gives TrainState.create the optimiser state's structure."""
    ppo = dataclasses.replace(setup.ppo, **values["ppo"])
    return dataclasses.replace(setup, ppo=ppo, env_params=values["env_params"], num_updates=values["num_updates"])


def seed_keys(seed: int, num_seeds: int):
    """One PRNG key per seed, reproducible from the base seed."""
    base = jax.random.PRNGKey(seed)
    return jax.vmap(lambda s: jax.random.fold_in(base, s))(jnp.arange(num_seeds))
