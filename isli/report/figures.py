"""`make figures`: every figure of the paper (and two beyond it) from the runs under outputs/.

    python -m isli.report.figures [--root outputs] [--out figures] [--only NAME ...] [--dpi 150]

Each figure is a `fig_<name>(tables..., out_dir) -> list[Path]` that takes the tables it draws and
writes PNG + PDF (the drawing lives in `isli.report.plots`, which computes nothing). `REGISTRY` maps
each figure to a loader, which finds its inputs through the run index, to the function of
`isli.report.figure_tables` that computes its tables, and to the command that produces the inputs.
A figure whose inputs are missing is skipped with one line saying what to run; `INDEX.md` in
the output folder lists what was written and how.
"""
from __future__ import annotations

import functools
import sys
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from isli.report.loaders import (CONFIDENCE_EXPERIMENTS, SWEEP_COMMANDS, TRAIN_COMMAND, Loaded, MissingInputs,
                                 eval_command, load_baselines, load_confidence, load_disconnection,
                                 load_generalization, load_grid_search, load_posterior_timeline, load_reliability,
                                 load_return_curves, load_targeting_curves, load_trajectory)
from isli.report.provenance import provenance
from isli.report import figure_tables as tables
from isli.report.plots.common import Written
from isli.report.plots.episode import (fig_disconnection_timeline, fig_episode_gif, fig_episode_snapshots,
                                       fig_posterior_timeline)
from isli.report.plots.evaluation import (fig_baseline_comparison, fig_confidence_histograms,
                                          fig_generalization_surface, fig_reliability_diagram)
from isli.report.plots.training import fig_grid_search_table, fig_return_curves, fig_targeting_curves
from isli.runs.cli import OneLineParser

__all__ = [
    "fig_return_curves", "fig_generalization_surface", "fig_confidence_histograms",
    "fig_posterior_timeline", "fig_disconnection_timeline", "fig_episode_snapshots", "fig_episode_gif",
    "fig_grid_search_table", "fig_reliability_diagram", "fig_baseline_comparison",
    "REGISTRY", "MissingInputs", "build_all", "main",
]


# ---------------------------------------------------------------------------------------------
# The registry and the driver
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class FigureSpec:
    """One figure: how to get its inputs from the index, the function that draws it, and what makes the inputs."""

    name: str
    load: Callable[[pd.DataFrame], Loaded]
    draw: Callable[..., Written]
    command: str
    tabulate: Callable[..., dict] | None = None  # the loader's inputs -> the tables `draw` takes (figure_tables)


REGISTRY: dict[str, FigureSpec] = {s.name: s for s in [
    FigureSpec("return_curves", load_return_curves, fig_return_curves, SWEEP_COMMANDS["arch_comparison"],
               tables.return_bands),
    FigureSpec("targeting_curves", load_targeting_curves, fig_targeting_curves, TRAIN_COMMAND,
               tables.targeting_curves),
    FigureSpec("grid_search_table", load_grid_search, fig_grid_search_table, SWEEP_COMMANDS["grid_search"],
               tables.grid_search_results),
    FigureSpec("generalization_surface", load_generalization, fig_generalization_surface,
               eval_command("generalization"), tables.surface_grid),
    *[FigureSpec(f"confidence_histograms_{exp.removeprefix('confidence_')}",
                 functools.partial(load_confidence, experiment=exp), fig_confidence_histograms,
                 eval_command(exp), tables.confidence_split) for exp in CONFIDENCE_EXPERIMENTS],
    FigureSpec("posterior_timeline", load_posterior_timeline, fig_posterior_timeline,
               eval_command("generalization")),
    FigureSpec("disconnection_timeline", load_disconnection, fig_disconnection_timeline,
               eval_command("disconnection")),
    FigureSpec("episode_snapshots", load_trajectory, fig_episode_snapshots, eval_command("generalization")),
    FigureSpec("episode_gif", load_trajectory, fig_episode_gif, eval_command("generalization")),
    FigureSpec("reliability_diagram", load_reliability, fig_reliability_diagram, eval_command("confidence_n19"),
               tables.reliability_of_records),
    FigureSpec("baseline_comparison", load_baselines, fig_baseline_comparison, eval_command("baselines"),
               tables.baseline_accuracy),
]}


@dataclass
class Report:
    """What one pass wrote (figure, path, runs used), skipped (figure, why) and failed (figure, error), and per
    figure the commands that made its inputs."""

    written: list[tuple[str, Path, list[str]]] = field(default_factory=list)
    made_by: dict[str, str] = field(default_factory=dict)
    skipped: list[tuple[str, str]] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)


def build_all(index: pd.DataFrame, out_dir: Path | str, *, dpi: int = 150, only=None,
              log: Callable[[str], None] = print) -> Report:
    """Draws every registered figure (or those in `only`) that has its inputs; never raises per figure."""
    out = Path(out_dir)
    report = Report()
    for spec in REGISTRY.values():
        if only and spec.name not in only:
            continue
        try:
            kwargs, runs = spec.load(index)
        except MissingInputs as why:
            report.skipped.append((spec.name, str(why)))
            log(f"{spec.name}: {why}")
            continue
        try:
            if spec.tabulate is not None:
                kwargs = spec.tabulate(**kwargs)
            written = spec.draw(**kwargs, out_dir=out, footer=provenance(runs), dpi=dpi)
        except Exception as err:  # one broken figure must not stop the others; it is reported
            report.failed.append((spec.name, f"{type(err).__name__}: {err}"))
            log(f"{spec.name}: FAILED — {type(err).__name__}: {err}\n{traceback.format_exc(limit=3)}")
            continue
        ids = [str(r) for r in runs.get("run_id", [])]
        report.written.extend((spec.name, Path(p), ids) for p in written)
        report.made_by[spec.name] = inputs_made_by(runs, spec.command)
    return report


def inputs_made_by(runs: pd.DataFrame, fallback: str) -> str:
    """The commands that made a figure's eval records, as each record's summary gives them (`python -m isli.evaluate`
    and its overrides, the evaluated run's `run=` among them); `fallback` (the experiment's or sweep's command) for
    train runs and for records that kept no overrides."""
    evals = runs[runs["job_type"] == "eval"] if "job_type" in runs else runs.iloc[:0]
    commands = [f"python -m isli.evaluate {o}" for o in evals.get("overrides", []) if isinstance(o, str) and o.strip()]
    if not commands or len(commands) < len(runs):
        commands.append(fallback)
    return "; ".join(f"`{c}`" for c in dict.fromkeys(commands))


def write_index(report: Report, out_dir: Path | str, root: Path | str) -> Path:
    """INDEX.md: every written file with the command that made it, then what was skipped and why."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# Figures", "",
             f"Regenerate all: `python -m isli.report.figures --root {root} --out {out}`", "",
             "| files | figure | made by | from runs | inputs made by |", "|---|---|---|---|---|"]
    by_figure: dict[str, tuple[list[Path], list[str]]] = {}
    for name, path, ids in report.written:
        by_figure.setdefault(name, ([], ids))[0].append(path)
    for name, (paths, ids) in by_figure.items():
        files = " ".join(f"[{p.name}]({p.name})" for p in paths)
        runs = ", ".join(ids[:6]) + (" …" if len(ids) > 6 else "")
        lines.append(f"| {files} | {name} | `python -m isli.report.figures --root {root} --out {out} --only {name}` | "
                     f"{runs} | {report.made_by.get(name, f'`{REGISTRY[name].command}`')} |")
    if report.skipped or report.failed:
        lines += ["", "## Not written", ""]
        lines += [f"- {name}: {why}" for name, why in report.skipped]
        lines += [f"- {name}: FAILED — {err}" for name, err in report.failed]
    path = out / "INDEX.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _resolve_paths(index: pd.DataFrame, root: Path) -> pd.DataFrame:
    """Run folders given relative to root (rather than to the working directory) are made usable."""
    if "path" not in index:
        return index

    def fix(p):
        if pd.isna(p) or Path(str(p)).exists() or not (root / str(p)).exists():
            return p
        return str(root / str(p))

    return index.assign(path=index["path"].map(fix))


def main(argv: list[str] | None = None) -> int:
    """The command line: regenerate every figure from the runs under --root into --out."""
    parser = OneLineParser(prog="python -m isli.report.figures", description=__doc__.splitlines()[0])
    parser.add_argument("--root", default="outputs", help="folder holding the run records (default: outputs)")
    parser.add_argument("--out", default="figures", help="folder for the figures (default: figures)")
    parser.add_argument("--only", nargs="+", choices=list(REGISTRY), metavar="NAME",
                        help=f"draw only these figures: {', '.join(REGISTRY)}")
    parser.add_argument("--dpi", type=int, default=150, help="PNG resolution (default: 150)")
    args = parser.parse_args(argv)
    if args.dpi < 10:
        parser.error(f"--dpi {args.dpi}: the PNG resolution must be >= 10 dots per inch (default 150)")
    root = Path(args.root)
    try:
        from isli.runs.paths import shown_path
        from isli.runs.record import SHIPPED_ROOT, run_index  # lazy: tracking is written alongside this module
    except ImportError as err:
        print(f"figures: cannot read the run index ({err}) — install the package: `make install`")
        return 1
    index = _resolve_paths(run_index(root), root) if root.is_dir() else pd.DataFrame()
    if not root.is_dir():
        print(f"figures: no run folder {root}/ — run `make train` (or pass --root)")
    if not (len(index) and (index["job_type"] == "train").any()):
        shipped = _resolve_paths(run_index(SHIPPED_ROOT), SHIPPED_ROOT)
        if len(shipped):
            evals = int((shipped["job_type"] == "eval").sum())
            print(f"figures: no training run under {root}/: using the prober and the {evals} evaluation record(s) "
                  f"shipped in {shown_path(SHIPPED_ROOT)}/")
            index = pd.concat([index, shipped], ignore_index=True) if len(index) else shipped
    report = build_all(index, args.out, dpi=args.dpi, only=args.only)
    index_md = write_index(report, args.out, args.root)
    print(f"\nwrote {len(report.written)} file(s) and {index_md}:")
    for name, path, _ in report.written:
        print(f"  {path}  ({name})")
    if report.skipped:
        print(f"skipped {len(report.skipped)}: {', '.join(n for n, _ in report.skipped)}")
    if report.failed:
        print(f"FAILED {len(report.failed)}: {', '.join(n for n, _ in report.failed)}")
    return 1 if report.failed else 0


if __name__ == "__main__":
    sys.exit(main())
