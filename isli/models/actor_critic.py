"""The prober's policy: graph encoder -> S5 stack -> actor and critic MLPs (paper, policy.tex, Fig. s5_agent).

Time-major interface used by PPO:
    net = make_actor_critic(arch_cfg, model_cfg)
    carry = net.initialize_carry(batch_size)
    params = net.init(key, carry, obs_seq, resets)          # obs_seq leaves (T, B, ...), resets (T, B)
    new_carry, (logits, value) = net.apply(params, carry, obs_seq, resets)
    # logits (T, B, 2, 13) float32, value (T, B) float32
"""
from __future__ import annotations

from typing import Any

import jax.numpy as jnp
from flax import linen as nn

from isli.env.types import NUM_ACTIONS, Graph
from isli.models.config import ArchConfig, ModelConfig, validate
from isli.models.encoders import get_encoder
from isli.models.s5 import S5Stack

NUM_ACTION_AXES = 2  # two factorized categorical heads: the prober's two velocity axes


class MLPHead(nn.Module):
    """`layers` x (Dense(hidden), GELU), then Dense(out). He init; the output layer's std is
    `out_scale`/sqrt(fan_in) (0.01 for the actor: a near-uniform initial policy, as PPO practice).

    y: (..., d_model) -> (..., out).
    """

    hidden: int
    layers: int
    out: int
    out_scale: float

    @nn.compact
    def __call__(self, y: jnp.ndarray) -> jnp.ndarray:
        for i in range(self.layers):
            y = nn.gelu(nn.Dense(self.hidden, kernel_init=nn.initializers.he_normal(), name=f"dense_{i}")(y))
        out_init = nn.initializers.variance_scaling(self.out_scale**2, "fan_in", "truncated_normal")
        return nn.Dense(self.out, kernel_init=out_init, name="out")(y)


class ActorCritic(nn.Module):
    """g_k = encoder(o_k); y_k = S5Stack(g_k); logits_k = actor(y_k) (2, 13); v_k = critic(y_k).

    With leader_head (beyond the paper), y_k also feeds a guess of the leader's offset (2,) m, sown into
    the "intermediates" collection for PPO's auxiliary loss (isli.train.ppo.leader_loss).

    carry: tuple of n_layers (B, ssm_size/2) complex64; obs: Graph with leaves (T, B, ...);
    resets: (T, B) bool, True where step t starts an episode (the state is zeroed before it)
    -> (carry after step T-1, (logits (T, B, 2, 13), value (T, B))).
    """

    encoder: str
    d_model: int
    n_layers: int
    ssm_size: int
    blocks: int
    hidden: int
    gat_heads: int
    t2v_dim: int
    head_hidden: int
    head_layers: int
    dt_min: float = 0.001
    dt_max: float = 0.1
    leader_head: bool = False

    @nn.nowrap
    def _stack(self) -> S5Stack:
        return S5Stack(self.n_layers, self.ssm_size, self.blocks, self.dt_min, self.dt_max, name="s5")

    @nn.nowrap
    def initialize_carry(self, batch_size: int):
        """Zero S5 states: a tuple of n_layers arrays (batch_size, ssm_size/2) complex64. Needs no params."""
        return tuple(jnp.zeros((batch_size, self.ssm_size // 2), jnp.complex64) for _ in range(self.n_layers))

    @nn.compact
    def __call__(self, carry, obs: Graph, resets: jnp.ndarray):
        encoder = get_encoder(self.encoder)(self.d_model, self.hidden, self.gat_heads, self.t2v_dim,
                                            name="encoder")
        g = encoder(obs)  # (T, B, d_model): per (t, b), the leading dims ride along
        carry, y = self._stack()(carry, g, resets)
        logits = MLPHead(self.head_hidden, self.head_layers, NUM_ACTION_AXES * NUM_ACTIONS, 0.01,
                         name="actor")(y)
        value = MLPHead(self.head_hidden, self.head_layers, 1, 1.0, name="critic")(y)
        if self.leader_head:
            # the leader's position guess (T, B, 2), m in the prober frame, read by PPO's auxiliary loss through
            # `mutable=["intermediates"]`; acting ignores it
            self.sow("intermediates", "leader_guess",
                     MLPHead(self.head_hidden, 1, 2, 1.0, name="leader")(y).astype(jnp.float32))
        logits = logits.reshape(logits.shape[:-1] + (NUM_ACTION_AXES, NUM_ACTIONS))
        return carry, (logits.astype(jnp.float32), value[..., 0].astype(jnp.float32))


def make_actor_critic(arch: Any, model: Any) -> ActorCritic:
    """ActorCritic from the `arch` and `model` configs (dataclasses, dicts or DictConfigs), validated."""
    arch, model = validate(arch, model)
    assert isinstance(arch, ArchConfig) and isinstance(model, ModelConfig)
    return ActorCritic(
        encoder=arch.name,
        d_model=model.d_model,
        n_layers=model.n_layers,
        ssm_size=model.ssm_size,
        blocks=model.blocks,
        hidden=model.hidden,
        gat_heads=model.gat_heads,
        t2v_dim=model.t2v_dim,
        head_hidden=model.head_hidden,
        head_layers=model.head_layers,
        dt_min=float(model.dt_min),
        dt_max=float(model.dt_max),
        leader_head=bool(model.leader_head),
    )
