"""`python -m isli.runs.ship RECORD ...`: copy completed evaluation records into the folder committed with the
repository (`trained/evals/` by default), so that a fresh clone's `make figures` draws from them.

    python -m isli.runs.ship outputs/evals/confidence_n19-0123456789 [...] [--to trained] [--max-mb 5]

What is copied is what the figures and the result tables read: the summary, the config and the tables
(`*.parquet`, `*.csv`, `*.json`, `*.md`, `trajectory.npz`). The estimator's fitted likelihoods, the log, the lock,
links and any table over --max-mb are left out (named in the output). The copy names no folder of the machine
that made it where the evaluated run lies inside --to: the summary's source run is stored relative to --to (as
`isli.runs.record.source_folder` reads it), and the config's `run:` and `output_root` and the overrides' `run=`
relative to the folder that holds --to (the repository root, where commands are typed). A record that is not a
completed evaluation, a summary or config that does not read or is a link, a run id that is not a plain name, two
records of one id and a --to under a file are refused in one line before anything is copied. A copy that fails
keeps the earlier one and removes the folders it made.
"""
from __future__ import annotations

import contextlib
import os
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

import yaml

from isli.runs.cli import OneLineParser
from isli.runs.exit_codes import ExitCode
from isli.runs.paths import portable_path, shown_path
from isli.runs.record import SHIPPED_ROOT, CorruptRecord, RunRecord, source_folder

TABLES = ("*.parquet", "*.csv", "*.json", "*.md", "trajectory.npz")
RECORD_FILES = ("summary.json", "config.yaml")  # the record itself: shipped whatever its size
MAX_MB = 5.0  # chosen: the largest table of a full `make evaluate` (baselines' episodes.parquet) is well below it


class NotShippable(ValueError):
    """The folder is not a completed evaluation record, or cannot be shipped as asked; the message says why."""


@dataclass(frozen=True)
class Shipment:
    """One checked record and where its copy goes."""
    source: RunRecord
    summary: dict
    config: dict
    evaluated: Path | None  # the train run folder it evaluated
    target: Path


def shipped_files(folder: Path, max_mb: float) -> tuple[list[Path], list[str]]:
    """The files of `folder` that ship, and 'name (why)' for each file left out: a link, or a table over max_mb."""
    chosen, left_out = {folder / name for name in RECORD_FILES}, set()
    for path in (p for pattern in TABLES for p in folder.glob(pattern)):
        if path.name.startswith(".") or path.name in RECORD_FILES:
            continue
        if path.is_symlink() or not path.is_file():
            left_out.add(f"{path.name} (a link or not a file)")
            continue
        size_mb = path.stat().st_size / 2**20
        if size_mb > max_mb:
            left_out.add(f"{path.name} ({size_mb:.1f} MB > --max-mb {max_mb:g})")
        else:
            chosen.add(path)
    return sorted(chosen), sorted(left_out)


def plan(source: str | Path, to: str | Path) -> Shipment:
    """The shipment of the record at `source` into `to`; NotShippable naming the folder and the reason otherwise."""
    record = RunRecord(Path(os.path.abspath(source)))
    linked = [name for name in RECORD_FILES if (record.path / name).is_symlink()]
    if linked:
        raise NotShippable(f"{source}: {', '.join(linked)} is a link; a record ships as its own files")
    try:
        summary = record.read_summary()
    except (CorruptRecord, OSError, UnicodeDecodeError) as err:
        raise NotShippable(f"{source}: summary.json does not read ({type(err).__name__})") from None
    if not summary:
        raise NotShippable(f"{source}: no summary.json, so not a run record")
    if summary.get("job_type") != "eval" or summary.get("status") != "completed":
        raise NotShippable(f"{source}: a {summary.get('job_type')} record with status {summary.get('status')!r}; "
                           "only completed eval records ship")
    try:
        config = record.read_config()
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        raise NotShippable(f"{source}: config.yaml does not read ({type(err).__name__}); a record ships whole") from None
    if not isinstance(config, dict):
        raise NotShippable(f"{source}: config.yaml holds {type(config).__name__}, not a mapping of settings")
    run_id = str(summary.get("run_id") or record.path.name)
    if Path(run_id).name != run_id or run_id in ("", ".", ".."):
        raise NotShippable(f"{source}: run_id {run_id!r} is not a plain folder name")
    evaluated = source_folder(record.path, summary)
    if evaluated is None and config.get("run"):  # a summary without its source: the config names the run
        evaluated = Path(os.path.abspath(str(config["run"])))
    return Shipment(record, summary, config, evaluated, Path(os.path.abspath(to)) / "evals" / run_id)


def _portable_overrides(overrides, run: str | None, output_root: str) -> str:
    """The overrides with their `run=` and `output_root=` as the copy's config names them."""
    def portable(word: str) -> str:
        if word.startswith("run=") and run:
            return f"run={run}"
        return f"output_root={output_root}" if word.startswith("output_root=") else word

    return " ".join(portable(word) for word in str(overrides or "").split())


def _missing_folders(folder: Path) -> list[Path]:
    """`folder` and its ancestors that do not exist yet, deepest first: what a failed copy removes again."""
    missing = []
    while not folder.exists() and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    return missing


def ship(shipment: Shipment, max_mb: float = MAX_MB) -> list[str]:
    """Copy one checked record to its target, TO/evals/ID (replacing an earlier copy); returns the files left out."""
    files, left_out = shipped_files(shipment.source.path, max_mb)
    target = shipment.target
    to = target.parent.parent
    typed_from = to.parent
    staging, aside = (target.with_name(f".{target.name}.{what}") for what in ("shipping", "replaced"))
    for folder in (staging, aside):
        shutil.rmtree(folder, ignore_errors=True)
    made = _missing_folders(target.parent)
    try:  # made aside and moved in whole: a failed copy leaves neither debris nor half a record, nor loses the old
        staging.mkdir(parents=True)
        for path in files:
            shutil.copy2(path, staging / path.name)
        copy = RunRecord(staging)
        run, output_root = portable_path(shipment.evaluated, typed_from), portable_path(to, typed_from)
        config = dict(shipment.config, output_root=output_root)
        if run is not None:
            config["run"] = run
        copy.write_config(config)
        copy.update_summary(source_path=portable_path(shipment.evaluated, to),
                            overrides=_portable_overrides(shipment.summary.get("overrides"), run, output_root))
        if target.exists():
            target.rename(aside)
        try:
            staging.rename(target)
        except OSError:
            if aside.exists():  # the earlier copy goes back where it was
                aside.rename(target)
            raise
    except OSError:
        shutil.rmtree(staging, ignore_errors=True)
        for folder in made:  # only the folders this copy made, and only if it left them empty
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    shutil.rmtree(aside, ignore_errors=True)
    return left_out


def ship_record(source: str | Path, to: str | Path = SHIPPED_ROOT, max_mb: float = MAX_MB) -> tuple[Path, list[str]]:
    """Check and copy one completed eval record to `to`/evals/<run id>/; returns the copy and the files left out."""
    shipment = plan(source, to)
    return shipment.target, ship(shipment, max_mb)


def _checked(records: list[str], to: Path) -> list[Shipment]:
    """Every record checked before any is copied."""
    existing = next(folder for folder in (to, *to.absolute().parents) if folder.exists())
    if not existing.is_dir():
        raise NotShippable(f"--to {to}: {existing} is a file; give the folder that holds the shipped records "
                           "(default: trained)")
    shipments = [plan(source, to) for source in records]
    targets = [s.target.name for s in shipments]
    twice = sorted({t for t in targets if targets.count(t) > 1})
    if twice:
        raise NotShippable(f"run id {', '.join(twice)} given more than once; each record ships to evals/<run id>/")
    return shipments


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog="python -m isli.runs.ship", description=__doc__.splitlines()[0])
    parser.add_argument("records", nargs="+", help="completed eval record folders (outputs/evals/NAME-HASH)")
    parser.add_argument("--to", default=str(SHIPPED_ROOT), help=f"the shipped root (default: {shown_path(SHIPPED_ROOT)})")
    parser.add_argument("--max-mb", type=float, default=MAX_MB, help=f"leave out larger tables (default: {MAX_MB:g})")
    args = parser.parse_args(argv)
    if not args.max_mb > 0:
        parser.error(f"--max-mb {args.max_mb}: must be a size in MB above 0")
    to = Path(args.to)
    try:
        shipments = _checked(args.records, to)
    except NotShippable as why:
        print(f"error: {why}", file=sys.stderr)
        return ExitCode.USAGE
    for shipment in shipments:
        try:
            left_out = ship(shipment, args.max_mb)
        except OSError as err:
            print(f"error: could not write the shipped copy {shown_path(shipment.target)}: {err}", file=sys.stderr)
            return ExitCode.RUN_FAILED
        evaluated = portable_path(shipment.evaluated, to)
        outside = "" if evaluated is None or not Path(evaluated).is_absolute() \
            else f"; it names its run by the absolute path {evaluated}, which lies outside --to"
        skipped = f" (left out: {', '.join(left_out)})" if left_out else ""
        print(f"shipped {shown_path(shipment.target)}{skipped}{outside}")
    return ExitCode.OK


if __name__ == "__main__":
    sys.exit(main())
