"""Every prober the evaluation can name, and the one function that builds its rollout policy.

The names are the kinds of isli.probers.policy.KINDS plus the motion classifier, which rolls out the
passive observer and reads its view (isli.probers.motion). A kind's options from the evaluation config
are built by its entry in OPTIONS; a kind without one takes none.
"""
from __future__ import annotations

from isli.env.params import EnvParams
from isli.probers.names import PROBERS, WATCHES
from isli.probers.policy import KINDS, Policy, learned_policy, scripted_policy


def rollout_prober(name: str) -> str:
    """The prober whose rollouts a named prober uses (the motion classifier watches the passive one)."""
    if name not in PROBERS:
        raise ValueError(f"unknown prober {name!r}; allowed: {', '.join(PROBERS)}")
    return WATCHES.get(name, name)


def _passive_options(env_params, *, passive_follow, passive_standoff, **_):
    return {"follow": bool(passive_follow), "standoff": float(passive_standoff)}


def _sweep_options(env_params, *, sweep_dwell_s, action_repeat, **_):
    control_dt = float(env_params.dt) * action_repeat
    return {"dwell_steps": max(1, int(round(sweep_dwell_s / control_dt)))}


OPTIONS = {"passive": _passive_options, "scripted_sweep": _sweep_options}


def make_policy(name: str, env_params: EnvParams, *, net=None, greedy: bool = False, passive_follow: bool = True,
                passive_standoff: float = 1.0, sweep_dwell_s: float = 5.0, action_repeat: int = 1) -> Policy:
    """The rollout policy of prober `name` (motion_classifier -> the passive observer)."""
    kind = rollout_prober(name)
    if KINDS[kind].seeded:
        if net is None:
            raise ValueError(f"the {kind} prober needs the trained network")
        return learned_policy(net, env_params, greedy=greedy, kind=kind)
    build = OPTIONS.get(kind)
    options = build(env_params, passive_follow=passive_follow, passive_standoff=passive_standoff,
                    sweep_dwell_s=sweep_dwell_s, action_repeat=action_repeat) if build else {}
    return scripted_policy(kind, env_params, **options)
