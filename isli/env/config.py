"""EnvConfig (the Hydra schema of group `env`, defaults = set C) and make_params(cfg) -> EnvParams.

EnvConfig is derived from EnvFields (isli.env.fields), so each default is written once; it holds only
int/float/str/Optional fields, so it can be registered in Hydra's ConfigStore. env_values validates every field
and raises ValueError naming the field, the bad value and what is allowed; it imports no JAX, so a bad config
fails in about a second. make_params builds EnvParams from the checked values.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Optional

from isli.env.fields import FORCE_PATH_NAMES, LEADER_RULES, MLI_MASKS, EnvFields


_NULLABLE = {"sensing_radius": "to see every agent", "push_cap": "for the paper's unbounded push"}
"""Fields that are inf in EnvFields and null in the schema (OmegaConf has no inf literal worth typing)."""


def _schema_fields():
    """(name, type, field) of every EnvParams value as the schema holds it, then the hidden agents as text."""
    for f in dataclasses.fields(EnvFields):
        default = f.default
        if f.name in _NULLABLE:
            yield f.name, Optional[float], dataclasses.field(default=None if math.isinf(default) else default)
        else:
            yield f.name, type(default), dataclasses.field(default=default)
    yield "hide_agents", str, dataclasses.field(default="")  # comma-separated agent indices hidden from hide_step on


EnvConfig = dataclasses.make_dataclass("EnvConfig", list(_schema_fields()))
EnvConfig.__module__ = __name__
EnvConfig.__doc__ = ("The Hydra schema of group `env` (conf/env/isli.yaml states nothing else): EnvParams' fields and "
                     "defaults (set C), inf as null, and hide_mask as the text hide_agents. "
                     "Values and their reasons: isli/env/PARAMS.md.")


_FIELDS = {f.name: f for f in dataclasses.fields(EnvConfig)}
_INT_FIELDS = {"num_agents", "num_substeps", "max_steps", "hide_step"}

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
        elif name in ("leader_rule", "hide_agents", "forces", "mli_mask"):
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
    if not 0.0 <= v["boid_arrive_share"] <= 1.0:
        _fail("boid_arrive_share", v["boid_arrive_share"], "must be a probability in [0, 1]")
    if v["boid_arrive_share"] > 0 and v["leader_rule"] != "paper":
        _fail("boid_arrive_share", v["boid_arrive_share"], f"must be 0 with leader_rule={v['leader_rule']} (it mixes "
              "boid_arrive leaders into the paper's law)")
    if v["forces"] not in FORCE_PATH_NAMES:
        _fail("forces", v["forces"], f"must be one of {FORCE_PATH_NAMES}")
    if v["mli_mask"] not in MLI_MASKS:
        _fail("mli_mask", v["mli_mask"], f"must be one of {MLI_MASKS}")
    # a swarm or prober that cannot move trains nothing; it once ran to "completed" with v_max = 0
    for name in ("d_coh", "d_al", "d_sep", "r_p", "dt", "term_dist", "nrp_scale", "spawn_ref_agents", "v_max",
                 "prober_v_max"):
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
    # an episode that ends at its first step trains and scores nothing (the prober spawns lost, or at the goal)
    if v["prober_dist_max"] >= v["term_dist"]:
        _fail("prober_dist_max", v["prober_dist_max"], f"must be < term_dist = {v['term_dist']} (the prober would "
              "spawn out of range, lost at its first step)")
    if v["goal_tol"] >= v["goal_dist_min"]:
        _fail("goal_tol", v["goal_tol"], f"must be < goal_dist_min = {v['goal_dist_min']} (the flock would spawn "
              "at its goal)")
    for name in ("w_mli", "w_ld", "w_as"):  # a negative weight rewards the opposite of the paper's term
        at_least(name, 0.0)
    if v["mask_factor"] > 1.0:
        _fail("mask_factor", v["mask_factor"], "must be in [0, 1] (paper: 1/4 when the leader distance grew)")
    for name, meaning in _NULLABLE.items():
        if v[name] is not None and not v[name] > 0:
            _fail(name, v[name], f"must be > 0, or null {meaning}")


def _hide_mask(text: str, num_agents: int) -> list[bool]:
    """Parse "1,6" into N flags; raise ValueError naming hide_agents on a bad index."""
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
    return mask


def env_values(cfg: Any = None) -> dict:
    """Validate an EnvConfig / dict / DictConfig (missing keys take the default env, set C): every value, with the
    hide mask parsed. ValueError names the bad value and what is allowed."""
    given = _as_dict(EnvConfig() if cfg is None else cfg)
    given.pop("defaults", None)  # present when a raw conf/env/*.yaml is loaded without Hydra
    unknown = sorted(set(given) - set(_FIELDS))
    if unknown:
        raise ValueError(f"env config has unknown keys {unknown}; allowed keys are {sorted(_FIELDS)}")
    values = {**dataclasses.asdict(EnvConfig()), **given}
    _check_types(values)
    _check_ranges(values)
    _hide_mask(values["hide_agents"], values["num_agents"])
    return values


def make_params(cfg: Any = None):
    """EnvParams of a validated EnvConfig / dict / DictConfig (env_values): floats as floats, null as inf."""
    import jax.numpy as jnp

    from isli.env.params import EnvParams

    values = env_values(cfg)
    kwargs = {k: val for k, val in values.items() if k not in ("hide_agents", *_NULLABLE)}
    for name in kwargs:
        if name not in _INT_FIELDS and name not in ("leader_rule", "forces", "mli_mask"):
            kwargs[name] = float(kwargs[name])
    unbounded = {name: float("inf") if values[name] is None else float(values[name]) for name in _NULLABLE}
    return EnvParams(
        **kwargs,
        **unbounded,
        hide_mask=jnp.asarray(_hide_mask(values["hide_agents"], values["num_agents"]), dtype=bool),
        leader_mixture=values["boid_arrive_share"] > 0,
    )
