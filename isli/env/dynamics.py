"""Swarm physics: flocking energy, leader controller, prober interaction force, Euler integration.

Shapes: N agents. Positions enter the hot path as separate x, y components (N,): XLA on CPU
vectorises these far better than (N, 2) rows. Pair terms live in "pair slots" (see
`DENSE_PAIRS_ABOVE`): a flat (N(N-1)/2,) axis for small N, dense (N, N) arrays for large N.
The swarm's forces are -grad E from one `jax.grad` of the summed energy per substep;
stop-gradients make cohesion and alignment turn the agents without pushing them.
"""
from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from isli.env.params import EnvParams

_TINY = 1e-12


# --------------------------------------------------------------------------- guarded helpers
def safe_hypot(a, b):
    """sqrt(a^2 + b^2), 0 with a zero gradient where both are 0 (coincident points)."""
    sq = a * a + b * b
    pos = sq > _TINY
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, sq, 1.0)), 0.0)


def safe_norm(v):
    """Euclidean norm of 2-vectors v (..., 2); 0 at v = 0."""
    return safe_hypot(v[..., 0], v[..., 1])


def safe_div(a, b):
    """a / b where b != 0, else 0."""
    nz = b != 0
    return jnp.where(nz, a / jnp.where(nz, b, 1.0), 0.0)


def safe_unit(v):
    """v / ||v|| for 2-vectors (..., 2); 0 where v = 0."""
    n = safe_norm(v)
    return v * safe_div(1.0, n)[..., None]


def clip_norm(v, max_norm):
    """v (..., 2) scaled down so that ||v|| <= max_norm (max_norm >= 0)."""
    n = safe_norm(v)
    return v * jnp.where(n > max_norm, safe_div(max_norm, n), 1.0)[..., None]


def wrap_angle(theta):
    """Angles wrapped into [-pi, pi)."""
    return (theta + jnp.pi) % (2.0 * jnp.pi) - jnp.pi


def rotate(v, angle):
    """Rotate 2-vectors v (..., 2) counter-clockwise by angle (radians)."""
    c, s = jnp.cos(angle), jnp.sin(angle)
    return jnp.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]], axis=-1)


DENSE_PAIRS_ABOVE = 48
"""Pair layout: up to this N, the P = N(N-1)/2 unordered pairs as a flat axis built by constant
incidence products (N^3 flops, but XLA on CPU vectorises the long pair axis well: 4x faster than
dense at N = 15, even at N = 50); above it, dense (N, N) broadcasts with every pair listed twice
at weight 1/2 (N^2 flops, for large swarms)."""


def _dense(n: int) -> bool:
    return n > DENSE_PAIRS_ABOVE


@functools.lru_cache(maxsize=None)
def pair_matrices(n: int):
    """Constant incidence matrices (E_i, E_j), each (N, P), of the unordered pairs i < j.

    v @ E_i gathers v_i for every pair, so x @ (E_i - E_j) is every x_i - x_j at once.
    """
    i, j = np.triu_indices(n, k=1)
    e_i = np.zeros((n, len(i)), np.float32)
    e_j = np.zeros((n, len(i)), np.float32)
    e_i[i, np.arange(len(i))] = 1.0
    e_j[j, np.arange(len(i))] = 1.0
    return e_i, e_j


def pair_weights(n: int) -> np.ndarray:
    """Weight of every pair slot, so that sum(w * pair_energy) counts each unordered pair once.

    Flat layout: ones (P,). Dense layout: (N, N), 1/2 off the diagonal (each pair is listed as
    (i, j) and (j, i)) and 0 on it (no self pairs).
    """
    return _pair_weights(n, _dense(n))


@functools.lru_cache(maxsize=None)
def _pair_weights(n: int, dense: bool) -> np.ndarray:
    if dense:
        return 0.5 * (1.0 - np.eye(n, dtype=np.float32))
    return np.ones(n * (n - 1) // 2, np.float32)


def pair_gather(v):
    """(v_i, v_j) for every pair slot of agent values v (N,)."""
    n = v.shape[-1]
    if _dense(n):
        return jnp.broadcast_to(v[:, None], (n, n)), jnp.broadcast_to(v[None, :], (n, n))
    e_i, e_j = pair_matrices(n)
    return v @ e_i, v @ e_j


def pair_difference(v):
    """v_i - v_j for every pair slot (one product in the flat layout)."""
    n = v.shape[-1]
    if _dense(n):
        return v[:, None] - v[None, :]
    e_i, e_j = pair_matrices(n)
    return v @ (e_i - e_j)


def to_agents(v, first: float, second: float, n: int):
    """Per-agent sums (N,) of pair values v: slot (i, j) adds first * v to agent i and second * v to j."""
    if _dense(n):
        return first * jnp.sum(v, axis=1) + second * jnp.sum(v, axis=0)
    e_i, e_j = pair_matrices(n)
    return v @ (first * e_i + second * e_j).T


def pairwise(x, y):
    """dx = x_i - x_j, dy and the zero-guarded distance for every pair slot (see `pair_weights`)."""
    dx, dy = pair_difference(x), pair_difference(y)
    return dx, dy, safe_hypot(dx, dy)


def _well(dist, radius, alpha):
    """(1 - d/radius)^alpha / alpha inside the radius, 0 outside; the power is exp(alpha log .)."""
    z = 1.0 - dist / radius
    inside = z > 0
    return jnp.where(inside, jnp.exp(alpha * jnp.log(jnp.where(inside, z, 1.0))), 0.0) / alpha


# --------------------------------------------------------------------------- energy terms
def align_pair_energy(dist, n_dot, params: EnvParams):
    """Alignment energy of a pair at distance dist with n_i . n_j = n_dot (broadcasts).

    paper eq. (align_energy): w_al/alpha (1 - d/d_al)^alpha (1 - n_i.n_j)^2 if d < d_al, else 0.
    """
    return params.w_al * _well(dist, params.d_al, params.alpha) * (1.0 - n_dot) ** 2


def separate_pair_energy(dist, params: EnvParams):
    """Separation energy of a pair at distance dist (broadcasts).

    paper eq. (avoid_energy): w_sep/alpha (1 - d/d_sep)^alpha if d < d_sep, else 0.
    """
    return params.w_sep * _well(dist, params.d_sep, params.alpha)


def cohesion_displacement(x, y, dx, dy, dist, is_leader, params: EnvParams):
    """Each agent's cohesion target Delta p_i as (tx, ty), each (N,), pointing TOWARD the group.

    paper eq. (com_disp) with the sign of DESIGN.md ("Cohesion's sign"):
    Delta p_i = (w_F sum_{j in N_i} (p_j - p_i) + w_L (p_L - p_i)) / (w_F |N_i| + w_L),
    N_i = the followers j != i with d_ij < d_coh; the leader enters only through its w_L term.
    x, y: (N,); dx, dy, dist: over the pair slots (see `pairwise`); is_leader: (N,) bool.
    """
    n = x.shape[-1]
    close = pair_weights(n) * (dist < params.d_coh)
    # sum over every close j of (p_j - p_i): slot (i, j) adds -dx_ij to agent i and +dx_ij to j
    sum_x = to_agents(close * dx, -1.0, 1.0, n)
    sum_y = to_agents(close * dy, -1.0, 1.0, n)
    count = to_agents(close, 1.0, 1.0, n)
    # take the leader out of N_i (O(N)); it enters through the w_L term instead
    p_leader = leader_position(x, y, is_leader)
    lx, ly = p_leader[0] - x, p_leader[1] - y  # p_L - p_i
    close_l = ((lx * lx + ly * ly < params.d_coh ** 2) & ~is_leader).astype(x.dtype)
    sum_x, sum_y, count = sum_x - close_l * lx, sum_y - close_l * ly, count - close_l
    inv = safe_div(1.0, params.w_F * count + params.w_L)
    return (params.w_F * sum_x + params.w_L * lx) * inv, (params.w_F * sum_y + params.w_L * ly) * inv


def cohere_agent_energy(u_dot_n, params: EnvParams):
    """Per-agent cohesion energy for u_dot_n = (Delta p_i / |Delta p_i|) . n_i (broadcasts).

    paper eq. (cohesion_energy): 0.5 w_coh (1 - u . n_i)^2.
    """
    return 0.5 * params.w_coh * (1.0 - u_dot_n) ** 2


def goal_heading_energy(u_dot_n, scale, params: EnvParams):
    """The boid leader's goal-steering energy (DESIGN "What worked better").

    scale * 0.5 w_goal (1 - u . n_L)^2, u the direction of v_L, scale = min(|v_L|/v_max, 1).
    """
    return scale * 0.5 * params.w_goal * (1.0 - u_dot_n) ** 2


def total_energy(x, y, theta, is_leader, u_goal, goal_scale, params: EnvParams):
    """E = E_align + E_separate + E_cohere (+ the boid leader's goal energy); a scalar.

    x, y, theta: (N,). Pair energies count each unordered pair once. Stop-gradients on
    Delta p_ij in alignment and on Delta p_i in cohesion (paper, "Cohesion", "Alignment"), so
    only separation has a positional gradient. u_goal: (2,) unit direction of v_L; goal_scale: ().
    """
    w = pair_weights(x.shape[-1])
    dx, dy, dist = pairwise(x, y)
    c, s = jnp.cos(theta), jnp.sin(theta)
    (c_i, c_j), (s_i, s_j) = pair_gather(c), pair_gather(s)
    n_dot = c_i * c_j + s_i * s_j  # n_i . n_j
    e_align = jnp.sum(w * align_pair_energy(jax.lax.stop_gradient(dist), n_dot, params))
    e_sep = jnp.sum(w * separate_pair_energy(dist, params))
    tx, ty = jax.lax.stop_gradient(cohesion_displacement(x, y, dx, dy, dist, is_leader, params))
    inv = safe_div(1.0, safe_hypot(tx, ty))
    e_coh_i = cohere_agent_energy((tx * c + ty * s) * inv, params)
    e_coh = jnp.sum(jnp.where(is_leader, 0.0, e_coh_i))  # the leader has no cohesion term
    if params.leader_rule == "boid":
        u_dot_n = jnp.where(is_leader, u_goal[0] * c + u_goal[1] * s, 1.0)
        e_goal = jnp.sum(goal_heading_energy(u_dot_n, goal_scale, params))
    else:  # paper law: the leader's velocity is the control law; no energy steers it
        e_goal = 0.0
    return e_align + e_sep + e_coh + e_goal


energy_gradients = jax.grad(total_energy, argnums=(0, 1, 2))
"""(dE/dx, dE/dy, dE/dtheta), each (N,), from one reverse pass over the summed energy."""


# --------------------------------------------------------------------------- leader controller
def leader_position(x, y, is_leader):
    """p_L (2,) picked by the boolean mask is_leader (N,)."""
    return jnp.stack([jnp.sum(jnp.where(is_leader, x, 0.0)), jnp.sum(jnp.where(is_leader, y, 0.0))])


def followers_mean(x, y, is_leader):
    """p_bar_alpha = mean of the followers' positions (2,) (paper, after the leader law)."""
    w = (~is_leader).astype(x.dtype)
    inv = 1.0 / jnp.maximum(jnp.sum(w), 1.0)
    return jnp.stack([jnp.sum(w * x) * inv, jnp.sum(w * y) * inv])


def leader_pi(error, integ, params: EnvParams):
    """PI part of the leader law K_p e + K_i int(e), e = p_G - p_L; paper eq. (leader law). (2,)."""
    return params.K_p * error + params.K_i * integ


def leader_attraction(p_bar, p_leader, params: EnvParams):
    """K_La (p_bar_alpha - p_L), the leader's pull toward its followers' mean. (2,)."""
    return params.K_La * (p_bar - p_leader)


def leader_velocity_paper(error, integ, p_bar, p_leader, params: EnvParams):
    """The literal paper law, clipped to v_max: clip(K_p e + K_i int e + K_La (p_bar - p_L), v_max)."""
    return clip_norm(leader_pi(error, integ, params) + leader_attraction(p_bar, p_leader, params), params.v_max)


def leader_velocity_boid(error, integ, p_bar, p_leader, params: EnvParams):
    """DESIGN's variant: clip(K_p e + K_i int e, v_max) + K_La (p_bar - p_L) (cap before K_La)."""
    return clip_norm(leader_pi(error, integ, params), params.v_max) + leader_attraction(p_bar, p_leader, params)


def integrate_error(integ, error, dt, params: EnvParams):
    """int(e) += e dt; the boid rule adds anti-windup |K_i int(e)| <= v_max (the paper law has none)."""
    integ = integ + error * dt
    if params.leader_rule == "boid":
        limit = safe_div(params.v_max, params.K_i)
        integ = jnp.where(params.K_i > 0, clip_norm(integ, limit), integ)
    return integ


def goal_steering(v_leader, params: EnvParams):
    """u = v_L / |v_L| (2,) and the goal-torque scale min(|v_L| / v_max, 1) (DESIGN)."""
    return safe_unit(v_leader), jnp.minimum(safe_div(safe_norm(v_leader), params.v_max), 1.0)


# --------------------------------------------------------------------------- prober interaction
def interaction_force(x, y, p_p, r_p):
    """f_pi = 1[0 < d_ip <= r_p] (p_i - p_p) / ||p_i - p_p||^2 as (fx, fy), each (N,).

    paper eq. (force_model); acts on every agent, the leader included; 0 at d = 0.
    """
    rx, ry = x - p_p[0], y - p_p[1]
    d2 = rx * rx + ry * ry
    near = (d2 > _TINY) & (d2 <= r_p * r_p)
    inv = jnp.where(near, 1.0 / jnp.where(near, d2, 1.0), 0.0)
    return rx * inv, ry * inv


def count_interactions(x, y, p_p, r_p):
    """q^i[k] = 1 if ||p_p - p_i|| <= r_p else 0; paper eq. (counting). (N,) int32."""
    rx, ry = x - p_p[0], y - p_p[1]
    return (rx * rx + ry * ry <= r_p * r_p).astype(jnp.int32)


# --------------------------------------------------------------------------- integration
def swarm_substep(x, y, theta, p_p, integ, v_prober, goal, is_leader, params: EnvParams, dt):
    """One explicit-Euler substep of paper eq. (flock_dynamics) for the swarm and the prober.

    dp_i/dt = -dE/dp_i + v_max n_i + f_pi ; dtheta_i/dt = -dE/dtheta_i ;
    dp_p/dt = v_p - sum_i f_pi. x, y, theta: (N,); p_p, integ, v_prober (world frame), goal: (2,).
    Returns (x, y, theta, p_p, integ).
    """
    p_leader = leader_position(x, y, is_leader)
    p_bar = followers_mean(x, y, is_leader)
    error = goal - p_leader
    fx, fy = interaction_force(x, y, p_p, params.r_p)
    if params.leader_rule == "boid":
        v_leader = leader_velocity_boid(error, integ, p_bar, p_leader, params)
        u_goal, goal_scale = goal_steering(v_leader, params)
    else:
        v_leader = leader_velocity_paper(error, integ, p_bar, p_leader, params)
        u_goal, goal_scale = jnp.zeros(2, x.dtype), jnp.zeros((), x.dtype)
    gx, gy, gtheta = energy_gradients(x, y, theta, is_leader, u_goal, goal_scale, params)
    vx = -gx + params.v_max * jnp.cos(theta) + fx
    vy = -gy + params.v_max * jnp.sin(theta) + fy
    theta_dot = -gtheta
    if params.leader_rule == "paper":
        # the leader moves by its control law plus the interaction force; it faces its velocity
        vx = jnp.where(is_leader, v_leader[0] + fx, vx)
        vy = jnp.where(is_leader, v_leader[1] + fy, vy)
        moving = safe_norm(v_leader) > 0
        theta = jnp.where(is_leader & moving, jnp.arctan2(v_leader[1], v_leader[0]), theta)
        theta_dot = jnp.where(is_leader, 0.0, theta_dot)
    recoil = jnp.stack([jnp.sum(fx), jnp.sum(fy)])
    return (
        x + dt * vx,
        y + dt * vy,
        theta + dt * theta_dot,
        p_p + dt * (v_prober - recoil),
        integrate_error(integ, error, dt, params),
    )


def prober_heading(theta_p, displacement):
    """theta_p = atan2(dy_p, dx_p) of the prober's motion over the step; kept when it did not move."""
    moved = safe_norm(displacement) > 1e-6
    return jnp.where(moved, jnp.arctan2(displacement[1], displacement[0]), theta_p)


def integrate_policy_step(p, theta, p_p, theta_p, integ, v_local, goal, is_leader, params: EnvParams):
    """Advance one policy step dt by num_substeps Euler substeps (zero-order hold on the action).

    p: (N, 2); v_local: (2,) commanded prober velocity in its frame, rotated by the heading at
    the step's start. Returns (p, theta, p_p, theta_p, integ).
    """
    v_world = rotate(v_local, theta_p)
    h = params.dt / params.num_substeps

    def body(carry, _):
        return swarm_substep(*carry, v_world, goal, is_leader, params, h), None

    carry = (p[:, 0], p[:, 1], theta, p_p, integ)
    (x, y, theta_new, p_p_new, integ_new), _ = jax.lax.scan(body, carry, None, length=params.num_substeps)
    theta_p_new = prober_heading(theta_p, p_p_new - p_p)
    return jnp.stack([x, y], axis=-1), wrap_angle(theta_new), p_p_new, theta_p_new, integ_new
