"""The iSLI swarm environment: pure JAX, gymnax style (reset / step_env / step), jit- and vmap-able.

    from isli.env import make_params, reset, step
    params = make_params({"num_agents": 15})
    obs, state = reset(key, params)
    obs, state, reward, done, info = step(key, state, action, params)

Names load from their modules on first use, so that `isli.env.config` (the schema and its checks) imports
without the step's modules.
"""
import importlib

_HOMES = {
    "EnvConfig": "config", "make_params": "config",
    "action_to_velocity": "env", "identification": "env", "reset": "env", "step": "env", "step_env": "env",
    "observe": "observation",
    "EnvParams": "params", "EnvState": "params",
    "NUM_ACTIONS": "types", "NUM_GLOBALS": "types", "Graph": "types",
}
__all__ = sorted(_HOMES)


def __getattr__(name):
    if name not in _HOMES:
        raise AttributeError(f"module 'isli.env' has no attribute {name!r}")
    return getattr(importlib.import_module(f"isli.env.{_HOMES[name]}"), name)
