"""`make evaluate`: every evaluation experiment on the best completed TGR training run.

    python -m isli.evaluate.every [--run RUN] [--root outputs] [--quick] [--only NAME ...] [-- OVERRIDES]

The best run is --run (a run id or folder), else isli.runs.record.best_train_run over the TGR runs of the
index under --root: among the completed runs that count as trained probers (not the smoke preset, at least
1M env steps; the line names each run passed over and why), the longest-trained, then the highest final
leader share, then the highest final_return. With none there, the same rule over the runs committed with
the repository (--shipped-root). Each experiment runs in its own process,
`python -m isli.evaluate +experiment=NAME run=RUN output_root=ROOT`, one after the other, and the
line it ends with says where its record landed. A run whose checkpoint selection is recorded is evaluated at
the checkpoint it chose (selected_checkpoint; `-- eval.checkpoint=last` for the last one). An experiment that
is already completed is skipped by isli.evaluate.cli itself. --quick shrinks every experiment (few episodes, a coarse grid,
short fits) to check the whole chain: on the 2-core Intel Xeon host, beside a niced training (load 3.5-5), the
six took 49.6 min on the shipped prober (223, 747, 480, 524, 470 and 529 s in the order of EXPERIMENTS); its records
are separate (another config hash).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from isli import CONF_DIR
from isli.evaluate.config import EVAL_EXPERIMENTS
from isli.evaluate.source import EvalError, resolve_run
from isli.runs.best import best_train_run, passed_over
from isli.runs.paths import shown_path
from isli.runs.record import SHIPPED_ROOT, run_index
from isli.runs.cli import OneLineParser
from isli.runs.progress import remaining


# the surface first: it is the longest and the one most worth having if the rest is stopped
EXPERIMENTS = ("generalization",) + tuple(e for e in EVAL_EXPERIMENTS if e != "generalization")
# --quick: the same experiments, shrunk (chosen: few episodes and a coarse grid, every output file still written)
QUICK = {
    "generalization": ["eval.num_agents=[6,8,15,19]", "eval.v_max=[0.23,0.3,0.5]", "eval.episodes=4"],
    "confidence_n19": ["eval.episodes=32"],
    "confidence_n19_fast": ["eval.episodes=32"],
    "disconnection": ["eval.episodes=8"],
    "control_rate_5hz": ["eval.episodes=16"],
    "baselines": ["eval.num_agents=[8,15]", "eval.v_max=[0.3]", "eval.episodes=8",
                  "eval.estimator.fit_num_agents=[8,15]", "eval.estimator.fit_episodes=8"],
}
QUICK_ALL = ["eval.estimator.fit_episodes=8"]


class SelectionError(ValueError):
    """No run to evaluate, or an unknown experiment; the message says what exists."""


def best_tgr_run(root: str | Path) -> dict:
    """The best TGR train run under `root` by isli.runs.record.best_train_run (an index row); SelectionError
    naming the runs passed over, and why, when none counts."""
    index = run_index(root)
    if index.empty:
        raise SelectionError(f"no runs under {str(root)!r}: train one first (make train)")
    best = best_train_run(index, arch="tgr")
    if best is None:
        skipped = passed_over(index, arch="tgr")
        found = ", ".join(f"{r.run_id} ({r.arch}, {r.status})" for r in index.itertuples() if r.job_type == "train")
        raise SelectionError(f"no completed TGR training run that counts under {str(root)!r}; "
                             + (f"passed over: {'; '.join(skipped)}" if skipped else f"train runs there: {found or 'none'}")
                             + " (make train)")
    return best.to_dict()


def choose_run(root: str | Path, shipped_root: str | Path) -> tuple[str, str]:
    """(run folder, what to tell the user): the best TGR run under root, else the shipped prober."""
    try:
        best, where = best_tgr_run(root), "best TGR run"
    except SelectionError as err:
        try:  # a fresh clone: the prober committed with the repository
            best = best_tgr_run(shipped_root)
        except SelectionError:
            raise err from None
        where = f"{err}; using the shipped prober"
    share = best.get("final_leader_share")
    share_text = f"final leader share {share:.3f}, " if share is not None and share == share else ""
    path = shown_path(best["path"])  # a command the user can copy: relative to where they stand
    return str(path), (f"{where}: {best['run_id']} ({share_text}final_return {best['final_return']:.2f}, "
                       f"preset {best.get('preset')}, {path})")


# isli.train.select's criteria that never see the test's swarm size, in the order of preference: a run that
# recorded one of them without naming it in train.select_after (it was selected by hand) is still reported at it
ZERO_SHOT_CRITERIA = ("midway", "validation")


def selected_checkpoint(run: str | Path, root: str | Path) -> str | None:
    """The checkpoint the run's own selection chose: the first criterion of its `train.select_after`, then of
    ZERO_SHOT_CRITERIA, whose choice is recorded (`selected/<criterion>.json`, isli.train.select); None: its last
    checkpoint (also for a run that does not resolve, which the experiment itself then names). Why: a recipe that
    selects is reported at its selected checkpoint, so `make evaluate` remakes those figures."""
    try:
        record = resolve_run(str(run), root)
    except EvalError:
        return None
    if not record.config_path.exists():
        return None
    criteria = list((record.read_config().get("train") or {}).get("select_after") or []) + list(ZERO_SHOT_CRITERIA)
    return next((c for c in criteria if (record.selected_dir / f"{c}.json").exists()), None)


def composed(overrides: list[str]) -> tuple[Path, int]:
    """(the eval record folder `python -m isli.evaluate OVERRIDES` writes, its planned work in agent-steps per
    episode step, isli.evaluate.config.planned_work), composed here, not run."""
    from hydra import compose, initialize_config_dir

    from isli.evaluate.config import planned_work, register_eval_configs, typed_eval
    from isli.evaluate.cli import record_path_for

    register_eval_configs()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose("evaluate", overrides=overrides)
    ev = typed_eval(cfg.eval)
    steps = int(ev.env.get("max_steps", 1) or 1)  # relative weights: every experiment plays the same run
    return record_path_for(cfg), planned_work(ev, steps)


def pace_line(done: list, plan: list, elapsed: float) -> str:
    """'k of n experiments done in T; about M min left': the pace so far over the work still planned."""
    work_done = sum(work for name, *_, work in plan if name in done)
    total = sum(work for *_, work in plan)
    return (f"[evaluate_all] {len(done)} of {len(plan)} experiments done in {elapsed / 60:.0f} min; "
            + remaining(elapsed, work_done, total))


def _arguments(argv: list[str]):
    """(parsed arguments, the overrides after `--`)."""
    extra = []
    if "--" in argv:
        cut = argv.index("--")
        argv, extra = argv[:cut], argv[cut + 1:]
    parser = OneLineParser(prog="python -m isli.evaluate.every", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", help="the run to evaluate (run id or folder); default: the best TGR run")
    parser.add_argument("--root", default="outputs", help="output_root holding the runs (default: outputs)")
    parser.add_argument("--shipped-root", default=str(SHIPPED_ROOT),
                        help="where the runs committed with the repository are, used when --root has none "
                             f"(default: {SHIPPED_ROOT})")
    parser.add_argument("--quick", action="store_true", help="a reduced version of every experiment")
    parser.add_argument("--only", nargs="+", metavar="NAME", help=f"only these experiments ({', '.join(EXPERIMENTS)})")
    parser.add_argument("--keep-going", action="store_true", help="run the remaining experiments after a failure")
    return parser.parse_args(argv), extra


def _report(results: list, names: list) -> int:
    """Print one line per experiment run and return the exit code."""
    print("\n[evaluate_all] results:")
    for name, code, wall, record in results:
        summary = record / "summary.json" if record else None
        status = json.loads(summary.read_text()).get("status") if summary and summary.exists() else None
        mark = "ok  " if code == 0 else "FAIL"
        print(f"  {mark} {name:<20} {wall:7.0f} s  {status or '-':<10} {record or '-'}")
    print(f"[evaluate_all] total: {sum(r[2] for r in results) / 60:.1f} min for {len(results)} experiment(s)")
    failed = [r for r in results if r[1] != 0]
    if failed:
        print(f"[evaluate_all] {len(failed)} experiment(s) failed: {', '.join(r[0] for r in failed)}", file=sys.stderr)
        codes = {r[1] for r in failed}  # one cause (a bad input: 2) keeps its code; mixed causes are 1
        return codes.pop() if len(codes) == 1 else 1
    if len(results) < len(names):
        return 1
    print("[evaluate_all] next: make figures", flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    args, extra = _arguments(list(sys.argv[1:] if argv is None else argv))
    try:
        names = list(args.only or EXPERIMENTS)
        unknown = [n for n in names if n not in EXPERIMENTS]
        if unknown:
            raise SelectionError(f"unknown experiment(s) {unknown}; allowed: {', '.join(EXPERIMENTS)}")
        if args.run:
            run = args.run
            print(f"[evaluate_all] evaluating run {run}", flush=True)
        else:
            run, message = choose_run(args.root, args.shipped_root)
            print(f"[evaluate_all] {message}", flush=True)
    except SelectionError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    chosen = None if any(o.startswith("eval.checkpoint=") for o in extra) else selected_checkpoint(run, args.root)
    if chosen:
        print(f"[evaluate_all] the checkpoint its {chosen} selection chose (eval.checkpoint={chosen}; "
              "-- eval.checkpoint=last for the last)", flush=True)
    plan, results = [], []
    for name in names:
        overrides = [f"+experiment={name}", f"run={run}", f"output_root={args.root}"]
        overrides += [f"eval.checkpoint={chosen}"] if chosen else []
        overrides += (QUICK_ALL + QUICK.get(name, []) if args.quick else []) + extra
        try:
            plan.append((name, overrides, *composed(overrides)))
        except Exception as err:  # a bad override or run: the child would fail the same way
            print(f"error: {name}: {err}", file=sys.stderr)
            results.append((name, 2, 0.0, None))
            if not args.keep_going:
                return _report(results, names)
    total = sum(work for *_, work in plan) or 1
    print(f"[evaluate_all] {len(plan)} experiments, in this order (share of the simulated work): "
          + ", ".join(f"{name} {work / total:.0%}" for name, *_, work in plan), flush=True)
    start, done = time.perf_counter(), []
    for name, overrides, record, _ in plan:
        print(f"\n[evaluate_all] python -m isli.evaluate {' '.join(overrides)}\n[evaluate_all]   -> {record}",
              flush=True)
        began = time.perf_counter()
        code = subprocess.run([sys.executable, "-m", "isli.evaluate", *overrides], env=dict(os.environ)).returncode
        results.append((name, code, time.perf_counter() - began, record))
        if code != 0 and not args.keep_going:
            break
        done.append(name)
        print(pace_line(done, plan, time.perf_counter() - start), flush=True)
    return _report(results, names)


if __name__ == "__main__":
    sys.exit(main())
