"""EnvConfig (the Hydra schema of group `env`, defaults = Set A) and make_params(cfg) -> EnvParams.

EnvConfig holds only int/float/bool/str/Optional fields, so it can be registered in Hydra's
ConfigStore. make_params validates every field and raises ValueError naming the field, the bad
value and what is allowed, so a bad config fails before any JAX code runs.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Optional

import jax.numpy as jnp

from isli.env.params import FORCE_PATHS, LEADER_RULES, EnvParams


@dataclass
class EnvConfig:
    """Every environment parameter: set C (set A of DESIGN.md with r_p 0.15 m and push_cap 0.5). See conf/env/isli.yaml."""

    num_agents: int = 15
    num_substeps: int = 4
    leader_rule: str = "boid"
    forces: str = "by_hand"
    v_max: float = 0.3
    w_coh: float = 2.0
    w_al: float = 2.3
    w_sep: float = 1.0
    d_coh: float = 2.2
    d_al: float = 1.8
    d_sep: float = 0.5
    alpha: float = 3.0
    w_L: float = 12.0
    w_F: float = 1.0
    K_p: float = 0.5
    K_i: float = 0.1
    K_La: float = 0.75
    w_goal: float = 9.0
    r_p: float = 0.15
    push_cap: Optional[float] = 0.5  # None: the paper's unbounded 1/d push
    dt: float = 0.05
    prober_v_max: float = 0.3
    max_steps: int = 2000
    term_dist: float = 10.0
    goal_tol: float = 1.0
    spawn_radius: float = 0.8
    spawn_ref_agents: float = 15.0
    spawn_heading_spread: float = 0.7853981633974483
    goal_dist_min: float = 8.0
    goal_dist_max: float = 15.0
    prober_dist_min: float = 3.0
    prober_dist_max: float = 5.0
    prober_bearing_spread: float = 0.7853981633974483
    w_mli: float = 2.0
    w_ld: float = 0.05
    w_as: float = 0.05
    mask_factor: float = 0.25
    obs_noise_std: float = 0.0
    sensing_radius: Optional[float] = None  # None: the prober sees every agent
    hide_step: int = -1
    hide_agents: str = ""  # comma-separated agent indices hidden from hide_step on, e.g. "1,6"


_FIELDS = {f.name: f for f in dataclasses.fields(EnvConfig)}
_INT_FIELDS = {"num_agents", "num_substeps", "max_steps", "hide_step"}
_NULLABLE = {"sensing_radius": "to see every agent", "push_cap": "for the paper's unbounded push"}


def _fail(name, value, allowed):
    raise ValueError(f"env.{name} = {value!r} is invalid: {allowed}")


def _as_dict(cfg: Any) -> dict:
    """EnvConfig | dict | omegaconf DictConfig -> a plain dict of the given keys."""
    if isinstance(cfg, EnvConfig):
        return dataclasses.asdict(cfg)
    try:
        from omegaconf import DictConfig, OmegaConf

        if isinstance(cfg, DictConfig):
            cfg = OmegaConf.to_container(cfg, resolve=True)
    except ImportError:  # pragma: no cover - omegaconf is a dependency
        pass
    if not isinstance(cfg, dict):
        raise ValueError(f"env config must be an EnvConfig, dict or DictConfig, got {type(cfg).__name__}")
    return dict(cfg)


def _check_types(values: dict) -> None:
    for name, value in values.items():
        if name in _INT_FIELDS:
            if isinstance(value, bool) or not isinstance(value, int):
                _fail(name, value, "must be an integer")
        elif name in ("leader_rule", "hide_agents", "forces"):
            if not isinstance(value, str):
                _fail(name, value, "must be a string")
        elif name in _NULLABLE and value is None:
            continue
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                _fail(name, value, "must be a number")
            if not math.isfinite(value) and name not in _NULLABLE:
                _fail(name, value, "must be finite")


def _check_ranges(v: dict) -> None:
    def at_least(name, lo, strict=False):
        if (v[name] <= lo) if strict else (v[name] < lo):
            _fail(name, v[name], f"must be {'>' if strict else '>='} {lo}")

    at_least("num_agents", 2)
    at_least("num_substeps", 1)
    at_least("max_steps", 1)
    at_least("hide_step", -1)
    if v["leader_rule"] not in LEADER_RULES:
        _fail("leader_rule", v["leader_rule"], f"must be one of {LEADER_RULES}")
    if v["forces"] not in FORCE_PATHS:
        _fail("forces", v["forces"], f"must be one of {FORCE_PATHS}")
    # a swarm or prober that cannot move trains nothing; it once ran to "completed" with v_max = 0
    for name in ("d_coh", "d_al", "d_sep", "r_p", "dt", "term_dist", "spawn_ref_agents", "v_max", "prober_v_max"):
        at_least(name, 0.0, strict=True)
    for name in ("w_coh", "w_al", "w_sep", "w_L", "w_F", "K_p", "K_i", "K_La",
                 "w_goal", "goal_tol", "spawn_radius", "goal_dist_min", "prober_dist_min", "mask_factor",
                 "obs_noise_std"):
        at_least(name, 0.0)
    at_least("alpha", 1.0)  # below 1 the wells' gradient is infinite at their edge
    if not 0.0 <= v["spawn_heading_spread"] <= math.pi:
        _fail("spawn_heading_spread", v["spawn_heading_spread"], "must be in [0, pi] rad")
    if not 0.0 <= v["prober_bearing_spread"] <= math.pi:
        _fail("prober_bearing_spread", v["prober_bearing_spread"], "must be in [0, pi] rad")
    if v["goal_dist_max"] < v["goal_dist_min"]:
        _fail("goal_dist_max", v["goal_dist_max"], f"must be >= goal_dist_min = {v['goal_dist_min']}")
    if v["prober_dist_max"] < v["prober_dist_min"]:
        _fail("prober_dist_max", v["prober_dist_max"], f"must be >= prober_dist_min = {v['prober_dist_min']}")
    for name, meaning in _NULLABLE.items():
        if v[name] is not None and not v[name] > 0:
            _fail(name, v[name], f"must be > 0, or null {meaning}")


def _hide_mask(text: str, num_agents: int):
    """Parse "1,6" into an (N,) bool mask; raise ValueError naming hide_agents on a bad index."""
    mask = [False] * num_agents
    for part in (s.strip() for s in text.split(",")):
        if not part:
            continue
        try:
            idx = int(part)
        except ValueError:
            _fail("hide_agents", text, "must be comma-separated integer agent indices, e.g. '1,6'")
        if not 0 <= idx < num_agents:
            _fail("hide_agents", text, f"indices must be in 0..{num_agents - 1}")
        mask[idx] = True
    return jnp.asarray(mask, dtype=bool)


def make_params(cfg: Any = None) -> EnvParams:
    """Validate an EnvConfig / dict / DictConfig (missing keys take Set A) and build EnvParams."""
    given = _as_dict(EnvConfig() if cfg is None else cfg)
    given.pop("defaults", None)  # present when a raw conf/env/*.yaml is loaded without Hydra
    unknown = sorted(set(given) - set(_FIELDS))
    if unknown:
        raise ValueError(f"env config has unknown keys {unknown}; allowed keys are {sorted(_FIELDS)}")
    values = {**dataclasses.asdict(EnvConfig()), **given}
    _check_types(values)
    _check_ranges(values)
    kwargs = {k: val for k, val in values.items() if k not in ("hide_agents", *_NULLABLE)}
    for name in kwargs:
        if name not in _INT_FIELDS and name not in ("leader_rule", "forces"):
            kwargs[name] = float(kwargs[name])
    unbounded = {name: float("inf") if values[name] is None else float(values[name]) for name in _NULLABLE}
    return EnvParams(
        **kwargs,
        **unbounded,
        hide_mask=_hide_mask(values["hide_agents"], values["num_agents"]),
    )
