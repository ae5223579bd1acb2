"""EnvFields: every scalar parameter of the iSLI environment with its default, in plain Python.

EnvParams (isli.env.params) adds the hide mask and makes them a JAX pytree; the Hydra schema EnvConfig
(isli.env.config) is derived from these fields. Nothing here imports JAX, so a command line checks an env
config in about a second and a rejected one never waits for JAX to load.
"""
from __future__ import annotations

import dataclasses

LEADER_RULES = ("boid", "boid_arrive", "paper")
MLI_MASKS = ("paper", "gains")
BOID_RULES = ("boid", "boid_arrive")  # the leader is a boid steered by a goal-heading energy (not the paper's law)
FORCE_PATH_NAMES = ("by_hand", "autodiff")  # the keys of isli.env.energy.FORCE_PATHS (tests/test_env_forces.py)


def static(default):
    """A field that sets array shapes or code paths: a pytree's static metadata (flax.struct's `pytree_node`)."""
    return dataclasses.field(default=default, metadata={"pytree_node": False})


@dataclasses.dataclass(frozen=True)
class EnvFields:
    """The parameters of EnvParams but its hide mask. Defaults are set C, the default env (docs/design.md); SI units.

    Static fields (`static`) set shapes or code paths and recompile when changed; every other field is a traced
    leaf of EnvParams, so one compiled step serves a sweep over speeds, gains and weights.
    """

    # --- static: shapes and code paths -------------------------------------------------------
    num_agents: int = static(15)  # N, swarm size
    num_substeps: int = static(4)  # Euler substeps per policy step
    # the paper's leader law (its oracle bound at v_max 0.5 is 91% against 50% and 71% for the boid leaders, PARAMS.md)
    leader_rule: str = static("paper")  # "paper" | "boid" | "boid_arrive"
    forces: str = static("by_hand")  # -grad E: "by_hand" | "autodiff" (reference)
    # what the distance mask 1_d scales (paper eq. (mli_rew)): "paper" scales r_MLI of either sign, so moving away from
    # the leader quarters a penalty; "gains" (beyond the paper) scales only a positive r_MLI (isli/env/PARAMS.md)
    mli_mask: str = static("paper")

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
    # a training aid beyond the paper (leader_rule "paper" only): the chance that an episode's leader is a
    # `boid_arrive` leader instead, drawn at reset; 0, the paper's law in every episode, is every evaluated env's
    boid_arrive_share: float = 0.0

    # --- prober, interaction, timing
    # set C, the trained and evaluated contact (docs/design.md "The contact model"); conf/env/isli_set_a.yaml is the
    # paper's (r_p 0.3 m, push_cap null: the unbounded 1/d push)
    r_p: float = 0.15  # m, interaction / counting radius; set C: the oracle's leader share 0.89-0.97, <= 0.46 at 0.3
    push_cap: float = 0.5  # x v_max, the largest push speed (inf: the paper's 1/d); set C: a 0.3 m/s prober cannot
                           # shove another at 1/d = 6.7 m/s
    dt: float = 0.05  # s, policy step (20 Hz)
    prober_v_max: float = 0.3  # m/s, largest action component
    max_steps: int = 2000  # K, truncation
    term_dist: float = 10.0  # m, prober-centroid distance that ends the episode
    # m, the NRP divisor (the paper normalizes without naming a scale); chosen: term_dist's 10 m, so |NRP| <= about 1
    # in a live episode. At 10 m the contact radius r_p is 0.015 (isli/env/PARAMS.md: what a 1 m scale measured)
    nrp_scale: float = 10.0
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
