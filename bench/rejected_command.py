"""How long a rejected command line takes, against the floors it cannot beat: wall seconds side by side in one run.

    .venv/bin/python bench/rejected_command.py [--repeats 5]

Each round times, alternately (so all see the same load): a bare interpreter, `import hydra` (the composer every
command needs), `import jax.numpy` (what a rejected command paid before its checks ran without JAX), and the
rejected commands themselves (`python -m isli.train +arch=ds ppo.num_minibatches=3`, `env.v_max=0`, and
`python -m isli.evaluate run=... eval.v_max=[0]`). Each must exit 2 in one line. The medians and their ratio to
`import jax.numpy` are the figures.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from machine import machine  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASES = {
    "python -c pass": ["-c", "pass"],
    "import hydra": ["-c", "import hydra"],
    "import jax.numpy": ["-c", "import jax.numpy"],
    "isli.train ppo.num_minibatches=3": ["-m", "isli.train", "+arch=ds", "ppo.num_minibatches=3"],
    "isli.train env.v_max=0": ["-m", "isli.train", "+arch=ds", "env.v_max=0"],
    "isli.evaluate eval.v_max=[0]": ["-m", "isli.evaluate", f"run={ROOT}/trained/runs/tgr-a81e9c31f3", "eval.v_max=[0]"],
}


def wall_time(args: list[str], cwd: str) -> float:
    env = dict(os.environ, JAX_PLATFORMS="cpu", PYTHONPATH=ROOT)
    start = time.perf_counter()
    done = subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True)
    took = time.perf_counter() - start
    if args[0] == "-m" and (done.returncode != 2 or len(done.stderr.strip().splitlines()) != 1):
        raise SystemExit(f"{' '.join(args)}: expected exit 2 and one line, got {done.returncode}: {done.stderr!r}")
    return took


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    repeats = parser.parse_args().repeats
    times = {name: [] for name in CASES}
    with tempfile.TemporaryDirectory() as cwd:
        for _ in range(repeats):
            for name, args in CASES.items():
                times[name].append(wall_time(args, cwd))
    floor = statistics.median(times["import jax.numpy"])
    print(f"# {machine()}")
    print(f"| what | median s ({repeats} runs) | / import jax.numpy |")
    print("|---|---|---|")
    for name, values in times.items():
        median = statistics.median(values)
        print(f"| {name} | {median:.2f} | {median / floor:.2f} |")


if __name__ == "__main__":
    main()
