"""Typed Hydra configs: dataclass schemas registered in the ConfigStore, so a typo or a wrong type
fails at composition, before any JAX work. Each default and its reason lives here once; the YAML files
under conf/ state only what they change."""
from __future__ import annotations

import dataclasses
import math
import uuid
from dataclasses import dataclass, field
from typing import Any, List, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

from isli.env.config import EnvConfig
from isli.models.config import ENCODER_NAMES, ArchConfig, ModelConfig


ARCH_CHOICES = ENCODER_NAMES  # the encoders of isli.models.encoders, by their one list
TEACHER_NAMES = ("oracle_station", "oracle_intercept")  # the keys of isli.train.privileged.TEACHERS


@dataclass
class PPOConfig:
    """PPO hyper-parameters (paper: policy.tex "Parameter grid-search"); each default and its reason, once."""

    lr: float = 3.0e-4  # Adam step size (chosen: the PureJaxRL/CleanRL default for PPO)
    anneal_lr: bool = True  # linear decay of the learning rate to 0 over training
    num_envs: int = 64  # parallel envs per seed (presets override)
    num_steps: int = 128  # rollout length T per update = S5 training sequence length
    total_timesteps: int = 2_000_000  # env steps per seed (presets override)
    update_epochs: int = 4  # PPO epochs per update
    num_minibatches: int = 4  # minibatches per epoch, split over envs so that sequences stay whole
    gamma: float = 0.99  # discount
    gae_lambda: float = 0.95  # GAE lambda
    clip_eps: float = 0.2  # surrogate clip ratio (paper Table I: 0.2 or 0.3; 0.2 won)
    clip_value: bool = True  # clip the value loss like the surrogate
    vf_coef: float = 0.5  # value-loss weight
    ent_coef: float = 0.01  # entropy bonus (paper Table I: 0.01 or 0.02; 0.01 won)
    # global gradient-norm clip (chosen, measured: at PureJaxRL's 0.5 the critic's large gradients used up the clip and
    # the policy barely moved, approx KL ~1e-6 per update)
    max_grad_norm: float = 10.0
    bootstrap_truncation: bool = True  # at a time-limit truncation, bootstrap with V(final obs) instead of 0
    # chosen (beyond the paper): also bootstrap when the prober strays past term_dist; with a zero value there,
    # leaving the swarm at once is the cheapest policy
    bootstrap_lost: bool = True
    # beyond the paper: weight of the auxiliary loss that trains model.leader_head to guess the leader's offset (m^2);
    # privileged labels while training only; 0 = the paper's PPO
    leader_coef: float = 0.0
    # beyond the paper: weight of the cross-entropy between the policy and the action of the station-keeping oracle
    # (isli/probers/scripted.py) at every visited state, a privileged teacher while training only (the evaluated
    # prober acts on its observation); 0 = the paper's PPO
    imitation_coef: float = 0.0
    # the oracle the imitation loss imitates (isli.train.privileged.TEACHERS): station keeping holds 0.6 r_p from the
    # leader; interception also leads it on the flock's course, which the paper's leader law needs (isli/env/PARAMS.md, leader_rule)
    imitation_teacher: str = "oracle_station"
    # beyond the paper: imitation_coef fades linearly to 0 over this fraction of the updates, so that PPO alone
    # shapes the policy after it (measured at 0.6: with the weight at 0 the prober left the leader and the held-out
    # probe fell to chance; results/README.md); null = a constant weight
    imitation_fade: Optional[float] = None
    # beyond the paper: the share of the envs (the first round(share x num_envs)) in which imitation_teacher acts
    # instead of the policy, so that the leader head and the imitation loss see the contact states a learner rarely
    # reaches (bench/leader_head.py: the head that finds the leader from afar loses it in contact); their steps are
    # off-policy, so the PPO losses and the logged episode metrics read only the policy's own envs; 0 = none
    teacher_drive: float = 0.0
    # beyond the paper: PPO learns from the env's reward times this (the value in those units; logged returns stay the
    # env's). The value clip (clip_eps, in value units) and the gradient clip assume O(1) values; at N = 15 the
    # paper's reward gives value losses of 300-1200 (docs/configs.md, ppo.reward_scale)
    reward_scale: float = 1.0
    # beyond the paper: each env's first episode ends at a random step, so that the envs run out of phase; without it
    # every env resets at the same update and each batch holds one phase of the episode
    stagger_starts: bool = False


@dataclass
class CurriculumConfig:
    """Training aids the evaluation never sees (isli.train.curriculum): start values of env fields that fade linearly
    into the trained env's values over the first fade_fraction of the updates, and a speed mixture that does not."""

    fade_fraction: float = 0.5  # fraction of the updates over which aids fade (chosen: the second half is unaided)
    r_p: Optional[float] = None  # m, start value of r_p (null: no aid)
    w_ld: Optional[float] = None  # 1/m, start value of the LD penalty weight (null: no aid)
    prober_dist_min: Optional[float] = None  # m, start value of the prober's nearest spawn distance (null: no aid)
    prober_dist_max: Optional[float] = None  # m, start value of the prober's farthest spawn distance (null: no aid)
    # start value of env.boid_arrive_share, the chance that an episode's leader is a boid_arrive leader (null: no aid;
    # env.leader_rule paper only): the paper's leader leads from the front, and a prober rarely touches anyone
    boid_arrive_share: Optional[float] = None
    # [lo, hi] m/s holding env.v_max, not a fade: the agents' v_max of each training env, spread evenly over [lo, hi)
    # for the whole run (null: every env at env.v_max); isli.train.curriculum.speed_mixture
    v_max_mix: Optional[List[float]] = None


@dataclass
class TrainLoopConfig:
    """How the jitted training is cut into chunks for progress, logging and checkpoints."""

    updates_per_chunk: int = 10  # PPO updates per jitted chunk; progress, logging and checkpoints happen between chunks
    checkpoint_every_chunks: int = 1  # orbax checkpoint cadence, in chunks
    keep_checkpoints: int = 2  # checkpoints kept on disk
    # also keep every checkpoint whose update count is a multiple of this (0: none): the candidates of the
    # checkpoint selection (isli/train/select.py); a multiple of updates_per_chunk x checkpoint_every_chunks
    keep_every_updates: int = 0
    # criteria of isli.train.select run on the kept checkpoints once training completes (e.g. [midway]; empty:
    # none), each with select_episodes greedy episodes per checkpoint; `python -m isli.train.select` does the same later
    select_after: List[str] = field(default_factory=list)
    select_episodes: int = 200
    progress_every_s: float = 30.0  # without a terminal, one progress line per this many seconds (and one at the end)
    # the held-out identification probe (isli/train/heldout.py), logged in metrics.parquet; 0: off. Not part of a
    # run's identity (nothing it measures feeds back into training)
    heldout_every_updates: int = 0
    heldout_episodes: int = 200  # greedy episodes per probe (the time-to-skill issue: at least 200)
    heldout_num_agents: int = 19  # the paper's zero-shot test size
    heldout_v_max: float = 0.3  # m/s, the paper's test speed


@dataclass
class LoggerConfig:
    """Experiment tracking; local metric files are always written, wandb is optional (conf/logger/wandb.yaml is
    these defaults: offline, no account and no network needed; `wandb sync <run>/wandb/offline-run-*` uploads later)."""

    name: str = "wandb"  # LOGGER_NAMES: wandb | none (local files only)
    mode: str = "offline"  # LOGGER_MODES: offline | online | disabled
    project: str = "isli"  # wandb project
    entity: Optional[str] = None  # wandb entity (team); null = your default
    init_timeout_s: float = 30.0  # if wandb cannot start in this time, training goes on with local files and one warning


@dataclass
class IsliConfig:
    """The root of `python -m isli.train`."""

    seed: int = 0  # base PRNG seed; seed s of a run uses fold_in(PRNGKey(seed), s)
    num_seeds: int = 1  # independent probers trained side by side in ONE compiled program (vmap over seeds)
    sweep_name: Optional[str] = None  # set by sweeps/*.yaml; groups runs in the index and in wandb
    preset_name: str = "cpu"  # set by the preset file; recorded in every run record and figure
    recipe_name: str = "paper"  # set by conf/recipe/; not in the run id, since its values are in the config
    output_root: str = "outputs"  # where run records land (relative to the directory you launch from)
    resume: bool = True  # rerunning the same config resumes its run (identified by the config hash)
    progress: bool = True  # a live bar on a terminal; elsewhere a line every train.progress_every_s; false: silent
    wait: bool = False  # a run folder held by another process: false refuses (exit 4), true waits (--wait)
    env: EnvConfig = field(default_factory=EnvConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    model: ModelConfig = field(default_factory=ModelConfig)  # the prober's widths; every preset sets them
    arch: Optional[ArchConfig] = None
    train: TrainLoopConfig = field(default_factory=TrainLoopConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    # free-form notes an experiment file may attach (e.g. which paper figure it reproduces)
    notes: Optional[str] = None


LOGGER_NAMES = ("wandb", "none")
LOGGER_MODES = ("offline", "online", "disabled")


def validate_ppo(ppo: PPOConfig) -> None:
    """Clear errors for PPO settings that would fail deep inside JAX."""
    reals = ("lr", "gamma", "gae_lambda", "clip_eps", "max_grad_norm", "vf_coef", "ent_coef", "imitation_coef",
             "leader_coef")
    for name in reals:  # nan passes every comparison below, and inf trains to a NaN loss
        if not math.isfinite(getattr(ppo, name)):
            raise ValueError(f"ppo.{name}={getattr(ppo, name)!r} must be a finite number")
    positive = ("num_envs", "num_steps", "total_timesteps", "update_epochs", "num_minibatches", "lr")
    for name in positive:
        if getattr(ppo, name) <= 0:
            raise ValueError(f"ppo.{name}={getattr(ppo, name)!r} must be > 0")
    if ppo.num_envs % ppo.num_minibatches:
        raise ValueError(
            f"ppo.num_envs={ppo.num_envs} must be divisible by ppo.num_minibatches={ppo.num_minibatches} "
            "(minibatches split the envs so that sequences stay whole)"
        )
    for name in ("gamma", "gae_lambda"):
        if not 0.0 <= getattr(ppo, name) <= 1.0:
            raise ValueError(f"ppo.{name}={getattr(ppo, name)!r} must lie in [0, 1]")
    if ppo.clip_eps <= 0.0:
        raise ValueError(f"ppo.clip_eps={ppo.clip_eps!r} must be > 0")
    if ppo.max_grad_norm <= 0.0:
        raise ValueError(f"ppo.max_grad_norm={ppo.max_grad_norm!r} must be > 0 (the global-norm clip of the gradient)")
    for name in ("vf_coef", "ent_coef"):
        if getattr(ppo, name) < 0.0:
            raise ValueError(f"ppo.{name}={getattr(ppo, name)!r} must be >= 0")
    if ppo.imitation_coef < 0.0:
        raise ValueError(f"ppo.imitation_coef={ppo.imitation_coef!r} must be >= 0 (0: no imitation of the oracle)")
    if ppo.imitation_teacher not in TEACHER_NAMES:
        raise ValueError(f"ppo.imitation_teacher={ppo.imitation_teacher!r} is unknown; allowed: {', '.join(TEACHER_NAMES)}")
    if ppo.leader_coef < 0.0:
        raise ValueError(f"ppo.leader_coef={ppo.leader_coef!r} must be >= 0 (0: no auxiliary leader loss)")
    validate_teacher_drive(ppo)
    validate_imitation_fade(ppo)
    if not (math.isfinite(ppo.reward_scale) and ppo.reward_scale > 0.0):
        raise ValueError(f"ppo.reward_scale={ppo.reward_scale!r} must be a finite number > 0 (1: the env's reward)")


def validate_imitation_fade(ppo: PPOConfig) -> None:
    """ValueError for a ppo.imitation_fade outside (0, 1], or one with no imitation loss to fade."""
    fade = ppo.imitation_fade
    if fade is None:
        return
    if not (math.isfinite(fade) and 0.0 < fade <= 1.0):
        raise ValueError(f"ppo.imitation_fade={fade!r} must lie in (0, 1] (the share of the updates over which "
                         "imitation_coef fades to 0), or be null (a constant weight)")
    if ppo.imitation_coef == 0.0:
        raise ValueError(f"ppo.imitation_fade={fade!r} needs ppo.imitation_coef > 0: there is no imitation loss to fade")


def driven_envs(ppo: PPOConfig) -> int:
    """How many envs the imitation teacher drives (ppo.teacher_drive): the first round(share x num_envs)."""
    return int(round(ppo.teacher_drive * ppo.num_envs))


def validate_teacher_drive(ppo: PPOConfig) -> None:
    """ValueError for a ppo.teacher_drive that leaves no env to either side or trains nothing."""
    share = ppo.teacher_drive
    if not (math.isfinite(share) and 0.0 <= share < 1.0):
        raise ValueError(f"ppo.teacher_drive={share!r} must lie in [0, 1) (the share of the envs the teacher drives)")
    if share == 0.0:
        return
    if not 1 <= driven_envs(ppo) < ppo.num_envs:
        raise ValueError(f"ppo.teacher_drive={share!r} drives {driven_envs(ppo)} of ppo.num_envs={ppo.num_envs} "
                         "envs; allowed: a share that drives at least one env and leaves the policy at least one")
    if ppo.imitation_coef == 0.0 and ppo.leader_coef == 0.0:
        raise ValueError(f"ppo.teacher_drive={share!r} needs ppo.imitation_coef > 0 or ppo.leader_coef > 0: the "
                         "driven envs train only those losses")


def validate_train_loop(train: TrainLoopConfig) -> None:
    """ValueError naming a chunking, checkpoint, progress or held-out probe setting (train.*) that cannot run; the
    selection criteria are checked beside them (isli.train.select.validate_select_after), with the swarm size."""
    for name in ("updates_per_chunk", "checkpoint_every_chunks", "keep_checkpoints"):
        if getattr(train, name) < 1:
            raise ValueError(f"train.{name}={getattr(train, name)!r} must be >= 1")
    saved_every = train.updates_per_chunk * train.checkpoint_every_chunks
    if train.keep_every_updates < 0 or train.keep_every_updates % saved_every:
        raise ValueError(f"train.keep_every_updates={train.keep_every_updates!r} must be 0 or a multiple of "
                         f"{saved_every} (train.updates_per_chunk x train.checkpoint_every_chunks: the updates "
                         "at which checkpoints are saved)")
    if not train.progress_every_s >= 0:
        raise ValueError(f"train.progress_every_s={train.progress_every_s!r} must be >= 0 (seconds between lines)")
    if train.heldout_every_updates < 0:
        raise ValueError(f"train.heldout_every_updates={train.heldout_every_updates!r} must be >= 0 (0: no probe)")
    if train.heldout_episodes < 1:
        raise ValueError(f"train.heldout_episodes={train.heldout_episodes!r} must be >= 1")
    if train.heldout_num_agents < 2:
        raise ValueError(f"train.heldout_num_agents={train.heldout_num_agents!r} must be >= 2 (a leader and a follower)")
    if not train.heldout_v_max > 0:
        raise ValueError(f"train.heldout_v_max={train.heldout_v_max!r} must be > 0 m/s")


def check_leader_head(ppo, model) -> None:
    """ppo.leader_coef > 0 trains the leader head, so the model must have one (model: ModelConfig or the network)."""
    if ppo.leader_coef > 0 and not model.leader_head:
        raise ValueError(f"ppo.leader_coef={ppo.leader_coef} needs model.leader_head=true (the head it trains)")


def validate_logger(logger) -> None:
    """ValueError naming a logger value that would otherwise turn into wandb, or fail mid-run."""
    if logger.name not in LOGGER_NAMES:
        raise ValueError(f"logger.name={logger.name!r} is unknown; allowed: {', '.join(LOGGER_NAMES)}")
    if logger.mode not in LOGGER_MODES:
        raise ValueError(f"logger.mode={logger.mode!r} is unknown; allowed: {', '.join(LOGGER_MODES)}")
    if not logger.init_timeout_s >= 0 or logger.init_timeout_s == float("inf"):
        raise ValueError(f"logger.init_timeout_s={logger.init_timeout_s!r} must be a finite number of seconds >= 0")


def register_configs() -> None:
    """Register the schemas and the `${isli_uid:}` resolver; idempotent."""
    cs = ConfigStore.instance()
    cs.store(name="base_config", node=IsliConfig)
    # each group's schema is a top-level config that the group's files extend (`- /schema_env@_here_`), so that it
    # is no option of its group: `--help` does not list it, and `+arch=schema_arch` is refused
    for group, node in (("env", EnvConfig), ("ppo", PPOConfig), ("arch", ArchConfig), ("logger", LoggerConfig),
                        ("curriculum", CurriculumConfig)):
        cs.store(name=f"schema_{group}", node=node)
    if not OmegaConf.has_resolver("isli_uid"):
        # a random suffix makes Hydra's per-launch folder unique even for launches in the same second
        OmegaConf.register_new_resolver("isli_uid", lambda: uuid.uuid4().hex[:6], use_cache=True)


def to_container(cfg: Any) -> dict:
    """A resolved plain-dict copy of a config: Hydra's DictConfig (the `hydra` node dropped), an IsliConfig or a
    dict. What a run's record stores and its id hashes."""
    if isinstance(cfg, IsliConfig):
        return dataclasses.asdict(cfg)
    container = OmegaConf.to_container(cfg, resolve=True) if OmegaConf.is_config(cfg) else dict(cfg)
    container.pop("hydra", None)
    return container


def typed(container: dict) -> IsliConfig:
    """The one form of a config through a run: the schema's IsliConfig (nested dataclasses, PPOConfig, EnvConfig,
    ...) of a plain config dict (a composed command or a run's config.yaml, where a key it lacks takes the schema's
    default). A wrong key or type fails here, as at composition."""
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(IsliConfig), container))
