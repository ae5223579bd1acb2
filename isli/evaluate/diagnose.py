"""What each env setting lets a prober find: the identifiability table (isli.evaluate.identifiability).

    python -m isli.evaluate.diagnose [--episodes 64] [--out results/identifiability.csv] [--quick]
                                     [--settings C,A] [--cases 19:0.5:0.3,...] [--env KEY=VALUE ...]

Rows: contact model (set C = the default env, set A = the paper's 1/d push) x N x v_max x the
prober's top speed. Columns: oracle contact / leader share / argmax-q accuracy (pursuit and
station-keeping), the motion chaser's, the push-response effect size, and the passive motion
classifier's accuracy, beside chance. Every row uses the env's full episodes (env.max_steps).
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import pandas as pd

from isli import env as isli_env
from isli.evaluate.identifiability import Probe, identifiability_row
from isli.evaluate.schema import env_overlay
from isli.runs.cli import OneLineParser

SETTINGS = {"C": {}, "A": env_overlay("isli_set_a")}
"""Contact models: set C (the default env) and set A (docs/design.md, the paper's unbounded push)."""

# (N, v_max, prober_v_max): the paper's training point and its N = 6 and N = 19 tests, then v = 0.5
# with the paper's 0.3 m/s prober and with a 0.6 m/s one (docs/design.md: the flock outruns 0.3 m/s)
CASES = ((6, 0.3, 0.3), (15, 0.3, 0.3), (19, 0.3, 0.3), (19, 0.5, 0.3), (19, 0.5, 0.6))
QUICK_CASES = ((19, 0.3, 0.3),)
ENV_COLUMNS = ("leader_rule", "goal_tol")  # --env overrides a row names in its own columns


def parse_cases(text: str, parser) -> tuple:
    """'19:0.5:0.3,15:0.3:0.3' -> ((19, 0.5, 0.3), (15, 0.3, 0.3)): N, v_max, prober_v_max per case."""
    try:
        cases = tuple((int(n), float(v), float(pv)) for n, v, pv in (c.split(":") for c in text.split(",")))
    except ValueError:
        parser.error(f"--cases {text!r}: each case must be N:v_max:prober_v_max, e.g. 19:0.5:0.3")
    return cases


def parse_env(items: list[str], parser) -> dict:
    """['leader_rule=paper', 'goal_tol=1'] -> {'leader_rule': 'paper', 'goal_tol': 1.0}; validated by make_params."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            parser.error(f"--env {item!r}: must be KEY=VALUE, e.g. leader_rule=paper")
        try:
            out[key] = int(value) if value.lstrip("-").isdigit() else float(value)
        except ValueError:
            out[key] = value
    try:
        isli_env.make_params(out)
    except ValueError as err:
        parser.error(f"--env: {err}")
    return out


def table(episodes: int, cases=CASES, log=print, env: dict | None = None, settings=tuple(SETTINGS)) -> pd.DataFrame:
    """The identifiability table, one row per (setting, case); env: overrides for every row."""
    rows = []
    for setting in settings:
        contact = SETTINGS[setting]
        for n, v, prober_v in cases:
            params = isli_env.make_params({"num_agents": n, "prober_v_max": prober_v, **contact, **(env or {})})
            t0 = time.perf_counter()
            row = {"setting": setting, **{k: v for k, v in (env or {}).items() if k in ENV_COLUMNS},
                   "num_agents": n, "v_max": v, "prober_v_max": prober_v,
                   "r_p": float(params.r_p), "push_cap": float(params.push_cap), "episodes": episodes,
                   "episode_s": float(params.max_steps * params.dt),
                   **identifiability_row(params, v, Probe(episodes=episodes))}
            rows.append(row)
            log(" ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items())
                + f"  ({time.perf_counter() - t0:.0f} s)")
    return pd.DataFrame(rows)


def unwritable_file(path: Path) -> str | None:
    """Why `path` cannot be written as a file, or None: a folder there, or a file (or unwritable folder) above."""
    if path.is_dir():
        return "is a folder"
    existing = next(p for p in path.absolute().parents if p.exists())
    if not existing.is_dir():
        return f"{existing} is a file, not a folder"
    if not os.access(existing, os.W_OK | os.X_OK):
        return f"{existing} cannot be written"
    return None


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog="python -m isli.evaluate.diagnose", description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=64, help="episodes per prober and row (default 64)")
    parser.add_argument("--out", default="results/identifiability.csv", help="the CSV to write")
    parser.add_argument("--quick", action="store_true", help="only N = 19, v_max = 0.3 (both settings)")
    parser.add_argument("--settings", default=",".join(SETTINGS),
                        help=f"contact models, comma-separated, of {', '.join(SETTINGS)} (default all)")
    parser.add_argument("--cases", default=None, help="N:v_max:prober_v_max, comma-separated (default: the five "
                        "cases of the module docstring)")
    parser.add_argument("--env", action="append", default=[], metavar="KEY=VALUE",
                        help="an env override for every row, e.g. --env leader_rule=paper (repeatable)")
    args = parser.parse_args(argv)
    settings = tuple(s for s in args.settings.split(",") if s)
    unknown = [s for s in settings if s not in SETTINGS]
    if unknown or not settings:
        parser.error(f"--settings {args.settings!r}: allowed are {', '.join(SETTINGS)}")
    cases = parse_cases(args.cases, parser) if args.cases else (QUICK_CASES if args.quick else CASES)
    env = parse_env(args.env, parser)
    if args.episodes < 2:
        parser.error(f"--episodes must be >= 2 (the passive classifier trains on half), got {args.episodes}")
    out = Path(args.out)
    problem = unwritable_file(out)
    if problem:  # checked before minutes of rollouts, not after
        parser.error(f"--out {out}: {problem}")
    frame = table(args.episodes, cases, env=env, settings=settings)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    frame.to_csv(tmp, index=False)
    tmp.replace(out)  # a table cut short never stands in for the last good one
    print(f"[diagnose] wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
