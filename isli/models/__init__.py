"""Policy networks: graph encoders (DS, GAT+DS, GAT+DS+RN, TGR), the S5 stack and the actor-critic."""
from isli.models.actor_critic import ActorCritic, make_actor_critic
from isli.models.config import ENCODER_NAMES, ArchConfig, ModelConfig, validate
from isli.models.encoders import ENCODERS, get_encoder
from isli.models.s5 import S5Stack

__all__ = [
    "ActorCritic",
    "ArchConfig",
    "ENCODERS",
    "ENCODER_NAMES",
    "ModelConfig",
    "S5Stack",
    "get_encoder",
    "make_actor_critic",
    "validate",
]
