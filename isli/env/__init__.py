"""The iSLI swarm environment: pure JAX, gymnax style (reset / step_env / step), jit- and vmap-able.

    from isli.env import make_params, reset, step
    params = make_params({"num_agents": 15})
    obs, state = reset(key, params)
    obs, state, reward, done, info = step(key, state, action, params)
"""
from isli.env.config import EnvConfig, make_params
from isli.env.env import action_to_velocity, reset, step, step_env
from isli.env.observation import observe
from isli.env.params import EnvParams, EnvState
from isli.env.types import NUM_ACTIONS, NUM_GLOBALS, Graph

__all__ = [
    "EnvConfig",
    "EnvParams",
    "EnvState",
    "Graph",
    "NUM_ACTIONS",
    "NUM_GLOBALS",
    "action_to_velocity",
    "make_params",
    "observe",
    "reset",
    "step",
    "step_env",
]
