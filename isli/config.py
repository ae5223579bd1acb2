"""Typed Hydra configs: dataclass schemas registered in the ConfigStore, so a typo or a wrong type
fails at composition, before any JAX work. The YAML files under conf/ fill these in."""
from __future__ import annotations

import uuid
from pathlib import Path
from dataclasses import dataclass, field
from typing import Any, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

from isli.env.config import EnvConfig
from isli.models.config import ENCODER_NAMES, ArchConfig, ModelConfig

CONF_DIR = str(Path(__file__).resolve().parents[1] / "conf")  # the Hydra configs of every command

ARCH_CHOICES = ENCODER_NAMES  # the encoders of isli.models.encoders, by their one list


@dataclass
class PPOConfig:
    """PPO hyper-parameters (paper: policy.tex "Parameter grid-search"); comments live in conf/ppo/*.yaml."""

    lr: float = 3.0e-4
    anneal_lr: bool = True
    num_envs: int = 64
    num_steps: int = 128
    total_timesteps: int = 2_000_000
    update_epochs: int = 4
    num_minibatches: int = 4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_eps: float = 0.2
    clip_value: bool = True
    vf_coef: float = 0.5
    ent_coef: float = 0.01
    max_grad_norm: float = 10.0
    bootstrap_truncation: bool = True
    bootstrap_lost: bool = True
    leader_coef: float = 0.0  # beyond the paper: weight of the auxiliary leader-position loss (needs model.leader_head)
    imitation_coef: float = 0.0  # beyond the paper: weight of the cross-entropy to the station-keeping oracle's action
    reward_scale: float = 1.0  # beyond the paper: the learner's rewards are the env's times this (values in the same units)
    stagger_starts: bool = False  # beyond the paper: cut each env's first episode at a random step (envs out of phase)


@dataclass
class CurriculumConfig:
    """Training aids the evaluation never sees (isli.train.ppo.curriculum_params): start values of env fields
    that fade linearly into the trained env's values over the first fade_fraction of the updates.
    null: no aid for that field. Comments live in conf/curriculum/*.yaml."""

    fade_fraction: float = 0.5
    r_p: Optional[float] = None
    w_ld: Optional[float] = None
    prober_dist_min: Optional[float] = None
    prober_dist_max: Optional[float] = None


@dataclass
class TrainLoopConfig:
    """How the jitted training is cut into chunks for progress, logging and checkpoints."""

    updates_per_chunk: int = 10
    checkpoint_every_chunks: int = 1
    keep_checkpoints: int = 2
    progress_every_s: float = 30.0


@dataclass
class LoggerConfig:
    """Experiment tracking; local metric files are always written, wandb is optional."""

    name: str = "wandb"
    mode: str = "offline"
    project: str = "isli"
    entity: Optional[str] = None
    init_timeout_s: float = 30.0


@dataclass
class IsliConfig:
    """The root of `python -m isli.train`."""

    seed: int = 0
    num_seeds: int = 1
    sweep_name: Optional[str] = None
    preset_name: str = "cpu"
    output_root: str = "outputs"
    resume: bool = True
    progress: bool = True
    wait: bool = False
    env: EnvConfig = field(default_factory=EnvConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    arch: Optional[ArchConfig] = None
    train: TrainLoopConfig = field(default_factory=TrainLoopConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    # free-form notes an experiment file may attach (e.g. which paper figure it reproduces)
    notes: Optional[str] = None


def register_configs() -> None:
    """Register the schemas and the `${isli_uid:}` resolver; idempotent."""
    cs = ConfigStore.instance()
    cs.store(name="base_config", node=IsliConfig)
    cs.store(group="env", name="base_env", node=EnvConfig)
    cs.store(group="ppo", name="base_ppo", node=PPOConfig)
    cs.store(group="arch", name="base_arch", node=ArchConfig)
    cs.store(group="logger", name="base_logger", node=LoggerConfig)
    cs.store(group="curriculum", name="base_curriculum", node=CurriculumConfig)
    if not OmegaConf.has_resolver("isli_uid"):
        # a random suffix makes Hydra's per-launch folder unique even for launches in the same second
        OmegaConf.register_new_resolver("isli_uid", lambda: uuid.uuid4().hex[:6], use_cache=True)


def to_container(cfg: Any) -> dict:
    """A resolved plain-dict copy of a config (the `hydra` node dropped)."""
    container = OmegaConf.to_container(cfg, resolve=True) if OmegaConf.is_config(cfg) else dict(cfg)
    container.pop("hydra", None)
    return container


def typed(container: dict):
    """Re-apply the schema to a plain config dict (a run's config.yaml; the fresh-process path skips Hydra)."""
    return OmegaConf.merge(OmegaConf.structured(IsliConfig), container)
