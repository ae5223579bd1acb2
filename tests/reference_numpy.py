"""An independent NumPy (float64) implementation of one iSLI env step, written from the equations.

It does not import or call the JAX code: forces are the hand-derived negative gradients of the
energies, pairs are (N, N) broadcasts, headings are integrated as angles. Used by
tests/test_env_reference.py to check the JAX step and by bench/env_throughput.py as the NumPy
baseline. Shapes: p (N, 2), theta (N,), p_p (2,); `params` is any object with EnvParams' fields.

Conventions (the same as the paper equations the JAX code cites):
  E_align = sum_{i<j} w_al/alpha (1 - d_ij/d_al)^alpha (1 - cos(theta_i - theta_j))^2
  E_sep   = sum_{i<j} w_sep/alpha (1 - d_ij/d_sep)^alpha
  E_coh   = sum_{i != L} 0.5 w_coh (1 - u_i . n_i)^2,  u_i = Delta p_i / |Delta p_i|, toward the group
  boid leader: 0.5 w_goal s (1 - u_L . n_L)^2, u_L = v_L/|v_L|, s = min(|v_L|/v_max, 1)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class RefState:
    """The physical state one step needs (float64 arrays)."""

    p: np.ndarray
    theta: np.ndarray
    p_p: np.ndarray
    theta_p: float
    integ: np.ndarray
    goal: np.ndarray
    leader: int
    q: np.ndarray
    v_cmd: np.ndarray
    d_leader_prev: float
    p_obs: np.ndarray
    k: int


def _f(x):
    return float(np.asarray(x))


def action_velocity(action, prober_v_max):
    """(a - 6) * prober_v_max / 6 per axis."""
    return (np.asarray(action, np.float64) - 6.0) * prober_v_max / 6.0


def swarm_derivatives(p, theta, p_p, integ, goal, leader, prm, rule="boid"):
    """(dp/dt (N, 2), dtheta/dt (N,), f (N, 2), d(integ)/dt (2,)) at one instant."""
    n = len(theta)
    w_al, w_sep, w_coh, w_l, w_f = (_f(prm.w_al), _f(prm.w_sep), _f(prm.w_coh), _f(prm.w_L), _f(prm.w_F))
    d_al, d_sep, d_coh, alpha, v_max = _f(prm.d_al), _f(prm.d_sep), _f(prm.d_coh), _f(prm.alpha), _f(prm.v_max)
    diff = p[:, None, :] - p[None, :, :]  # p_i - p_j
    dist = np.sqrt((diff ** 2).sum(-1))
    off = ~np.eye(n, dtype=bool)
    dtheta = theta[:, None] - theta[None, :]

    # separation: -dE/dp_i = sum_j (w_sep/d_sep) z^(alpha-1) (p_i - p_j)/d_ij, z = 1 - d/d_sep > 0
    z = 1.0 - dist / d_sep
    act = off & (z > 0) & (dist > 0)
    coef = np.where(act, (w_sep / d_sep) * np.where(act, z, 1.0) ** (alpha - 1.0) / np.where(act, dist, 1.0), 0.0)
    force_sep = (coef[:, :, None] * diff).sum(1)

    # alignment: dE/dtheta_i = sum_j w_al/alpha z^alpha 2 (1 - cos dth) sin dth, z = 1 - d/d_al > 0
    za = 1.0 - dist / d_al
    acta = off & (za > 0)
    well = np.where(acta, np.where(acta, za, 1.0) ** alpha / alpha, 0.0)
    grad_theta = (w_al * well * 2.0 * (1.0 - np.cos(dtheta)) * np.sin(dtheta)).sum(1)

    # cohesion target toward followers within d_coh and the leader
    heading = np.stack([np.cos(theta), np.sin(theta)], -1)
    normal = np.stack([-np.sin(theta), np.cos(theta)], -1)
    is_f = np.arange(n) != leader
    nbr = off & (dist < d_coh) & is_f[None, :]
    toward = -(diff * nbr[:, :, None]).sum(1)  # sum_j (p_j - p_i)
    to_leader = p[leader][None, :] - p
    disp = (w_f * toward + w_l * to_leader) / (w_f * nbr.sum(1) + w_l)[:, None]
    dn = np.linalg.norm(disp, axis=1)
    u = np.where(dn[:, None] > 0, disp / np.where(dn > 0, dn, 1.0)[:, None], 0.0)
    u_n = (u * heading).sum(1)
    u_perp = (u * normal).sum(1)
    grad_coh = -w_coh * (1.0 - u_n) * u_perp
    grad_theta = grad_theta + np.where(is_f, grad_coh, 0.0)

    # leader controller
    e = goal - p[leader]
    pi = _f(prm.K_p) * e + _f(prm.K_i) * integ
    pull = _f(prm.K_La) * (p[is_f].mean(0) - p[leader])

    def clip(v, m):
        nv = np.linalg.norm(v)
        return v * (m / nv) if nv > m else v

    # interaction force
    rel = p - p_p[None, :]
    d_ip = np.linalg.norm(rel, axis=1)
    near = (d_ip > 0) & (d_ip <= _f(prm.r_p))
    f = np.where(near[:, None], rel / np.where(near, d_ip ** 2, 1.0)[:, None], 0.0)
    cap = _f(prm.push_cap) * v_max  # inf: the paper's push
    f = np.array([clip(fi, cap) for fi in f])

    vel = force_sep + v_max * heading + f
    if rule == "boid":
        v_l = clip(pi, v_max) + pull
        s = min(np.linalg.norm(v_l) / v_max, 1.0) if v_max > 0 else 0.0
        nv = np.linalg.norm(v_l)
        u_l = v_l / nv if nv > 0 else np.zeros(2)
        gl = -_f(prm.w_goal) * s * (1.0 - u_l @ heading[leader]) * (u_l @ normal[leader])
        grad_theta[leader] += gl
        theta_dot = -grad_theta
    else:
        v_l = clip(pi + pull, v_max)
        vel[leader] = v_l + f[leader]
        theta_dot = -grad_theta
        theta_dot[leader] = 0.0
    return vel, theta_dot, f, e, v_l


def ref_step(s: RefState, action, prm, rule="boid"):
    """One policy step (num_substeps Euler substeps) plus counting, reward and termination flags.

    Returns (new RefState, reward dict with r_mli, r_ld, r_as, reward, terminated, truncated).
    """
    n_sub = int(prm.num_substeps)
    h = _f(prm.dt) / n_sub
    v_cmd = action_velocity(action, _f(prm.prober_v_max))
    c, sn = np.cos(s.theta_p), np.sin(s.theta_p)
    v_world = np.array([c * v_cmd[0] - sn * v_cmd[1], sn * v_cmd[0] + c * v_cmd[1]])
    p, theta, p_p, integ = s.p.copy(), s.theta.copy(), s.p_p.copy(), s.integ.copy()
    for _ in range(n_sub):
        vel, theta_dot, f, e, v_l = swarm_derivatives(p, theta, p_p, integ, s.goal, s.leader, prm, rule)
        if rule == "paper":
            if np.linalg.norm(v_l) > 0:
                theta[s.leader] = np.arctan2(v_l[1], v_l[0])
        cap = _f(prm.push_cap) * _f(prm.v_max)  # the recoil is capped like each push
        recoil = f.sum(0)
        p_p = p_p + h * (v_world - (recoil * (cap / np.linalg.norm(recoil)) if np.linalg.norm(recoil) > cap else recoil))
        p = p + h * vel
        theta = theta + h * theta_dot
        integ = integ + h * e
        if rule == "boid" and _f(prm.K_i) > 0:  # anti-windup |K_i int e| <= v_max
            lim = _f(prm.v_max) / _f(prm.K_i)
            ni = np.linalg.norm(integ)
            if ni > lim:
                integ = integ * lim / ni
    theta = (theta + np.pi) % (2 * np.pi) - np.pi
    disp = p_p - s.p_p
    theta_p = np.arctan2(disp[1], disp[0]) if np.linalg.norm(disp) > 1e-6 else s.theta_p
    q = s.q + (np.linalg.norm(p - p_p, axis=1) <= _f(prm.r_p)).astype(np.int64)
    k = s.k + 1

    # reward (everyone visible): R, S, Q, r_MLI, r_LD, r_AS
    n = len(q)
    total = q.sum()
    ratio = q / total if total > 0 else np.full(n, 1.0 / n)
    ex = np.exp(q - q.max())
    soft = ex / ex.sum()
    mix = 0.5 * (ratio + soft)
    d_leader = np.linalg.norm(p_p - p[s.leader])
    mask = 1.0 if d_leader <= s.d_leader_prev else _f(prm.mask_factor)
    r_mli = mask * (n * mix[s.leader] - 1.0)
    r_ld = d_leader
    r_as = np.linalg.norm(s.v_cmd - v_cmd)
    reward = _f(prm.w_mli) * r_mli - _f(prm.w_ld) * r_ld - _f(prm.w_as) * r_as
    centroid = p.mean(0)
    terminated = (np.linalg.norm(p_p - centroid) > _f(prm.term_dist)) or (
        _f(prm.goal_tol) > 0 and np.linalg.norm(centroid - s.goal) <= _f(prm.goal_tol)
    )
    truncated = (k >= int(prm.max_steps)) and not terminated
    new = RefState(p, theta, p_p, theta_p, integ, s.goal, s.leader, q, v_cmd, d_leader, p.copy(), k)
    out = dict(r_mli=r_mli, r_ld=r_ld, r_as=r_as, reward=reward, terminated=terminated, truncated=truncated)
    return new, out


def ref_observation(p, p_prev, p_p, theta_p, q, prm, dt):
    """(nodes (N+1, 2), edges (N+1, N+1), globals (8,)) with every agent visible."""
    n = len(q)
    c, s = np.cos(-theta_p), np.sin(-theta_p)
    rel = p - p_p
    local = np.stack([c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1]], -1) / _f(prm.nrp_scale)
    nodes = np.vstack([local, np.zeros((1, 2))])
    edges = np.zeros((n + 1, n + 1))
    edges[:n, :n] = 1.0
    edges[n, n] = 1.0
    edges[:n, n] = 1.0 + (q / q.sum() if q.sum() > 0 else 0.0)
    vel = (p - p_prev) / dt
    speed = np.linalg.norm(vel, axis=1)
    c_prev, c_now = p_prev.mean(0), p.mean(0)
    cd = c_now - c_prev
    cdn = np.linalg.norm(cd)
    cd_local = np.array([c * cd[0] - s * cd[1], s * cd[0] + c * cd[1]])
    direction = np.arctan2(cd_local[1], cd_local[0]) / np.pi if cdn > 0 else 0.0
    unit_v = np.where(speed[:, None] > 0, vel / np.where(speed > 0, speed, 1)[:, None], 0.0)
    unit_c = cd / cdn if cdn > 0 else np.zeros(2)
    a = unit_v @ unit_c
    r = p - c_prev
    cross = r[:, 0] * vel[:, 1] - r[:, 1] * vel[:, 0]
    rn = np.linalg.norm(r, axis=1)
    unit_r = np.where(rn[:, None] > 0, r / np.where(rn > 0, rn, 1)[:, None], 0.0)
    tang = unit_r[:, 0] * unit_v[:, 1] - unit_r[:, 1] * unit_v[:, 0]
    glob = np.array([speed.mean(), speed.var(), direction, cdn / dt, a.mean(), a.var(), cross.mean(), tang.mean()])
    return nodes, edges, glob
