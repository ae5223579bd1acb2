"""Where does the trained actor part from the teacher it imitates? Agreement by distance to the leader.

The default recipe trains the actor with a cross-entropy to an oracle's action (ppo.imitation_coef,
ppo.imitation_teacher; the oracle reads the true leader). This rolls the trained actor out on its argmax
action in the run's env (100 s episodes) and, at every step, asks the teacher what it would do from the same
state (isli.train.privileged.teacher_action). Per band of prober-leader distance it prints the share of steps,
how often the actor's action equals the teacher's on both axes, the mean gap between the two velocities, the
policy's probability of the teacher's action (the imitation loss is its negative log) and the share of steps in
contact with anyone and with the leader (within r_p).

    .venv/bin/python bench/imitation_gap.py [--run trained/paper_law/runs/tgr-3b1da70046] [--envs 16] [--n 15]
        [--checkpoint last]
"""
from __future__ import annotations

import argparse
import os
import platform

import jax
import jax.numpy as jnp
import numpy as np

from isli import env as isli_env
from isli.env.geometry import safe_norm
from isli.env.env import action_to_velocity
from isli.evaluate.source import load_source
from isli.runs.record import RunRecord
from isli.train.policy import log_prob_of
from isli.train.privileged import leader_offset, teacher_action

BANDS_M = ((0.0, 0.15), (0.15, 0.3), (0.3, 1.0), (1.0, 3.0), (3.0, float("inf")))  # 0.15 m: set C's r_p


def rollout(source, num_agents: int, envs: int, steps: int, seed: int):
    """Per step (K, B): the distance to the leader, actor = teacher on both axes, the velocity gap (m/s), the log
    probability of the teacher's action, contact with anyone, contact with the leader; and alive (K, B)."""
    cfg = dict(source.container["env"], num_agents=num_agents, max_steps=steps)
    params_env = isli_env.make_params(cfg)
    teacher_name = source.container["ppo"]["imitation_teacher"]
    net = source.net
    params = jax.tree_util.tree_map(lambda x: x[0], source.params)  # the first trained seed
    obs, state = jax.vmap(isli_env.reset, in_axes=(0, None))(jax.random.split(jax.random.PRNGKey(seed), envs),
                                                              params_env)

    def body(c, key):
        carry, obs, state, reset = c
        seq = jax.tree_util.tree_map(lambda x: x[None], obs)
        carry, (logits, _) = net.apply(params, carry, seq, reset[None])
        logits = logits[0]
        action = jnp.argmax(logits, axis=-1).astype(jnp.int32)
        offset = jax.vmap(leader_offset)(state)
        teacher = jax.vmap(teacher_action, in_axes=(None, None, 0, 0))(params_env, teacher_name, offset, obs)
        gap = safe_norm(action_to_velocity(action, params_env.prober_v_max)
                        - action_to_velocity(teacher, params_env.prober_v_max))
        dist = jnp.linalg.norm(offset, axis=-1)
        near = safe_norm(state.p - state.p_p[:, None, :]) <= params_env.r_p  # (B, N)
        touching, on_leader = near.any(-1), near[jnp.arange(envs), state.leader]
        out = (dist, jnp.all(action == teacher, -1), gap, log_prob_of(logits, teacher), touching, on_leader)
        obs, state, _, done, _ = jax.vmap(isli_env.step_env, in_axes=(0, 0, 0, None))(
            jax.random.split(key, envs), state, action, params_env)
        return (carry, obs, state, jnp.zeros_like(reset)), (out, done)

    first = (net.initialize_carry(envs), obs, state, jnp.ones((envs,), bool))
    keys = jax.random.split(jax.random.PRNGKey(seed + 1), steps)
    _, (out, done) = jax.jit(lambda c, k: jax.lax.scan(body, c, k))(first, keys)
    done = np.array(done)
    done[-1] = True
    alive = np.arange(steps)[:, None] <= np.argmax(done, 0)[None, :]
    return [np.asarray(x) for x in out], alive


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", default="trained/paper_law/runs/tgr-3b1da70046")
    parser.add_argument("--envs", type=int, default=16)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--n", type=int, nargs="+", default=[15])
    parser.add_argument("--checkpoint", default="last", help="eval.checkpoint's forms: last, an update, a criterion")
    args = parser.parse_args()
    source = load_source(RunRecord(args.run), checkpoint=args.checkpoint)
    print(f"# {platform.processor() or platform.machine()}, load {os.getloadavg()[0]:.2f}; run {source.run_id} "
          f"(seed 0, checkpoint {args.checkpoint}); teacher {source.container['ppo']['imitation_teacher']}; "
          f"{args.envs} episodes of {args.steps} steps per N; the actor on its argmax action")
    print("| N | prober-leader distance m | share of steps | actor = teacher | velocity gap m/s | "
          "p(teacher's action) | in contact | with the leader |")
    print("|---|---|---|---|---|---|---|---|")
    for n in args.n:
        (dist, same, gap, logp, touching, on_leader), alive = rollout(source, n, args.envs, args.steps, seed=7)
        for lo, hi in BANDS_M:
            m = alive & (dist >= lo) & (dist < hi)
            if m.sum() == 0:
                continue
            print(f"| {n} | {lo}-{hi} | {m.sum() / alive.sum():.1%} | {same[m].mean():.1%} | {gap[m].mean():.3f} | "
                  f"{np.exp(logp[m]).mean():.3f} | {touching[m].mean():.1%} | {on_leader[m].mean():.1%} |")


if __name__ == "__main__":
    main()
