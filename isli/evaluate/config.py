"""The checks and names of `python -m isli.evaluate`'s config (its schema: isli/evaluate/schema.py).

`register_eval_configs()` puts the schema in Hydra's ConfigStore, so a misspelt key or a wrong type fails at
composition. `typed_eval` turns the composed node into the schema's EvalConfig, the one form the evaluation takes,
and `validate_eval` checks what types cannot (ranges, names, an empty grid), raising EvalConfigError naming the
bad value and what is allowed.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import uuid
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

from isli.evaluate.schema import EvaluateConfig
from isli.estimator.names import EVIDENCE_FITS, FEATURES, TIME_SCALES
from isli.estimator.names import MODES as POSTERIOR_MODES
from isli.probers.names import PROBERS, WATCHES  # the names eval.probers may hold
REFERENCES = {"oracle_station": "oracle bound", "oracle_pursuit": "oracle bound", "oracle_intercept": "oracle bound",
              "motion_classifier": "passive classifier", "random": "random prober",
              "learned_head": "its leader head driving station keeping"}
"""Probers printed beside the learned one, and what each stands for."""
ENV_SETTINGS = ("isli", "set_a", "isli_strong_leader", "obs_noise", "sensing_radius")


EVALS_DIR = "evals"  # eval records land in <output_root>/evals/<id>
EVAL_EXPERIMENTS = ("confidence_n19", "confidence_n19_fast", "generalization", "disconnection", "control_rate_5hz",
                    "baselines")
"""The evaluation experiments (experiments/<name>.yaml with an `eval:` node), in the report's order."""


class EvalConfigError(ValueError):
    """An evaluation config the program cannot run; the message names the bad value and what is allowed."""


def register_eval_configs() -> None:
    """Register the evaluate schema and the `${isli_uid:}` resolver of the hydra folders; idempotent.

    Imports nothing of JAX, so that a bad command line fails in a second.
    """
    cs = ConfigStore.instance()
    cs.store(name="base_evaluate", node=EvaluateConfig)
    if not OmegaConf.has_resolver("isli_uid"):  # the same resolver as isli.config.register_configs
        OmegaConf.register_new_resolver("isli_uid", lambda: uuid.uuid4().hex[:6], use_cache=True)


# ------------------------------------------------------------------------------------------- validation
def _int_list(value: Any, name: str) -> list[int]:
    items = list(value) if isinstance(value, (list, tuple)) or OmegaConf.is_list(value) else [value]
    out = []
    for v in items:
        if isinstance(v, bool) or not isinstance(v, int):
            raise EvalConfigError(f"{name} = {value!r}: every entry must be an integer, got {v!r}")
        out.append(int(v))
    return out


def _float_list(value: Any, name: str) -> list[float]:
    items = list(value) if isinstance(value, (list, tuple)) or OmegaConf.is_list(value) else [value]
    out = []
    for v in items:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise EvalConfigError(f"{name} = {value!r}: every entry must be a finite number, got {v!r}")
        out.append(float(v))
    return out


def grid_num_agents(ev) -> list[int]:
    """The swarm sizes of the grid, validated (each N >= 2, at least one)."""
    ns = _int_list(ev.num_agents, "eval.num_agents")
    if not ns:
        raise EvalConfigError("eval.num_agents is empty: give at least one swarm size, e.g. eval.num_agents=[6,8]")
    bad = [n for n in ns if n < 2]
    if bad:
        raise EvalConfigError(f"eval.num_agents = {ns} contains {bad}: the env and the checkpoint's encoders "
                              "accept any swarm size N >= 2 (one leader and at least one follower)")
    return sorted(dict.fromkeys(ns))


def grid_v_max(ev) -> list[float]:
    """The agent speeds of the grid: eval.v_max if given, else num_speeds speeds over v_range."""
    if ev.v_max is not None:
        vs = _float_list(ev.v_max, "eval.v_max")
        if not vs:
            raise EvalConfigError("eval.v_max is empty: give at least one speed, e.g. eval.v_max=[0.3], "
                                  "or set eval.v_max=null to use eval.num_speeds over eval.v_range")
    else:
        lo, hi = _float_list(ev.v_range, "eval.v_range") if len(ev.v_range) == 2 else (None, None)
        if lo is None:
            raise EvalConfigError(f"eval.v_range = {list(ev.v_range)} must be [low, high] (m/s)")
        if ev.num_speeds < 1:
            raise EvalConfigError(f"eval.num_speeds = {ev.num_speeds}: the grid needs at least one speed")
        if not 0 < lo <= hi:
            raise EvalConfigError(f"eval.v_range = [{lo}, {hi}] must satisfy 0 < low <= high")
        vs = [lo] if ev.num_speeds == 1 else [lo + (hi - lo) * i / (ev.num_speeds - 1) for i in range(ev.num_speeds)]
    bad = [v for v in vs if v <= 0]
    if bad:
        raise EvalConfigError(f"eval.v_max = {vs} contains {bad}: speeds must be > 0 m/s (a swarm that cannot "
                              "move has no leader to find)")
    return [round(v, 6) for v in sorted(dict.fromkeys(vs))]


def action_repeats(ev) -> list[int]:
    reps = _int_list(ev.action_repeat, "eval.action_repeat")
    if not reps or any(r < 1 for r in reps):
        raise EvalConfigError(f"eval.action_repeat = {reps}: each must be an integer >= 1 "
                              "(1 = the 20 Hz training rate, 4 = 5 Hz)")
    return list(dict.fromkeys(reps))


def planned_work(ev, episode_steps: int) -> int:
    """Agent-steps an evaluation simulates (each of N + 1 bodies per env step), for progress and ETAs only:
    the test rollouts of every prober kind, setting and rate over the grid, and the calibration rollouts of
    the probers that fit a likelihood. Trained seeds multiply both alike, so they are left out."""
    kinds = list(dict.fromkeys(WATCHES.get(p, p) for p in ev.probers))
    fitted = list(dict.fromkeys(WATCHES.get(p, p) for p in ev.probers if p not in WATCHES))
    conditions = len(ev.env_settings) * len(action_repeats(ev))
    test = len(kinds) * len(grid_v_max(ev)) * ev.episodes * sum(n + 1 for n in grid_num_agents(ev))
    est = ev.estimator
    fit_vs = len(est.fit_v_max) if est.fit_v_max is not None else 1
    fit_ns = grid_num_agents(ev) if est.fit_per_num_agents else dict.fromkeys(int(n) for n in est.fit_num_agents)
    fit = len(fitted) * fit_vs * est.fit_episodes * sum(n + 1 for n in fit_ns)
    return int(conditions * (test + fit) * episode_steps)


def _check_estimator_fit(est) -> None:
    """The likelihood's settings, which would otherwise fail (or fall back to a flat likelihood) after the
    calibration rollouts."""
    if est.fit_v_max is not None and any(v <= 0 for v in _float_list(est.fit_v_max, "eval.estimator.fit_v_max")):
        raise EvalConfigError(f"eval.estimator.fit_v_max = {list(est.fit_v_max)}: speeds must be > 0 m/s, or null")
    for name, allowed in (("feature", FEATURES), ("time_scale", TIME_SCALES), ("evidence", EVIDENCE_FITS)):
        if getattr(est, name) not in allowed:
            raise EvalConfigError(f"eval.estimator.{name} = {getattr(est, name)!r}; allowed: {', '.join(allowed)}")
    for name, minimum in (("time_bins", 1), ("grid_size", 2), ("max_points", 2), ("calibration_bins", 1)):
        if getattr(est, name) < minimum:
            raise EvalConfigError(f"eval.estimator.{name} = {getattr(est, name)} must be >= {minimum}")
    if not (math.isfinite(est.epsilon) and 0 < est.epsilon < 1):
        raise EvalConfigError(f"eval.estimator.epsilon = {est.epsilon} must be in (0, 1) (the floor's mass)")
    if est.bandwidth is not None and not (math.isfinite(est.bandwidth) and est.bandwidth > 0):
        raise EvalConfigError(f"eval.estimator.bandwidth = {est.bandwidth} must be a finite number > 0, or null "
                              "(Scott's rule)")
    if not (math.isfinite(est.temperature) and est.temperature >= 0):
        raise EvalConfigError(f"eval.estimator.temperature = {est.temperature} must be a finite number >= 0")


def unknown_keys(node, schema: type, prefix: str) -> list[str]:
    """The keys of `node` that the dataclass `schema` (and its nested dataclasses) does not declare, by full name.
    Hydra lets `+eval.KEY=...` append a key to a typed node; nothing would read it."""
    import typing

    hints = typing.get_type_hints(schema)
    found = []
    for key in node.keys():
        if key not in hints:
            found.append(f"{prefix}.{key}")
        elif dataclasses.is_dataclass(hints[key]) and OmegaConf.is_dict(node[key]):
            found += unknown_keys(node[key], hints[key], f"{prefix}.{key}")
    return found


def typed_eval(node) -> "EvalConfig":
    """The composed `eval` node as the one form every evaluation function takes: the schema's EvalConfig, checked
    once (an appended `+eval.KEY=...` passes Hydra's composition, so the keys first, then `validate_eval`)."""
    from isli.evaluate.schema import EvalConfig

    unknown = unknown_keys(node, EvalConfig, "eval")
    if unknown:
        raise EvalConfigError(f"{', '.join(unknown)}: no such key of the evaluation config "
                              "(python -m isli.evaluate run=RUN --cfg job shows every key)")
    ev = OmegaConf.to_object(node)
    validate_eval(ev)
    return ev


def validate_eval(ev) -> None:
    """Every check of an EvalConfig that types cannot do; raises EvalConfigError."""
    grid_num_agents(ev)
    grid_v_max(ev)
    action_repeats(ev)
    if not ev.probers:
        raise EvalConfigError(f"eval.probers is empty; allowed: {', '.join(PROBERS)}")
    unknown = [p for p in ev.probers if p not in PROBERS]
    if unknown:
        raise EvalConfigError(f"eval.probers has unknown prober(s) {unknown}; allowed: {', '.join(PROBERS)}")
    if not ev.env_settings:
        allowed = ", ".join(sorted(set(ENV_SETTINGS) | set(ev.settings)))
        raise EvalConfigError(f"eval.env_settings is empty; allowed: {allowed}")
    known = set(ev.settings) | {"isli"}
    unknown = [s for s in ev.env_settings if s not in known]
    if unknown:
        raise EvalConfigError(f"eval.env_settings has unknown setting(s) {unknown}; defined in eval.settings: "
                              f"{', '.join(sorted(known))}")
    for name, minimum in (("episodes", 1), ("batch_size", 1)):
        if getattr(ev, name) < minimum:
            raise EvalConfigError(f"eval.{name} = {getattr(ev, name)} must be >= {minimum}")
    est = ev.estimator
    fit_ns = _int_list(est.fit_num_agents, "eval.estimator.fit_num_agents")
    if not fit_ns or any(n < 2 for n in fit_ns):
        raise EvalConfigError(f"eval.estimator.fit_num_agents = {fit_ns}: give at least one swarm size, each >= 2")
    if est.fit_v_max is not None and not _float_list(est.fit_v_max, "eval.estimator.fit_v_max"):
        raise EvalConfigError("eval.estimator.fit_v_max is empty: give speeds or null (the trained v_max)")
    if est.fit_episodes < 2:
        raise EvalConfigError(f"eval.estimator.fit_episodes = {est.fit_episodes} must be >= 2")
    if est.fit_action_repeat is not None and est.fit_action_repeat < 1:
        raise EvalConfigError(f"eval.estimator.fit_action_repeat = {est.fit_action_repeat} must be >= 1 or null")
    if not 0 < est.threshold < 1:
        raise EvalConfigError(f"eval.estimator.threshold = {est.threshold} must be in (0, 1)")
    if est.step_stride < 1:
        raise EvalConfigError(f"eval.estimator.step_stride = {est.step_stride} must be >= 1")
    if est.mode not in POSTERIOR_MODES:
        raise EvalConfigError(f"eval.estimator.mode = {est.mode!r} is not a posterior; allowed: "
                              f"{', '.join(POSTERIOR_MODES)}")
    _check_estimator_fit(est)
    if ev.baselines.motion_stride < 1:
        raise EvalConfigError(f"eval.baselines.motion_stride = {ev.baselines.motion_stride} must be >= 1")
    for name in ("passive_standoff", "sweep_dwell_s", "motion_c"):
        value = getattr(ev.baselines, name)
        if not (math.isfinite(value) and value > 0):
            raise EvalConfigError(f"eval.baselines.{name} = {value} must be a finite number > 0")
    if ev.paper_accuracy is not None and not 0 <= ev.paper_accuracy <= 1:
        raise EvalConfigError(f"eval.paper_accuracy = {ev.paper_accuracy} must be a fraction in [0, 1], or null")
    d = ev.disconnect
    if d.hide_time_s is not None and (d.hide_time_s < 0 or not math.isfinite(d.hide_time_s)):
        raise EvalConfigError(f"eval.disconnect.hide_time_s = {d.hide_time_s} must be >= 0 s, or null")
    if d.hide_time_s is not None:
        small = [n for n in grid_num_agents(ev) if n - 1 < d.num_hidden]
        if d.num_hidden < 1 or small:
            raise EvalConfigError(f"eval.disconnect.num_hidden = {d.num_hidden} must be in 1..N-1 for every N "
                                  f"of the grid (too large for N = {small})")
    if ev.record.posterior_episodes < 0:
        raise EvalConfigError(f"eval.record.posterior_episodes = {ev.record.posterior_episodes} must be >= 0")


IDENTITY_DEFAULTS = {"checkpoint": "last", "estimator.evidence": "kde", "estimator.fit_per_num_agents": False}
"""Keys (dotted into nested configs) added after eval records existed: left out of the identity at these values,
so older records keep their ids."""


def _without_identity_defaults(body: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in body.items():
        path = prefix + k
        if isinstance(v, dict):
            out[k] = _without_identity_defaults(v, path + ".")
        elif not (path in IDENTITY_DEFAULTS and v == IDENTITY_DEFAULTS[path]):
            out[k] = v
    return out


def eval_identity(source_run: str, ev, drop=()) -> str:
    """10 hex of sha256(source run id + the EvalConfig as plain data, less `drop` keys and IDENTITY_DEFAULTS)."""
    body = _without_identity_defaults({k: v for k, v in dataclasses.asdict(ev).items() if k not in drop})
    text = json.dumps({"source_run": source_run, "eval": body}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:10]
