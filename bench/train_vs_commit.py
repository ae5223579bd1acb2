"""PPO steps/s of this tree against an earlier commit's, measured side by side in one run.

    .venv/bin/python bench/train_vs_commit.py [--commit ec7aa99] [--rounds 3] [--updates 3]

The earlier commit is checked out in a temporary git worktree (removed at the end, whatever happens). Each
(tree, workload) pair runs in a child process on that tree's own code and configs, with the same
virtualenv; the children run one at a time and in alternating order for `--rounds` rounds, so both trees
see the same load, and the best chunk of each pair is kept: on the shared 2-core host one child's figure
moved by up to 40% between rounds (this tree at N = 6: 3.9k, 4.7k and 5.5k steps/s). Workloads:
  - each tree's own default training preset (what `make train` trains: the training-speed issue's measure);
  - equal work, N = 6 with 20 s episodes (the old default) and N = 15 with 100 s episodes (the new one).
Prints steps/s per pair and the ratio new / old per workload, the machine and its load before and after.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OLD_N15 = ["+arch=tgr", "env.num_agents=15", "env.max_steps=2000"]
WORKLOADS = {  # name -> (overrides on the old tree, overrides on this tree)
    "default training preset": (["+arch=tgr"], ["+arch=tgr"]),
    "N = 6, 20 s episodes": (["+arch=tgr"], ["+arch=tgr", "preset=cpu_n6"]),
    "N = 15, 100 s episodes": (OLD_N15, ["+arch=tgr"]),
}


def child(tree: str, updates: int, repeats: int, overrides: list[str]) -> None:
    """Runs inside the child: compile, then time `repeats` chunks of `updates` updates on `tree`'s code."""
    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    sys.path.insert(0, tree)
    from hydra import compose, initialize_config_dir

    import isli
    try:
        from isli.train.ppo import make_train
        from isli.train.setup import seed_keys
    except ImportError:  # the layout before the package move
        from isli.ppo import make_train, seed_keys
    from isli.config import register_configs

    assert Path(isli.__file__).resolve().is_relative_to(Path(tree).resolve()), isli.__file__
    register_configs()
    with initialize_config_dir(config_dir=str(Path(tree) / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=["logger=none", *overrides])
    from ppo_timing import time_chunks  # bench/, this script's folder

    try:  # the typed config that make_setup takes; a tree that predates it takes the composed DictConfig
        from isli.config import to_container, typed

        cfg = typed(to_container(cfg))
    except ImportError:
        pass
    _, init, chunk = make_train(cfg)
    compile_s, best = time_chunks(init, chunk, seed_keys(0, cfg.num_seeds), updates, repeats)
    steps = cfg.num_seeds * cfg.ppo.num_envs * cfg.ppo.num_steps * updates
    print(json.dumps({"steps_per_s": steps / best, "compile_s": compile_s, "N": int(cfg.env.num_agents),
                      "max_steps": int(cfg.env.max_steps)}))


def run_child(tree: Path, updates: int, repeats: int, overrides: list[str]) -> dict:
    cmd = [sys.executable, __file__, "--child", str(tree), "--updates", str(updates), "--repeats", str(repeats),
           "--", *overrides]
    out = subprocess.run(cmd, cwd=tree, capture_output=True, text=True)  # the child puts `tree` first on sys.path
    if out.returncode != 0:
        raise SystemExit(f"child on {tree} with {overrides} failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--commit", default="ec7aa99", help="the earlier commit (default: the issue's baseline)")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds over the pairs")
    ap.add_argument("--updates", type=int, default=3, help="PPO updates per timed chunk")
    ap.add_argument("--repeats", type=int, default=2, help="timed chunks per child (best wins)")
    ap.add_argument("--only", default="", help="run only the workloads whose name contains this text")
    ap.add_argument("--child", metavar="TREE", help=argparse.SUPPRESS)
    ap.add_argument("overrides", nargs="*", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        return child(args.child, args.updates, args.repeats, args.overrides)
    from machine import machine  # bench/ is this script's folder

    workloads = {name: sides for name, sides in WORKLOADS.items() if args.only in name}
    if not workloads:
        raise SystemExit(f"--only {args.only!r} matches no workload; allowed: {', '.join(WORKLOADS)}")

    print(f"machine (start): {machine()}")
    with tempfile.TemporaryDirectory(prefix="isli-baseline-") as tmp:
        old = Path(tmp) / args.commit
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "--quiet", str(old), args.commit],
                       check=True)
        try:
            best: dict[tuple[str, str], dict] = {}
            for r in range(args.rounds):
                measured: dict[tuple[str, tuple[str, ...]], dict] = {}  # the old default is two workloads' row
                for name, (old_over, new_over) in workloads.items():
                    pairs = [("old", old, old_over), ("new", ROOT, new_over)]
                    for side, tree, over in (pairs if r % 2 == 0 else pairs[::-1]):
                        if (side, tuple(over)) not in measured:
                            measured[(side, tuple(over))] = run_child(tree, args.updates, args.repeats, over)
                        res = measured[(side, tuple(over))]
                        key = (name, side)
                        if key not in best or res["steps_per_s"] > best[key]["steps_per_s"]:
                            best[key] = res
                        print(f"  round {r + 1} {side} {name}: {res['steps_per_s']:,.0f} steps/s", flush=True)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old)], check=False)
            subprocess.run(["git", "-C", str(ROOT), "worktree", "prune"], check=False)
    print(f"machine (end): {machine()}")
    print(f"| workload | {args.commit}: N, steps/s | this tree: N, steps/s | this / {args.commit} |")
    print("|---|---|---|---|")
    for name in workloads:
        o, n = best[(name, "old")], best[(name, "new")]
        print(f"| {name} | {o['N']} ({o['max_steps']} steps), {o['steps_per_s']:,.0f} | "
              f"{n['N']} ({n['max_steps']} steps), {n['steps_per_s']:,.0f} | "
              f"{n['steps_per_s'] / o['steps_per_s']:.2f}x |")


if __name__ == "__main__":
    main()
