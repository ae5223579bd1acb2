"""EnvParams (static sizes + traced physics) and EnvState (one episode's state).

Static fields set array shapes or code paths and trigger a recompile when changed. Every
other field is a traced leaf, so one compiled step serves a sweep over speeds, gains and
weights (vmap over a batched EnvParams). Derived values (the spawn radius for N agents, the
substep length, the NRP scale) are computed where they are used, never stored.
"""
from __future__ import annotations

from typing import Optional

import jax.numpy as jnp
from flax import struct

LEADER_RULES = ("boid", "boid_arrive", "paper")
BOID_RULES = ("boid", "boid_arrive")  # the leader is a boid steered by a goal-heading energy (not the paper's law)
FORCE_PATHS = ("by_hand", "autodiff")  # isli.env.energy.FORCE_PATHS


@struct.dataclass
class EnvParams:
    """Every parameter of the iSLI environment. Defaults are Set A (docs/design.md, the paper's push); units SI.

    The Hydra schema `isli.env.config.EnvConfig` defaults to set C (r_p 0.15 m, push_cap 0.5).

    hide_mask: (N,) bool or None (None: nobody is ever hidden).
    """

    # --- static: shapes and code paths -------------------------------------------------------
    num_agents: int = struct.field(pytree_node=False, default=15)  # N, swarm size
    num_substeps: int = struct.field(pytree_node=False, default=4)  # Euler substeps per policy step
    # the paper's leader law (its oracle bound at v_max 0.5 is 91% against 50% and 71% for the boid leaders, README)
    leader_rule: str = struct.field(pytree_node=False, default="paper")  # "paper" | "boid" | "boid_arrive"
    forces: str = struct.field(pytree_node=False, default="by_hand")  # -grad E: "by_hand" | "autodiff" (reference)

    # --- swarm flocking energy (paper eqs. com_disp, cohesion_energy, align_energy, avoid_energy)
    v_max: float = 0.3  # m/s, agents' cruise speed
    w_coh: float = 2.0  # cohesion weight
    w_al: float = 2.3  # alignment weight
    w_sep: float = 1.0  # separation weight
    d_coh: float = 2.2  # m, cohesion neighbourhood radius
    d_al: float = 1.8  # m, alignment radius
    d_sep: float = 0.5  # m, separation radius
    alpha: float = 3.0  # shape exponent of the alignment / separation wells
    w_L: float = 12.0  # leader's weight in every follower's cohesion target
    w_F: float = 1.0  # follower neighbours' weight in the cohesion target (paper: w_F < w_L)

    # --- leader controller (paper eq. (leader) law; docs/design.md "The leader")
    K_p: float = 0.5  # 1/s
    K_i: float = 0.1  # 1/s^2
    K_La: float = 0.75  # 1/s, pull toward the followers' mean
    w_goal: float = 9.0  # weight of the boid leader's goal-steering heading energy

    # --- prober, interaction, timing
    r_p: float = 0.3  # m, interaction / counting radius
    push_cap: float = float("inf")  # largest push speed as a multiple of v_max (inf: the paper's 1/d push)
    dt: float = 0.05  # s, policy step (20 Hz)
    prober_v_max: float = 0.3  # m/s, largest action component
    max_steps: int = 2000  # K, truncation
    term_dist: float = 10.0  # m, prober-centroid distance that ends the episode (also the NRP scale)
    goal_tol: float = 0.0  # m, flock centre this close to the goal ends the episode (0: never, as in the paper)

    # --- spawn geometry
    spawn_radius: float = 0.8  # m, swarm disc radius at spawn_ref_agents agents (scaled sqrt(N/ref))
    spawn_ref_agents: float = 15.0  # agents at which the disc radius is spawn_radius
    spawn_heading_spread: float = 0.7853981633974483  # rad, headings = goal bearing +- this
    goal_dist_min: float = 8.0  # m
    goal_dist_max: float = 15.0  # m
    prober_dist_min: float = 3.0  # m, prober spawn distance from the swarm centre
    prober_dist_max: float = 5.0  # m
    prober_bearing_spread: float = 0.7853981633974483  # rad, prober spawn bearing = goal bearing +- this

    # --- reward (paper eq. (reward_total))
    w_mli: float = 2.0
    w_ld: float = 0.05
    w_as: float = 0.05
    mask_factor: float = 0.25  # 1_d when the leader distance grew (paper eq. (mli_rew))

    # --- observation options beyond the paper (defaults reproduce the paper)
    obs_noise_std: float = 0.0  # m, Gaussian noise on observed positions
    sensing_radius: float = float("inf")  # m, prober sees only agents within it
    hide_step: int = -1  # from this step on, hide_mask agents vanish (-1: never)
    hide_mask: Optional[jnp.ndarray] = None  # (N,) bool


@struct.dataclass
class EnvState:
    """One episode's state. N agents; the leader is index `leader`.

    p: (N, 2) positions; theta: (N,) headings; p_p: (2,) prober position; theta_p: () prober
    heading; v_cmd: (2,) last commanded local-frame prober velocity; goal: (2,); leader: () int32;
    integ: (2,) the leader's integral of the goal error; q: (N,) int32 cumulative interactions;
    p_obs: (N, 2) positions as the prober observes them now (noise included);
    p_obs_prev: (N, 2) the observed positions one step earlier (for the graph-level features);
    d_leader_prev: () prober-leader distance at the previous step; k: () int32 step index;
    ep_return: () running return; ep_length: () int32 running length.
    """

    p: jnp.ndarray
    theta: jnp.ndarray
    p_p: jnp.ndarray
    theta_p: jnp.ndarray
    v_cmd: jnp.ndarray
    goal: jnp.ndarray
    leader: jnp.ndarray
    integ: jnp.ndarray
    q: jnp.ndarray
    p_obs: jnp.ndarray
    p_obs_prev: jnp.ndarray
    d_leader_prev: jnp.ndarray
    k: jnp.ndarray
    ep_return: jnp.ndarray
    ep_length: jnp.ndarray
