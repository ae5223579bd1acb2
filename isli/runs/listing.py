"""`python -m isli.runs`: the run index as a table, with filters and export."""
from __future__ import annotations

import sys

import pandas as pd

from isli.runs.record import STATUSES, run_index
from isli.runs.cli import OneLineParser

SHOWN = ["run_id", "job_type", "sweep", "arch", "experiment", "status", "env_steps", "final_return",
         "wall_time_s", "preset", "overrides"]


def filter_index(frame: pd.DataFrame, sweep: str | None, status: str | None, job_type: str | None) -> pd.DataFrame:
    if status is not None and status not in STATUSES:
        raise ValueError(f"--status {status!r} is unknown; allowed: {', '.join(STATUSES)}")
    if sweep is not None:
        frame = frame[frame["sweep"] == sweep]
    if status is not None:
        frame = frame[frame["status"] == status]
    if job_type is not None:
        frame = frame[frame["job_type"] == job_type]
    return frame


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog="python -m isli.runs", description=__doc__)
    parser.add_argument("--root", default="outputs", help="folder holding the run records (default: outputs)")
    parser.add_argument("--sweep", help="only runs of this sweep (e.g. grid_search, arch_comparison)")
    parser.add_argument("--status", help=f"only runs with this status ({', '.join(STATUSES)})")
    parser.add_argument("--job-type", choices=["train", "eval"], help="only training or only evaluation runs")
    parser.add_argument("--csv", help="also write the (filtered) index to this CSV file")
    parser.add_argument("--parquet", help="also write the (filtered) index to this parquet file")
    args = parser.parse_args(argv)
    try:
        frame = filter_index(run_index(args.root), args.sweep, args.status, args.job_type)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.csv:
        frame.to_csv(args.csv, index=False)
    if args.parquet:
        frame.to_parquet(args.parquet, index=False)
    if frame.empty:
        print(f"no runs under {args.root!r} match; train one with `make train`")
        return 0
    with pd.option_context("display.max_rows", 500, "display.width", 200, "display.max_colwidth", 48):
        print(frame[SHOWN].to_string(index=False))
    counts = frame["status"].value_counts().to_dict()
    print("\n" + ", ".join(f"{n} {s}" for s, n in counts.items()))
    return 0


def entry() -> None:
    """`python -m isli.runs` (isli/runs/__main__.py)."""
    sys.exit(main())
