"""`make report`: the result tables of the tracked runs, as CSV and one generated markdown page.

    python -m isli.report.tables [--root outputs] [--out results] [--evals EVAL_ID ...] [--references EVAL_ID ...]
                                 [--identification-only]

Reads the run index (never wandb) like `isli.report.figures`, and writes into --out:

* ``arch_comparison.csv``: per recipe (an architecture of sweep arch_comparison; without the sweep, each recipe of
  the train runs, `isli.report.recipes`: seeds of different recipes are never pooled), the return of each seed
  averaged over the last 10% of its updates (the window of the run's summary, `isli.train.job.final_window`;
  the last update alone is one noisy batch of episodes), then mean, s.d., min, max and a t-based 95%
  interval across seeds.
* ``identification.csv``: per completed eval experiment and condition (prober, env setting,
  control rate), the headline: accuracy with its Wilson 95% interval, chance, ECE, Brier, mean
  confidence, the fraction identified and the median time to identification, the mean return,
  and the paper's accuracy where the paper gives one. A record that ran the learned prober alone takes its oracle
  bound and passive classifier from a --references record that measured the same episodes (isli.report.references).
* ``accuracy_by_point.csv``: the same per (N, v_max) point, pooled over trained seeds.
* ``generalization_surface.csv``: the learned prober's surface, mean and s.d. over trained seeds.
* ``generalization_bound.csv`` and ``generalization_rows.csv``: that surface beside its oracle bound, per point and
  per v_max row (isli.report.surface).
* ``identification_seeds.csv``: per condition of a learned prober, each trained seed's accuracy and their
  spread (mean, s.d., Student-t 95% interval over seeds; `isli.report.seeds`).
* ``encoder_ranking.csv``: where one condition holds several encoders, each against TGR over seeds: Welch's p,
  ANOVA p and the seeds per encoder that would separate the difference (`isli.report.ranking`).
* ``RESULTS.md``: those tables in markdown, with the machine and preset that made them.

A table whose runs do not exist yet is left out with one line naming the command that makes it.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import pandas as pd

from isli.estimator.metrics import t_interval
from isli.report.identification import identification_tables, with_references
from isli.report.loaders import EVAL_COMMANDS, SWEEP_COMMANDS, MissingInputs, load_return_curves
from isli.report.markdown import RANKING_TITLE, headline_markdown, numbers_markdown, ranking_markdown, \
    seed_spread_markdown
from isli.report.probe import probe_over_training
from isli.report.provenance import machine_of
from isli.report.ranking import encoder_ranking, verdict
from isli.report.seeds import seed_spread
from isli.report.surface import surface_rows, surface_with_bound
from isli.runs.cli import OneLineParser
from isli.runs.record import run_index
from isli.train.job import FINAL_FRACTION, final_window


def seed_final_returns(metrics: pd.DataFrame) -> pd.DataFrame:
    """Per (arch, run_id, seed): the means over the run summary's final window (`isli.train.job.final_window`),
    and the start return over as many of its first updates that ended episodes."""
    rows = []
    recipe = metrics["recipe"] if "recipe" in metrics else metrics["arch"]
    for (arch, label, run_id), run in metrics.groupby(["arch", recipe.rename("recipe"), "run_id"], sort=False):
        tail = final_window(run)
        ended = run.dropna(subset=["episode_return"]).sort_values("update")
        for seed, last in tail.groupby("seed"):
            first = ended[ended["seed"] == seed].head(len(last))
            rows.append({"arch": arch, "recipe": label, "run_id": run_id, "seed": int(seed),
                         "env_steps": int(run.loc[run["seed"] == seed, "env_steps"].max()),
                         "start_return": first["episode_return"].mean(), "final_return": last["episode_return"].mean(),
                         "final_leader_share": last["leader_share"].mean() if "leader_share" in last else math.nan,
                         "final_r_ld": last["r_ld"].mean() if "r_ld" in last else math.nan})
    return pd.DataFrame(rows)


def arch_table(metrics: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """One row per recipe (its label names the encoder where that is what differs): the seeds' final returns
    summarised (see the module docstring)."""
    per_seed = seed_final_returns(metrics)
    rows = []
    for (arch, recipe), g in per_seed.groupby(["arch", "recipe"], sort=False):
        lo, hi = t_interval(g["final_return"])
        # the recipe's seeds may be one vmapped run or one run each: its time is the sum over its runs
        own = runs[runs["run_id"].isin(g["run_id"])]
        walls = pd.to_numeric(own["wall_time_s"], errors="coerce") if "wall_time_s" in own else pd.Series([math.nan])
        wall = float(walls.sum()) if walls.notna().all() else math.nan
        steps = int(g["env_steps"].max())
        rows.append({"arch": arch, "recipe": recipe, "seeds": len(g), "env_steps_per_seed": steps,
                     "start_return_mean": g["start_return"].mean(), "final_return_mean": g["final_return"].mean(),
                     "final_return_sd": g["final_return"].std(ddof=1) if len(g) > 1 else math.nan,
                     "final_return_ci_low": lo, "final_return_ci_high": hi,
                     "final_return_min": g["final_return"].min(), "final_return_max": g["final_return"].max(),
                     "final_leader_share": g["final_leader_share"].mean(), "final_leader_distance_m": g["final_r_ld"].mean(),
                     "wall_time_s": wall, "env_steps_per_s_all_seeds": g["env_steps"].sum() / wall if wall > 0 else math.nan,
                     "run_id": " ".join(own["run_id"].astype(str))})
    return pd.DataFrame(rows).sort_values("final_return_mean", ascending=False, ignore_index=True)


def _training_tables(index, out: Path, log) -> tuple[list, list]:
    """(files written, page lines): the encoder comparison of the completed train runs and their held-out probe."""
    written, lines = [], []
    try:
        # a final return is a run's last tenth: a run still training (or stopped to resume) has none yet, and
        # load_return_curves keeps completed runs only
        loaded, done = load_return_curves(index)
        unfinished = loaded["unfinished"]
        finished = loaded["metrics"]
        arch = arch_table(finished, done)
        arch.to_csv(out / "arch_comparison.csv", index=False)
        written.append(out / "arch_comparison.csv")
        lines += [f"## Architecture comparison ({loaded['source']})", "",
                  f"Final return = a seed's mean episode return over its last {FINAL_FRACTION:.0%} of updates "
                  "(as in each run's summary.json); "
                  "CI = Student-t 95% interval of the mean across seeds."
                  + (f" Left out, not completed: {', '.join(unfinished)}." if unfinished else ""), "",
                  numbers_markdown(arch.drop(columns=["run_id"])), ""]
        probe = probe_over_training(finished)
        if len(probe):
            probe.to_csv(out / "heldout_probe.csv", index=False)
            written.append(out / "heldout_probe.csv")
            lines += ["### The held-out probe over training (argmax q of greedy episodes at each recipe's probe "
                      "point; mean over the completed seeds)", "", numbers_markdown(probe, 3), ""]
    except MissingInputs as err:
        lines += ["## Architecture comparison", "", f"Skipped: {err}", ""]
        log(f"[report] skipped arch_comparison: {err}")
    return written, lines


def build(root: str | Path, out: str | Path, log=print, evals=None, identification_only=False,
          references=None) -> list[Path]:
    """Write every table that has its inputs (the identification tables of exactly `evals`, when given, beside the
    reference rows they borrow from `references`; those alone, without the train runs' tables, when
    identification_only); return the files written."""
    root, out = Path(root), Path(out)
    index = run_index(root)
    # read (and refuse) every named record and what it borrows before anything is written
    head, point, surface, seed_rows, skipped = identification_tables(index, evals)
    head = with_references(index, head, references)
    out.mkdir(parents=True, exist_ok=True)
    machines = sorted({m for m in map(machine_of, index.get("path", [])) if m})
    presets = sorted({str(p) for p in index.get("preset", pd.Series(dtype=object)).dropna()})
    lines = ["# Results tables", "",
             f"Generated by `python -m isli.report.tables --root {root} --out {out}"
             f"{' --identification-only' if identification_only else ''}"
             f"{' --evals ' + ' '.join(evals) if evals else ''}"
             f"{' --references ' + ' '.join(references) if references else ''}` from the run index under `{root}/`.",
             f"Preset(s): {', '.join(presets) or '?'}. Machine(s): {'; '.join(machines) or '?'}.", ""]
    written, training = ([], []) if identification_only else _training_tables(index, out, log)
    lines += training
    spread, ranking = seed_spread(seed_rows), encoder_ranking(seed_rows)
    for name, frame in (("identification.csv", head), ("accuracy_by_point.csv", point),
                        ("generalization_surface.csv", surface), ("identification_seeds.csv", spread),
                        ("encoder_ranking.csv", ranking)):
        if len(frame):
            frame.to_csv(out / name, index=False)
            written.append(out / name)
    lines += ["## Leader identification (Bayesian KDE estimator; Wilson 95% intervals)", "", headline_markdown(head), ""]
    if "measured_in" in head:
        lines += [f"The oracle bound and passive classifier of {', '.join(sorted(set(g)))} were measured on the same "
                  f"episodes in {ref}." for ref, g in head.dropna(subset=["measured_in"]).groupby("measured_in")["eval_run"]]
        lines += [""]
    if len(spread) and (spread["seeds"] > 1).any():
        lines += ["## Spread over trained seeds (learned probers; Student-t 95% interval of the mean over seeds; "
                  "their oracle bound and the passive classifier are in the identification table above)", "",
                  seed_spread_markdown(spread[spread["seeds"] > 1]), ""]
    if len(ranking):
        lines += [f"## {RANKING_TITLE}", "", ranking_markdown(ranking), "", *(f"- {v}" for v in verdict(ranking)), ""]
    if len(surface):
        lines += ["## Generalization surface of the learned prober (accuracy, mean over trained seeds)", "",
                  numbers_markdown(surface.pivot(index="num_agents", columns="v_max", values="accuracy")
                            .rename(columns=lambda v: f"v={v:g}").reset_index(), 3), ""]
    bound = surface_with_bound(point[point["experiment"] == "generalization"]) if len(point) else pd.DataFrame()
    if len(bound):
        bound.to_csv(out / "generalization_bound.csv", index=False)
        rows = surface_rows(bound)
        rows.to_csv(out / "generalization_rows.csv", index=False)
        written += [out / "generalization_bound.csv", out / "generalization_rows.csv"]
        lines += ["## The surface beside its oracle bound (set C, 20 Hz; per v_max row, means over the row's N)", "",
                  numbers_markdown(rows, 3), ""]
    for line in skipped:
        lines.append(f"- skipped {line}")
        log(f"[report] skipped {line}")
    if not written:  # a page of nothing would replace the tables already there (a fresh clone's results/)
        first = "" if identification_only else f"`{SWEEP_COMMANDS['arch_comparison']}` and "
        log(f"[report] nothing to report under {root}, so nothing written: run {first}"
            f"`{EVAL_COMMANDS['generalization']}` first; the shipped prober's tables are in results/gallery/ "
            "(python -m isli.report.tables --root trained --out results/gallery)")
        return []
    (out / "RESULTS.md").write_text("\n".join(lines) + "\n")
    written.append(out / "RESULTS.md")
    for path in written:
        log(f"[report] wrote {path}")
    return written


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog="python -m isli.report.tables", description=__doc__.split("\n")[0])
    parser.add_argument("--root", default="outputs", help="output_root holding the runs (default: outputs)")
    parser.add_argument("--out", default="results", help="where the tables go (default: results)")
    parser.add_argument("--evals", nargs="+", metavar="EVAL_ID",
                        help="the identification tables of exactly these eval records (default: the latest of each "
                             "experiment)")
    parser.add_argument("--references", nargs="+", metavar="EVAL_ID",
                        help="with --evals: records whose oracles and passive classifier stand beside the --evals "
                             "records that measured the same episodes without them")
    parser.add_argument("--identification-only", action="store_true",
                        help="the identification tables alone, without the train runs' encoder comparison")
    args = parser.parse_args(argv)
    if not Path(args.root).is_dir():
        print(f"[report] no folder {args.root!r}: nothing has been run there (make paper-cpu)", file=sys.stderr)
        return 2
    try:
        if args.references and not args.evals:
            parser.error("--references needs --evals: the records that borrow the references' oracle rows")
        build(args.root, args.out, evals=args.evals, identification_only=args.identification_only,
              references=args.references)
    except MissingInputs as err:
        print(f"[report] {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
