"""Structured-config schemas of the policy network, and their validation.

`ArchConfig` is the Hydra group `arch` (which graph encoder); `ModelConfig` is the separate `model`
node with every width (set by presets, so `+arch=NAME` appended after a preset cannot clobber widths).
Fields are plain int/float/bool/str so that OmegaConf can type-check them at composition.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

ENCODER_NAMES = ("ds", "gat_ds", "gat_ds_rn", "tgr")  # the keys of isli.models.encoders.ENCODERS


@dataclass
class ArchConfig:
    """Which graph encoder feeds the S5 stack (paper, sim_experiments.tex "Comparison with Baseline Models")."""

    name: str = "tgr"  # one of ds | gat_ds | gat_ds_rn | tgr


@dataclass
class ModelConfig:
    """Widths of encoder, S5 stack and heads. Defaults are the paper's best size (S5 256 x 4, Table I)."""

    d_model: int = 256  # H, S5 width; the encoder output is projected to it (paper grid 128 / 256)
    n_layers: int = 4  # S5 layers (paper grid 2 / 4)
    ssm_size: int = 256  # P, state size per layer; even: conjugate symmetry keeps P/2 complex modes
    blocks: int = 1  # J, HiPPO-N blocks of the block-diagonal init; must divide P into even blocks
    hidden: int = 128  # per-node width of GAT, DeepSets and RelationNet; also the width of g_DS, g_RN
    gat_heads: int = 4  # GAT heads; hidden must be divisible by it
    t2v_dim: int = 16  # Time2Vec channels: 1 linear + (t2v_dim - 1) sine
    head_hidden: int = 256  # width of the actor and critic MLPs
    head_layers: int = 2  # hidden layers of the actor and critic MLPs
    dt_min: float = 0.001  # S5 log-step init range, lower end (Smith et al. 2022)
    dt_max: float = 0.1  # S5 log-step init range, upper end
    leader_head: bool = False  # beyond the paper: an MLP on y_k guessing where the leader is (training aid; ppo.leader_coef)


def _as_dict(cfg: Any, cls: type) -> dict:
    """A dataclass instance, a mapping or an omegaconf DictConfig as a plain dict."""
    if cfg is None:
        return {}
    if dataclasses.is_dataclass(cfg) and not isinstance(cfg, type):
        return dataclasses.asdict(cfg)
    try:  # omegaconf is a dependency of the package, but keep the models importable without it
        from omegaconf import DictConfig, OmegaConf

        if isinstance(cfg, DictConfig):
            return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]
    except ImportError:  # pragma: no cover
        pass
    if isinstance(cfg, Mapping):
        return dict(cfg)
    raise ValueError(f"{cls.__name__}: expected a dataclass, dict or DictConfig, got {type(cfg).__name__}")


def coerce(cfg: Any, cls: type) -> Any:
    """Build `cls` from a dataclass / dict / DictConfig; an unknown key is a ValueError naming it."""
    if isinstance(cfg, cls):
        return cfg
    d = _as_dict(cfg, cls)
    allowed = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(d) - set(allowed))
    if unknown:
        raise ValueError(f"{cls.__name__}: unknown key(s) {unknown}; allowed: {allowed}")
    return cls(**d)


def _check_int(name: str, value: Any, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"model.{name} must be an int >= {minimum}, got {value!r}")
    if value < minimum:
        raise ValueError(f"model.{name} must be >= {minimum}, got {value}")


def validate(arch: Any, model: Any) -> tuple[ArchConfig, ModelConfig]:
    """Check the encoder name and the widths; raise ValueError naming the bad value and what is allowed."""
    arch = coerce(arch, ArchConfig)
    model = coerce(model, ModelConfig)
    if arch.name not in ENCODER_NAMES:
        raise ValueError(f"unknown encoder arch.name={arch.name!r}; allowed: {', '.join(ENCODER_NAMES)}")
    for name, minimum in [
        ("d_model", 1),
        ("n_layers", 1),
        ("ssm_size", 2),
        ("blocks", 1),
        ("hidden", 1),
        ("gat_heads", 1),
        ("t2v_dim", 2),
        ("head_hidden", 1),
        ("head_layers", 1),
    ]:
        _check_int(name, getattr(model, name), minimum)
    if model.ssm_size % 2:
        raise ValueError(f"model.ssm_size must be even (conjugate symmetry keeps P/2 modes), got {model.ssm_size}")
    if model.ssm_size % model.blocks or (model.ssm_size // model.blocks) % 2:
        raise ValueError(
            f"model.ssm_size={model.ssm_size} must split into model.blocks={model.blocks} blocks of even size "
            f"(allowed blocks: divisors J of {model.ssm_size} with {model.ssm_size}/J even)"
        )
    if model.hidden % model.gat_heads:
        raise ValueError(
            f"model.hidden={model.hidden} must be divisible by model.gat_heads={model.gat_heads}"
        )
    for name in ("dt_min", "dt_max"):
        v = getattr(model, name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
            raise ValueError(f"model.{name} must be a float > 0, got {v!r}")
    if model.dt_min > model.dt_max:
        raise ValueError(f"model.dt_min={model.dt_min} must be <= model.dt_max={model.dt_max}")
    return arch, model
