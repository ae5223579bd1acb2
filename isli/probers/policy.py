"""The prober as the rollout sees it: a frozen, hashable `Policy` whose kind names a registry entry.

    policy = learned_policy(net, env_params)                # the trained actor-critic
    policy = scripted_policy("oracle_station", env_params)  # a behaviour of isli.probers.scripted
    carry, action = policy.act(params, carry, obs, first, key, leader)

Every kind, learned or scripted, is one `Kind` of `KINDS`: a batched act, a batched initial carry and
what the kind may read. Adding a prober is one entry there (and its act in isli.probers.scripted).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp

from isli.env.params import EnvParams
from isli.env.types import Graph
from isli.probers.scripted import (BEHAVIOURS, INTERCEPT_HORIZON_S, STATION_FRACTION, STATION_GAIN, station_velocity,
                                   velocity_to_action)


@dataclass(frozen=True)
class Policy:
    """A prober: `act(params, carry, obs (B, ...), first (B,), key, leader (B,)) -> (carry, action (B, 2))`.

    kind: a key of KINDS ("learned": the trained actor-critic `net`; otherwise a scripted behaviour of
    `isli.probers.scripted`); nrp_scale, prober_v_max and r_p are the env's and have no default here (build a
    policy with learned_policy or scripted_policy from the env's params); the fields below them are the
    behaviours' options. Frozen and hashable: one compiled rollout per policy.
    """

    kind: str
    nrp_scale: float  # m, the env's NRP divisor: NRP x nrp_scale is metres
    prober_v_max: float  # m/s, the env's largest action component
    r_p: float  # m, the env's interaction radius (scripted_sweep: "touched" = within 0.9 r_p)
    net: Any = None  # isli.models.ActorCritic for kind "learned"
    greedy: bool = False  # learned: argmax action instead of sampling the trained stochastic policy
    standoff: float = 1.0  # m, passive follower's distance to the visible centroid
    follow: bool = True  # passive: follow the swarm (True) or stand still (False)
    dwell_steps: int = 100  # scripted_sweep: policy steps spent on one agent at most
    switch_ratio: float = 1.0  # motion_chaser: switch when another agent's mean NN distance is below this x its target's
    station_fraction: float = STATION_FRACTION  # oracle_station: holds this fraction of r_p from its target
    station_gain: float = STATION_GAIN  # 1/s, oracle_station's proportional gain
    intercept_horizon_s: float = INTERCEPT_HORIZON_S  # s, oracle_intercept's longest lead on the flock's course
    aim_follower: bool = False  # oracles: aim at the follower (leader + 1) mod N instead of the leader

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"unknown prober {self.kind!r}; allowed: {', '.join(KINDS)}")
        if KINDS[self.kind].seeded and self.net is None:
            raise ValueError(f"the {self.kind} prober needs its network (net=...)")
        if KINDS[self.kind].needs_head and not getattr(self.net, "leader_head", False):
            raise ValueError(f"the {self.kind} prober reads the network's leader head: evaluate a run trained with "
                             "model.leader_head=true")

    @property
    def seeded(self) -> bool:
        """True when params carry a leading axis of trained seeds."""
        return KINDS[self.kind].seeded

    @property
    def ghost(self) -> bool:
        """True when the prober must not interact with the swarm (its interaction radius is 0)."""
        return KINDS[self.kind].ghost

    def init_carry(self, batch: int, num_agents: int = 0):
        return KINDS[self.kind].init_carry(self, batch, num_agents)

    def act(self, params, carry, obs: Graph, first, key, leader=None):
        """key: (B,) per-episode keys; leader: (B,) true leader indices (read by oracles only)."""
        kind = KINDS[self.kind]
        if leader is None:
            if kind.oracle:
                raise ValueError(f"the {self.kind} prober reads the true leader: pass leader=")
            leader = jnp.zeros(first.shape, jnp.int32)
        return kind.act(self, params, carry, obs, first, key, leader)


# ------------------------------------------------------------------------------------------- kinds
def act_learned(policy: Policy, params, carry, obs: Graph, first, key, leader):
    """The trained actor on one step of the batch; samples per episode (chunking-invariant) or takes the argmax."""
    seq = jax.tree_util.tree_map(lambda x: x[None], obs)
    carry, (logits, _) = policy.net.apply(params, carry, seq, first[None])
    logits = logits[0]
    if policy.greedy:
        action = jnp.argmax(logits, axis=-1)
    else:
        action = jax.vmap(jax.random.categorical)(key, logits)
    return carry, action.astype(jnp.int32)


def act_learned_head(policy: Policy, params, carry, obs: Graph, first, key, leader):
    """The trained network's leader head (its guess of the leader's offset, prober frame) drives the
    station-keeping controller of oracle_station: learned perception, scripted control. It reads nothing
    but its own observation; the network's actor is not used."""
    seq = jax.tree_util.tree_map(lambda x: x[None], obs)
    (carry, _), sown = policy.net.apply(params, carry, seq, first[None], mutable=["intermediates"])
    guess = sown["intermediates"]["leader_guess"][0][0]  # (B, 2) m
    v = jax.vmap(lambda g: station_velocity(g, policy.station_fraction * policy.r_p, policy.station_gain,
                                            policy.prober_v_max))(guess)
    return carry, jax.vmap(lambda u: velocity_to_action(u, policy.prober_v_max))(v)


def _learned_carry(policy: Policy, batch: int, num_agents: int):
    return policy.net.initialize_carry(batch)


def per_episode(act: Callable) -> Callable:
    """A batched act from a scripted behaviour's per-episode act (it takes no parameters)."""
    def batched(policy, params, carry, obs, first, key, leader):
        return jax.vmap(functools.partial(act, policy))(carry, obs, first, key, leader)
    return batched


class Kind(NamedTuple):
    """One prober kind: its batched act and initial carry, and what it reads."""

    act: Callable[..., Any]
    init_carry: Callable[..., Any]
    ghost: bool = False  # its interaction radius is 0: it never touches the swarm
    oracle: bool = False  # it reads the true leader
    seeded: bool = False  # it has trained parameters with a leading seed axis (and needs `net`)
    needs_head: bool = False  # it reads the network's leader head (model.leader_head)


KINDS = {"learned": Kind(act_learned, _learned_carry, seeded=True),
         "learned_head": Kind(act_learned_head, _learned_carry, seeded=True, needs_head=True),
         **{name: Kind(per_episode(b.act), b.init_carry, ghost=b.ghost, oracle=b.oracle)
            for name, b in BEHAVIOURS.items()}}
POLICY_KINDS = tuple(KINDS)
SCRIPTED_KINDS = tuple(k for k, kind in KINDS.items() if not kind.seeded)


def learned_policy(net, env_params: EnvParams, greedy: bool = False, kind: str = "learned") -> Policy:
    """A prober of the trained network (params: a checkpoint's train_state.params with its leading seed axis):
    its actor ("learned") or its leader head driving station keeping ("learned_head")."""
    return Policy(kind, net=net, greedy=greedy, **_policy_env_fields(env_params))


def scripted_policy(kind: str, env_params: EnvParams, **options) -> Policy:
    """A scripted prober of a kind in isli.probers.scripted.BEHAVIOURS (see Policy)."""
    if kind not in SCRIPTED_KINDS:
        raise ValueError(f"unknown scripted prober {kind!r}; allowed: {', '.join(SCRIPTED_KINDS)}")
    return Policy(kind, **_policy_env_fields(env_params), **options)


def _policy_env_fields(env_params: EnvParams) -> dict:
    return {"nrp_scale": float(env_params.nrp_scale), "prober_v_max": float(env_params.prober_v_max),
            "r_p": float(env_params.r_p)}
