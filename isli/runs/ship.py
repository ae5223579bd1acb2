"""`python -m isli.runs.ship RECORD ...`: copy completed evaluation records into the folder committed with the
repository (`trained/evals/` by default), so that a fresh clone's `make figures` draws from them.

    python -m isli.runs.ship outputs/evals/confidence_n19-0123456789 [...] [--to trained] [--max-mb 5]

What is copied is what the figures and the result tables read: the summary, the config and the tables
(`*.parquet`, `*.csv`, `*.json`, `*.md`, `trajectory.npz`). The estimator's fitted likelihoods, the log and the
lock are left out, as is any file over --max-mb (named in the output). The copy stores no folder of the machine
that made it: the source run, the config's `run:` and the overrides' `run=` are rewritten relative to --to, as
`portable_path` does for every other record. A record that is not a completed evaluation is refused in one line.
"""
from __future__ import annotations

import shutil
import sys
from pathlib import Path

from isli.runs.cli import OneLineParser
from isli.runs.exit_codes import ExitCode
from isli.runs.lifecycle import portable_path
from isli.runs.record import SHIPPED_ROOT, CorruptRecord, RunRecord, shown_path

SHIPPED = ("summary.json", "config.yaml", "*.parquet", "*.csv", "*.json", "*.md", "trajectory.npz")
MAX_MB = 5.0  # chosen: the largest table of a full `make evaluate` (baselines' episodes.parquet) is well below it


class NotShippable(ValueError):
    """The folder is not a completed evaluation record; the message says why."""


def shipped_files(folder: Path, max_mb: float) -> tuple[list[Path], list[str]]:
    """The files of `folder` that ship, and 'name (why)' for each table left out for its size."""
    chosen, too_large = set(), []
    for pattern in SHIPPED:
        for path in folder.glob(pattern):
            if not path.is_file() or path.name.startswith("."):
                continue
            size_mb = path.stat().st_size / 2**20
            if size_mb > max_mb:
                too_large.append(f"{path.name} ({size_mb:.1f} MB > --max-mb {max_mb:g})")
            else:
                chosen.add(path)
    return sorted(chosen), sorted(set(too_large))


def _portable_overrides(overrides: str) -> str:
    """The overrides with `run=FOLDER` named relative to the working directory where it lies inside it."""
    words = []
    for word in str(overrides or "").split():
        if word.startswith("run=") and Path(word[4:]).is_absolute():
            word = "run=" + portable_path(word[4:], Path.cwd())
        words.append(word)
    return " ".join(words)


def shippable_summary(source: str | Path) -> dict:
    """The summary of a completed eval record at `source`; NotShippable naming the folder otherwise."""
    record = RunRecord(source)
    try:
        summary = record.read_summary()
    except CorruptRecord as err:
        raise NotShippable(str(err)) from None
    if not summary:
        raise NotShippable(f"{source}: no summary.json, so not a run record")
    if summary.get("job_type") != "eval" or summary.get("status") != "completed":
        raise NotShippable(f"{source}: a {summary.get('job_type')} record with status {summary.get('status')!r}; "
                           "only completed eval records ship")
    return summary


def ship_record(source: str | Path, to: str | Path = SHIPPED_ROOT, max_mb: float = MAX_MB) -> tuple[Path, list[str]]:
    """Copy one completed eval record to `to`/evals/<run id>/ (replacing an earlier copy); returns the copy's
    folder and the files left out for their size."""
    summary, record, root = shippable_summary(source), RunRecord(source), Path(to)
    files, too_large = shipped_files(record.path, max_mb)
    target = RunRecord(root / "evals" / str(summary.get("run_id", record.path.name)))
    staging = target.path.with_name(f".{target.path.name}.shipping")
    shutil.rmtree(staging, ignore_errors=True)
    try:  # the copy is made aside and moved in whole, so a failed copy leaves neither debris nor half a record
        staging.mkdir(parents=True)
        for path in files:
            shutil.copy2(path, staging / path.name)
        copy = RunRecord(staging)
        config = copy.read_config()
        if config.get("run"):
            config["run"] = portable_path(config["run"], Path.cwd())
        config["output_root"] = portable_path(root, Path.cwd())
        copy.write_config(config)
        copy.update_summary(source_path=portable_path(summary.get("source_path"), root),
                            overrides=_portable_overrides(summary.get("overrides")))
        shutil.rmtree(target.path, ignore_errors=True)
        staging.rename(target.path)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return target.path, too_large


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog="python -m isli.runs.ship", description=__doc__.splitlines()[0])
    parser.add_argument("records", nargs="+", help="completed eval record folders (outputs/evals/NAME-HASH)")
    parser.add_argument("--to", default=str(SHIPPED_ROOT), help=f"the shipped root (default: {SHIPPED_ROOT})")
    parser.add_argument("--max-mb", type=float, default=MAX_MB, help=f"leave out larger files (default: {MAX_MB:g})")
    args = parser.parse_args(argv)
    if not args.max_mb > 0:
        parser.error(f"--max-mb {args.max_mb}: must be a size in MB above 0")
    try:
        for source in args.records:  # every record is checked before any is copied
            shippable_summary(source)
    except NotShippable as why:
        print(f"error: {why}", file=sys.stderr)
        return ExitCode.USAGE
    try:
        shipped = [ship_record(source, args.to, args.max_mb) for source in args.records]
    except OSError as err:
        print(f"error: could not write the shipped copy under {args.to}: {err}", file=sys.stderr)
        return ExitCode.RUN_FAILED
    for folder, too_large in shipped:
        left_out = f" (left out for size: {', '.join(too_large)})" if too_large else ""
        print(f"shipped {shown_path(folder)}{left_out}")
    return ExitCode.OK


if __name__ == "__main__":
    sys.exit(main())
