"""Policy networks: graph encoders (DS, GAT+DS, GAT+DS+RN, TGR), the S5 stack and the actor-critic.

Names load from their modules on first use, so that `isli.models.config` (the schema and its checks) imports
without Flax: a rejected command line never waits for the network libraries.
"""
import importlib

_HOMES = {
    "ActorCritic": "actor_critic", "make_actor_critic": "actor_critic",
    "ENCODER_NAMES": "config", "ArchConfig": "config", "ModelConfig": "config", "validate": "config",
    "ENCODERS": "encoders", "get_encoder": "encoders",
    "S5Stack": "s5",
}
__all__ = sorted(_HOMES)


def __getattr__(name):
    if name not in _HOMES:
        raise AttributeError(f"module 'isli.models' has no attribute {name!r}")
    return getattr(importlib.import_module(f"isli.models.{_HOMES[name]}"), name)
