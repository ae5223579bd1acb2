"""The checks of a training config, all before any heavy import: a rejected `python -m isli.train` command fails
about as soon as Hydra has composed it, with nothing written.

Each check raises ValueError naming the bad value and what is allowed. This module imports only the schemas and
their validators (isli.config, isli.env.config, isli.models.config, the curriculum and the selection criteria),
never the network libraries, optax, orbax or the training loop.
"""
from __future__ import annotations

from isli.config import check_leader_head, validate_logger, validate_ppo
from isli.env.config import env_values
from isli.models.config import validate as validate_model
from isli.train.curriculum import validate_curriculum
from isli.train.select import validate_select_after


def validate_heldout(train) -> None:
    """One clear error for a bad probe setting (train.heldout_*)."""
    if train.heldout_every_updates < 0:
        raise ValueError(f"train.heldout_every_updates={train.heldout_every_updates!r} must be >= 0 (0: no probe)")
    if train.heldout_episodes < 1:
        raise ValueError(f"train.heldout_episodes={train.heldout_episodes!r} must be >= 1")
    if train.heldout_num_agents < 2:
        raise ValueError(f"train.heldout_num_agents={train.heldout_num_agents!r} must be >= 2 (a leader and a follower)")
    if not train.heldout_v_max > 0:
        raise ValueError(f"train.heldout_v_max={train.heldout_v_max!r} must be > 0 m/s")


def validate_run_config(cfg) -> None:
    """Every structural bound of a training config (typed), checked before any JAX program, run record or heavy
    import; ValueError naming the bad value and what is allowed."""
    for name, value in (("num_seeds", cfg.num_seeds), ("train.updates_per_chunk", cfg.train.updates_per_chunk),
                        ("train.checkpoint_every_chunks", cfg.train.checkpoint_every_chunks),
                        ("train.keep_checkpoints", cfg.train.keep_checkpoints)):
        if value < 1:
            raise ValueError(f"{name}={value!r} must be >= 1")
    saved_every = cfg.train.updates_per_chunk * cfg.train.checkpoint_every_chunks
    if cfg.train.keep_every_updates < 0 or cfg.train.keep_every_updates % saved_every:
        raise ValueError(f"train.keep_every_updates={cfg.train.keep_every_updates!r} must be 0 or a multiple of "
                         f"{saved_every} (train.updates_per_chunk x train.checkpoint_every_chunks: the updates "
                         "at which checkpoints are saved)")
    if not cfg.train.progress_every_s >= 0:
        raise ValueError(f"train.progress_every_s={cfg.train.progress_every_s!r} must be >= 0 (seconds between lines)")
    validate_heldout(cfg.train)
    validate_select_after(cfg.train, int(cfg.env.num_agents))
    validate_logger(cfg.logger)
    validate_ppo(cfg.ppo)
    _, model = validate_model(cfg.arch, cfg.model)
    check_leader_head(cfg.ppo, model)
    validate_curriculum(cfg.curriculum, str(cfg.env.leader_rule))
    env_values(cfg.env)
