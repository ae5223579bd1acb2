"""Environment throughput: jitted + vmapped JAX env steps/s against NumPy baselines.

    .venv/bin/python bench/env_throughput.py            # full run (a few minutes on 2 cores)
    .venv/bin/python bench/env_throughput.py --quick    # under ~2 minutes

Measures, at N = 15 (Set A, 4 substeps per step):
  * JAX: `step` (physics, reward, observation, auto-reset) vmapped over B envs and scanned over
    T steps in one jitted program, for B = 1, 64, 1024, 4096, plus its compile time; every output
    observation and reward is consumed so nothing is dead-code eliminated;
  * NumPy single env: a Python loop over tests/reference_numpy.py (one step + its observation);
  * NumPy batched: the same equations broadcast over a batch axis (no auto-reset);
  * where the time of one JAX step goes (physics / observation / reset) at B = 4096;
  * JAX throughput against N (6, 15, 19, 50) at B = 4096.
Ratios are against the NumPy single-env loop.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))

from isli.env import env as env_mod  # noqa: E402
from isli.env import make_params, observe, reset, step  # noqa: E402
from isli.env.dynamics import integrate_policy_step  # noqa: E402
from reference_numpy import RefState, ref_observation, ref_step  # noqa: E402


# ----------------------------------------------------------------------------------------- JAX
def jax_rollout_fn(params, batch: int, steps: int):
    """A jitted f(state, key) -> (state, checksum): `steps` vmapped auto-reset env steps."""
    base = (jnp.arange(batch)[:, None] * jnp.array([1, 5])) % 13
    vstep = jax.vmap(step, in_axes=(0, 0, 0, None))

    def body(carry, t):
        st, key, acc = carry
        key, k = jax.random.split(key)
        action = ((base + t) % 13).astype(jnp.int32)  # cheap, varied actions
        obs, st, r, done, _ = vstep(jax.random.split(k, batch), st, action, params)
        acc = acc + r.sum() + obs.nodes.sum() + obs.edges.sum() + obs.globals.sum() + done.sum()
        return (st, key, acc), None

    def run(st, key):
        (st, _, acc), _ = jax.lax.scan(body, (st, key, jnp.float32(0.0)), jnp.arange(steps))
        return st, acc

    return jax.jit(run)


def time_jax(params, batch: int, steps: int, repeats: int):
    """(steps/s, compile seconds) of `batch` envs x `steps` steps; best of `repeats` timed runs."""
    keys = jax.random.split(jax.random.PRNGKey(0), batch)
    _, st = jax.jit(jax.vmap(reset, in_axes=(0, None)))(keys, params)
    fn = jax_rollout_fn(params, batch, steps)
    t0 = time.perf_counter()
    compiled = fn.lower(st, jax.random.PRNGKey(1)).compile()
    compile_s = time.perf_counter() - t0
    st, acc = compiled(st, jax.random.PRNGKey(2))  # warm-up
    jax.block_until_ready(acc)
    best = np.inf
    for r in range(repeats):
        t0 = time.perf_counter()
        st, acc = compiled(st, jax.random.PRNGKey(3 + r))
        jax.block_until_ready(acc)
        best = min(best, time.perf_counter() - t0)
    assert np.isfinite(float(acc))
    return batch * steps / best, compile_s


def time_parts(params, batch: int, repeats: int):
    """Seconds per call of the pieces of one step, each jitted and vmapped over `batch` envs."""
    n = params.num_agents
    keys = jax.random.split(jax.random.PRNGKey(0), batch)
    _, st = jax.jit(jax.vmap(reset, in_axes=(0, None)))(keys, params)
    is_leader = jnp.arange(n)[None] == st.leader[:, None]
    v = jnp.zeros((batch, 2))
    act = jnp.full((batch, 2), 7, jnp.int32)
    parts = {
        "whole step (auto-reset)": (jax.vmap(lambda k, s, a: step(k, s, a, params)), (keys, st, act)),
        f"physics ({params.num_substeps} substeps)": (
            jax.vmap(lambda s, il, vv: integrate_policy_step(s.p, s.theta, s.p_p, s.theta_p, s.integ, vv, s.goal, il,
                                                             params)), (st, is_leader, v)),
        "observation (once)": (jax.vmap(lambda s: observe(s, params)), (st,)),
        "reset draw": (jax.vmap(lambda k: env_mod._reset_state(k, params)), (keys,)),
    }
    out = {}
    for name, (fn, args) in parts.items():
        f = jax.jit(fn)
        jax.block_until_ready(f(*args))
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            jax.block_until_ready(f(*args))
            best = min(best, time.perf_counter() - t0)
        out[name] = best
    return out


# ----------------------------------------------------------------------------------------- NumPy
def _ref_state(st):
    f64 = lambda x: np.asarray(x, np.float64)  # noqa: E731
    return RefState(p=f64(st.p), theta=f64(st.theta), p_p=f64(st.p_p), theta_p=float(st.theta_p), integ=f64(st.integ),
                    goal=f64(st.goal), leader=int(st.leader), q=np.asarray(st.q, np.int64), v_cmd=f64(st.v_cmd),
                    d_leader_prev=float(st.d_leader_prev), p_obs=f64(st.p), k=int(st.k))


def time_numpy_single(params, steps: int):
    """steps/s of a Python loop over the NumPy reference step plus its observation."""
    _, st = jax.jit(reset)(jax.random.PRNGKey(0), params)
    s = _ref_state(st)
    t0 = time.perf_counter()
    for t in range(steps):
        prev = s.p
        s, out = ref_step(s, np.array([t % 13, (5 * t) % 13]), params)
        ref_observation(s.p, prev, s.p_p, s.theta_p, s.q, params, float(params.dt))
    return steps / (time.perf_counter() - t0)


def numpy_batched_step(s: dict, action, prm):
    """One step of the same equations broadcast over a batch axis B (float32). s: dict of arrays."""
    f = lambda v: np.float32(v)  # noqa: E731
    p, th, pp, integ = s["p"].copy(), s["theta"].copy(), s["p_p"].copy(), s["integ"].copy()
    b, n, _ = p.shape
    lead = s["leader"]
    is_l = np.arange(n)[None] == lead[:, None]
    off = ~np.eye(n, dtype=bool)[None]
    h = f(prm.dt) / int(prm.num_substeps)
    v_cmd = (action.astype(np.float32) - 6) * f(prm.prober_v_max) / 6
    c, sn = np.cos(s["theta_p"]), np.sin(s["theta_p"])
    v_w = np.stack([c * v_cmd[:, 0] - sn * v_cmd[:, 1], sn * v_cmd[:, 0] + c * v_cmd[:, 1]], -1)
    alpha, v_max = f(prm.alpha), f(prm.v_max)
    bidx = np.arange(b)
    for _ in range(int(prm.num_substeps)):
        diff = p[:, :, None] - p[:, None]
        dist = np.sqrt((diff ** 2).sum(-1))
        z = np.clip(1 - dist / f(prm.d_sep), 0, None) * off
        coef = np.where(dist > 0, f(prm.w_sep) / f(prm.d_sep) * z ** (alpha - 1) / np.where(dist > 0, dist, 1), 0)
        force = (coef[..., None] * diff).sum(2)
        za = np.clip(1 - dist / f(prm.d_al), 0, None) * off
        dth = th[:, :, None] - th[:, None]
        g_th = (f(prm.w_al) * za ** alpha / alpha * 2 * (1 - np.cos(dth)) * np.sin(dth)).sum(2)
        head = np.stack([np.cos(th), np.sin(th)], -1)
        perp = np.stack([-np.sin(th), np.cos(th)], -1)
        nbr = off & (dist < f(prm.d_coh)) & ~is_l[:, None, :]
        toward = -(diff * nbr[..., None]).sum(2)
        p_l = p[bidx, lead]
        to_l = p_l[:, None] - p
        disp = (f(prm.w_F) * toward + f(prm.w_L) * to_l) / (f(prm.w_F) * nbr.sum(2) + f(prm.w_L))[..., None]
        dn = np.linalg.norm(disp, axis=-1, keepdims=True)
        u = np.where(dn > 0, disp / np.where(dn > 0, dn, 1), 0)
        un, up = (u * head).sum(-1), (u * perp).sum(-1)
        g_th += np.where(is_l, 0, -f(prm.w_coh) * (1 - un) * up)
        e = s["goal"] - p_l
        pi = f(prm.K_p) * e + f(prm.K_i) * integ
        pin = np.linalg.norm(pi, axis=-1, keepdims=True)
        pi = np.where(pin > v_max, pi * v_max / np.maximum(pin, 1e-12), pi)
        w_f = (~is_l).astype(np.float32)[..., None]
        v_l = pi + f(prm.K_La) * ((p * w_f).sum(1) / w_f.sum(1) - p_l)
        vn = np.linalg.norm(v_l, axis=-1, keepdims=True)
        u_l = np.where(vn > 0, v_l / np.maximum(vn, 1e-12), 0)
        scale = np.minimum(vn[:, 0] / v_max, 1)
        g_th[bidx, lead] += -f(prm.w_goal) * scale * (1 - (u_l * head[bidx, lead]).sum(-1)) * (u_l * perp[bidx, lead]).sum(-1)
        rel = p - pp[:, None]
        d_ip = np.linalg.norm(rel, axis=-1)
        near = (d_ip > 0) & (d_ip <= f(prm.r_p))
        fp = np.where(near[..., None], rel / np.where(near, d_ip ** 2, 1)[..., None], 0)
        pp = pp + h * (v_w - fp.sum(1))
        p = p + h * (force + v_max * head + fp)
        th = th - h * g_th
        integ = integ + h * e
        ni = np.linalg.norm(integ, axis=-1, keepdims=True)
        lim = v_max / f(prm.K_i)
        integ = np.where(ni > lim, integ * lim / np.maximum(ni, 1e-12), integ)
    th = (th + np.pi) % (2 * np.pi) - np.pi
    disp_p = pp - s["p_p"]
    moved = np.linalg.norm(disp_p, axis=-1) > 1e-6
    theta_p = np.where(moved, np.arctan2(disp_p[:, 1], disp_p[:, 0]), s["theta_p"])
    q = s["q"] + (np.linalg.norm(p - pp[:, None], axis=-1) <= f(prm.r_p))
    # reward
    tot = q.sum(1, keepdims=True)
    ratio = np.where(tot > 0, q / np.maximum(tot, 1), 1.0 / n)
    ex = np.exp(q - q.max(1, keepdims=True))
    mix = 0.5 * (ratio + ex / ex.sum(1, keepdims=True))
    d_l = np.linalg.norm(pp - p[bidx, lead], axis=-1)
    r = (2 * np.where(d_l <= s["d_prev"], 1, 0.25) * (n * mix[bidx, lead] - 1) - 0.05 * d_l
         - 0.05 * np.linalg.norm(v_cmd - s["v_cmd"], axis=-1))
    # observation: NRP, IO edges, graph-level features
    cq, sq = np.cos(-theta_p)[:, None], np.sin(-theta_p)[:, None]
    relp = p - pp[:, None]
    nodes = np.stack([cq * relp[..., 0] - sq * relp[..., 1], sq * relp[..., 0] + cq * relp[..., 1]], -1) / f(prm.nrp_scale)
    edges = np.ones((b, n + 1, n + 1), np.float32)
    edges[:, n, :n] = 0
    edges[:, :n, n] = 1 + q / np.maximum(tot, 1)
    vel = (p - s["p"]) / f(prm.dt)
    speed = np.linalg.norm(vel, axis=-1)
    cd = p.mean(1) - s["p"].mean(1)
    ucd = cd / np.maximum(np.linalg.norm(cd, axis=-1, keepdims=True), 1e-12)
    a = ((vel / np.maximum(speed, 1e-12)[..., None]) * ucd[:, None]).sum(-1)
    rr = p - s["p"].mean(1)[:, None]
    cross = rr[..., 0] * vel[..., 1] - rr[..., 1] * vel[..., 0]
    glob = np.stack([speed.mean(1), speed.var(1), np.arctan2(cd[:, 1], cd[:, 0]) / np.pi, np.linalg.norm(cd, axis=-1),
                     a.mean(1), a.var(1), cross.mean(1),
                     (cross / np.maximum(np.linalg.norm(rr, axis=-1) * speed, 1e-12)).mean(1)], -1)
    new = dict(p=p, theta=th, p_p=pp, theta_p=theta_p, integ=integ, goal=s["goal"], leader=lead, q=q, v_cmd=v_cmd,
               d_prev=d_l)
    return new, r, (nodes, edges, glob)


def time_numpy_batched(params, batch: int, steps: int):
    """steps/s of the batched NumPy step over `batch` envs."""
    keys = jax.random.split(jax.random.PRNGKey(0), batch)
    _, st = jax.jit(jax.vmap(reset, in_axes=(0, None)))(keys, params)
    s = dict(p=np.asarray(st.p), theta=np.asarray(st.theta), p_p=np.asarray(st.p_p), theta_p=np.asarray(st.theta_p),
             integ=np.asarray(st.integ), goal=np.asarray(st.goal), leader=np.asarray(st.leader), q=np.asarray(st.q),
             v_cmd=np.asarray(st.v_cmd), d_prev=np.asarray(st.d_leader_prev))
    base = (np.arange(batch)[:, None] * np.array([1, 5])) % 13
    t0 = time.perf_counter()
    for t in range(steps):
        s, r, _ = numpy_batched_step(s, (base + t) % 13, params)
    return batch * steps / (time.perf_counter() - t0)


# ----------------------------------------------------------------------------------------- main
def main():
    ap = argparse.ArgumentParser(description="iSLI env throughput")
    ap.add_argument("--quick", action="store_true", help="fewer steps and repeats (under ~2 minutes)")
    args = ap.parse_args()
    q = args.quick
    params = make_params()  # Set A, N = 15
    print(f"# iSLI env throughput  (jax {jax.__version__}, {jax.devices()[0].platform}, {os.cpu_count()} CPUs, "
          f"{platform.processor() or platform.machine()}; N = 15, {params.num_substeps} substeps/step)")
    t0 = time.perf_counter()
    np_single = time_numpy_single(params, 60 if q else 200)
    rows = [("NumPy, 1 env, Python loop", 1, np_single, None)]
    for b, steps in ((64, 5 if q else 10), (1024, 2 if q else 4)):
        rows.append((f"NumPy batched, B={b}", b, time_numpy_batched(params, b, steps), None))
    plan = {1: 200 if q else 1000, 64: 50 if q else 200, 1024: 10 if q else 30, 4096: 4 if q else 12}
    for b, steps in plan.items():
        sps, comp = time_jax(params, b, steps, 2 if q else 3)
        rows.append((f"JAX jit+vmap+scan, B={b}", b, sps, comp))
    print(f"\n{'config':32s} {'steps/s':>12s} {'vs NumPy loop':>14s} {'compile s':>10s}")
    for name, _, sps, comp in rows:
        print(f"{name:32s} {sps:12,.0f} {sps / np_single:13.1f}x {'' if comp is None else f'{comp:10.1f}'}")

    parts = time_parts(params, 4096, 2 if q else 3)
    whole = parts["whole step (auto-reset)"]
    print("\nwhere one step's time goes, B=4096 (each piece jitted alone; ms per batch step):")
    for name, sec in parts.items():
        print(f"  {name:28s} {sec * 1e3:8.1f} ms  ({sec / whole:5.0%} of the whole step)")

    print("\nJAX throughput against N at B=4096:")
    for n in (6, 15, 19, 50):
        steps = {6: 8, 15: 6, 19: 4, 50: 1}[n] if q else {6: 20, 15: 12, 19: 10, 50: 2}[n]
        sps, comp = time_jax(make_params({"num_agents": n}), 4096, steps, 1 if q else 2)
        print(f"  N={n:3d}: {sps:12,.0f} steps/s  (compile {comp:.1f} s)")
    print(f"\ntotal bench time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
