"""Training aids that the evaluation never sees: env fields that start elsewhere and fade into the
trained env over the first part of training (docs/design.md "The contact model": set C is
hard to explore, so contact is made easier early and the evaluated contact model holds at the end).
"""
from __future__ import annotations

import dataclasses

CURRICULUM_FIELDS = ("r_p", "w_ld", "prober_dist_min", "prober_dist_max", "boid_arrive_share")
"""Env fields a curriculum may start elsewhere; each fades linearly into the evaluated env's value."""


def validate_curriculum(curriculum, leader_rule="paper", env_v_max=None):
    """A frozen (fade_fraction, ((field, start), ...)) or None; one clear error for a bad value. `leader_rule`, the
    env's, allows a boid_arrive_share aid only under the paper's law (it mixes boid_arrive leaders into it);
    `env_v_max`, the env's, must lie in a speed mixture's range (speed_mixture, not a fade)."""
    if curriculum is None:
        return None
    items = dataclasses.asdict(curriculum) if dataclasses.is_dataclass(curriculum) else dict(curriculum)
    _check_speed_mixture(items.pop("v_max_mix", None), env_v_max)  # not a fade: speed_mixture reads it
    fade = float(items.pop("fade_fraction", 0.5))
    if not 0.0 < fade <= 1.0:
        raise ValueError(f"curriculum.fade_fraction={fade!r} must lie in (0, 1]")
    starts = []
    for name, start in items.items():
        if name not in CURRICULUM_FIELDS:
            raise ValueError(f"curriculum.{name} is not a curriculum field; allowed: {', '.join(CURRICULUM_FIELDS)}")
        if start is None:
            continue
        if not float(start) > 0.0:
            raise ValueError(f"curriculum.{name}={start!r} must be > 0 (or null for no aid)")
        if name == "boid_arrive_share" and float(start) > 1.0:
            raise ValueError(f"curriculum.boid_arrive_share={start!r} must be a probability in (0, 1] "
                             "(or null for no aid)")
        if name == "boid_arrive_share" and leader_rule != "paper":
            raise ValueError(f"curriculum.boid_arrive_share={start!r} needs env.leader_rule=paper, not {leader_rule!r} "
                             "(or null for no aid)")
        starts.append((name, float(start)))
    return (fade, tuple(starts)) if starts else None


def _check_speed_mixture(mix, env_v_max=None) -> None:
    if mix is None:
        return
    import math

    bounds = [float(v) for v in mix]
    if len(bounds) != 2 or not 0.0 < bounds[0] <= bounds[1] < math.inf:
        raise ValueError(f"curriculum.v_max_mix={bounds!r} must be [lo, hi] m/s with 0 < lo <= hi < inf (or null for "
                         "no aid)")
    if env_v_max is not None and not bounds[0] <= float(env_v_max) <= bounds[1]:
        # the checkpoint selection and the evaluation's calibration episodes play at env.v_max, the trained speed
        raise ValueError(f"curriculum.v_max_mix={bounds!r} must hold env.v_max={float(env_v_max):g}, the speed that "
                         "the checkpoint selection and the evaluation read as the trained one")


def speed_mixture(curriculum, num_envs: int):
    """The agents' speed v_max of each of the B = num_envs training envs, a (B,) float32 array, or None (every env at
    env.v_max): curriculum.v_max_mix = [lo, hi] gives env i lo + (hi - lo) frac(i phi), phi = (sqrt 5 - 1) / 2,
    for the whole run. The golden-ratio sequence spreads the speeds evenly over [lo, hi) and interleaves them,
    so that any block of envs (the teacher's, ppo.teacher_drive) spans the range as the whole batch does.

    E.g. [0.3, 0.5] over 3 envs: 0.3, 0.3 + 0.2 x 0.618 = 0.4236, 0.3 + 0.2 x 0.236 = 0.3472.
    """
    import numpy as np

    mix = None if curriculum is None else getattr(curriculum, "v_max_mix", None)
    if mix is None:
        return None
    _check_speed_mixture(mix)
    lo, hi = (float(v) for v in mix)
    phi = (np.sqrt(5.0) - 1.0) / 2.0
    return (lo + (hi - lo) * np.mod(np.arange(num_envs) * phi, 1.0)).astype(np.float32)


def env_batch(env_params, speeds):
    """(params, vmap axis) of B envs: env_params shared by all (axis None) when speeds is None, else one copy per env
    with v_max = speeds[i] (axis 0), as the evaluation's rollouts batch their speeds (isli.probers.program)."""
    if speeds is None:
        return env_params, None
    import jax
    import jax.numpy as jnp

    return jax.vmap(lambda v: env_params.replace(v_max=v))(jnp.asarray(speeds, jnp.float32)), 0


def aided_fields(curriculum) -> tuple:
    """The env fields a validated curriculum starts elsewhere (none for None)."""
    return () if curriculum is None else tuple(name for name, _ in curriculum[1])


def curriculum_params(curriculum, env_params, update, num_updates):
    """The env of PPO update `update` (traced, so no recompile): each aided field moves linearly from
    its start to env_params' value, reached after fade_fraction of num_updates and kept from then on.

    E.g. r_p from 0.3 to 0.15 with fade 0.5 of 100 updates: 0.3 at update 0, 0.225 at 25, 0.15 from 50.
    """
    if curriculum is None:
        return env_params
    import jax.numpy as jnp  # here, not above: validate_curriculum runs before JAX loads

    fade, starts = curriculum
    progress = jnp.clip(update / jnp.maximum(fade * num_updates, 1.0), 0.0, 1.0)
    changes = {name: start + (getattr(env_params, name) - start) * progress for name, start in starts}
    if "boid_arrive_share" in changes:
        changes["leader_mixture"] = True  # static: the step compiles the mixture for the whole fade and after it
    return env_params.replace(**changes)


def imitation_weight(ppo, update, num_updates):
    """The imitation loss's weight at PPO update `update` (traced, so no recompile): ppo.imitation_coef, or with
    ppo.imitation_fade f that weight times max(0, 1 - update / (f x num_updates)).

    E.g. imitation_coef 1 with fade 0.5 of 100 updates: 1 at update 0, 0.5 at 25, 0 from 50.
    """
    if ppo.imitation_fade is None:
        return ppo.imitation_coef  # a constant, as before the fade existed: the same program, bit for bit
    import jax.numpy as jnp  # here, not above: validate_curriculum runs before JAX loads

    return ppo.imitation_coef * jnp.clip(1.0 - update / jnp.maximum(ppo.imitation_fade * num_updates, 1.0), 0.0, 1.0)
