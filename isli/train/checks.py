"""The checks of a training config, all before any heavy import: a rejected `python -m isli.train` command fails
about as soon as Hydra has composed it, with nothing written.

Each check raises ValueError naming the bad value and what is allowed, and sits beside what it checks: the root,
PPO, train-loop and logger schemas in isli.config, the env's in isli.env.config, the model's in isli.models.config,
the curriculum's and the selection criteria's in their modules. This module only composes them, so it imports
none of the network libraries, optax, orbax or the training loop.
"""
from __future__ import annotations

from dataclasses import dataclass

from isli.config import IsliConfig, check_leader_head, validate_logger, validate_ppo, validate_train_loop
from isli.env.config import env_values
from isli.models.config import validate as validate_model
from isli.train.curriculum import validate_curriculum
from isli.train.select import validate_select_after


def validate_run_config(cfg) -> None:
    """Every structural bound of a training config (typed), checked before any JAX program, run record or heavy
    import; ValueError naming the bad value and what is allowed."""
    if cfg.num_seeds < 1:
        raise ValueError(f"num_seeds={cfg.num_seeds!r} must be >= 1")
    validate_train_loop(cfg.train)
    validate_select_after(cfg.train, int(cfg.env.num_agents))
    validate_logger(cfg.logger)
    validate_ppo(cfg.ppo)
    _, model = validate_model(cfg.arch, cfg.model)
    check_leader_head(cfg.ppo, model)
    validate_curriculum(cfg.curriculum, str(cfg.env.leader_rule), float(cfg.env.v_max))
    env_values(cfg.env)


@dataclass(frozen=True)
class CheckedConfig:
    """A typed training config that validate_run_config has passed (built by `checked` only): run_training takes it
    as it is, so the command line, which checks before the training libraries load, checks each run once."""

    config: IsliConfig


def checked(cfg: IsliConfig) -> CheckedConfig:
    """The config, validated (ValueError naming the bad value and what is allowed)."""
    validate_run_config(cfg)
    return CheckedConfig(cfg)
