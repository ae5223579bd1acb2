"""Swarm physics: flocking energy, leader controller, prober interaction force, Euler integration.

Shapes: N agents. Positions enter the hot path as separate x, y components (N,) and pairwise
terms as (N, N) arrays: XLA on CPU vectorises these far better than (N, N, 2) arrays.
The swarm's forces are -grad E from one `jax.grad` of the summed energy per substep;
stop-gradients make cohesion and alignment turn the agents without pushing them.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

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


def pairwise(x, y):
    """dx[i, j] = x_i - x_j, dy[i, j] = y_i - y_j and the zero-guarded distance d_ij, all (N, N)."""
    dx = x[:, None] - x[None, :]
    dy = y[:, None] - y[None, :]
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


def cohesion_displacement(dx, dy, dist, is_leader, params: EnvParams):
    """Each agent's cohesion target Delta p_i as (tx, ty), each (N,), pointing TOWARD the group.

    paper eq. (com_disp) with the sign of DESIGN.md ("Cohesion's sign"):
    Delta p_i = (w_F sum_{j in N_i} (p_j - p_i) + w_L (p_L - p_i)) / (w_F |N_i| + w_L),
    N_i = the followers j != i with d_ij < d_coh; the leader enters only through its w_L term.
    dx[i, j] = x_i - x_j, dy, dist: (N, N); is_leader: (N,) bool.
    """
    n = dist.shape[-1]
    nbr = (dist < params.d_coh) & ~jnp.eye(n, dtype=bool) & ~is_leader[None, :]
    lead = is_leader[None, :]
    sum_x = -jnp.sum(jnp.where(nbr, dx, 0.0), axis=-1)  # sum_j (x_j - x_i)
    sum_y = -jnp.sum(jnp.where(nbr, dy, 0.0), axis=-1)
    lead_x = -jnp.sum(jnp.where(lead, dx, 0.0), axis=-1)  # x_L - x_i
    lead_y = -jnp.sum(jnp.where(lead, dy, 0.0), axis=-1)
    count = params.w_F * jnp.sum(nbr, axis=-1) + params.w_L
    inv = safe_div(1.0, count)
    return (params.w_F * sum_x + params.w_L * lead_x) * inv, (params.w_F * sum_y + params.w_L * lead_y) * inv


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
    n = x.shape[-1]
    off = ~jnp.eye(n, dtype=bool)
    dx, dy, dist = pairwise(x, y)
    dist_sg = jax.lax.stop_gradient(dist)
    c, s = jnp.cos(theta), jnp.sin(theta)
    n_dot = c[:, None] * c[None, :] + s[:, None] * s[None, :]
    e_align = 0.5 * jnp.sum(jnp.where(off, align_pair_energy(dist_sg, n_dot, params), 0.0))
    e_sep = 0.5 * jnp.sum(jnp.where(off, separate_pair_energy(dist, params), 0.0))
    tx, ty = jax.lax.stop_gradient(cohesion_displacement(dx, dy, dist, is_leader, params))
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
