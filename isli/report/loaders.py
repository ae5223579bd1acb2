"""The loaders of `make figures`: each finds one figure's inputs through the run index and returns
(keyword arguments of its draw function, the runs it used), or raises MissingInputs naming the command
that makes them."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from isli.runs.best import best_train_run
from isli.runs.paths import shown_path
from isli.runs.record import SHIPPED_ROOT, read_parquet_file, run_index, source_folder
from isli.report.frames import (check_trajectory, condition_references, disconnection_event, headline_rate,
                                 learned_isli)
from isli.report.probe import probe_point
from isli.report.recipes import encoder_comparison, label_runs_by_recipe, read_config

# Where one recorded episode is wanted, eval experiments are searched in this order.
CONFIDENCE_EXPERIMENTS = ("confidence_n19", "confidence_n19_fast")  # one confidence-histogram figure each
# The episode figures draw the first that recorded one: the headline 20 Hz episode before the 5 Hz one.
EPISODE_EXPERIMENTS = ("generalization", "confidence_n19", "confidence_n19_fast", "baselines", "control_rate_5hz",
                       "disconnection")
RELIABILITY_EXPERIMENTS = ("confidence_n19", "confidence_n19_fast", "baselines", "generalization")
# The commands that produce each kind of input (the Makefile's front door where it has a target).
SWEEP_COMMANDS = {"arch_comparison": "make sweep-arch", "grid_search": "make sweep-grid"}
TRAIN_COMMAND = "make train"
EVAL_COMMANDS = {"generalization": "make generalize"}


def eval_command(experiment: str, run=None) -> str:
    """The command that makes the eval run of one experiment, on `run` (a train run's folder) when it is known:
    `python -m isli.evaluate` needs `run=`, so a hint without it could not be run as printed."""
    if experiment in EVAL_COMMANDS:
        return EVAL_COMMANDS[experiment]
    where = ""
    if run is not None and not (isinstance(run, float) and run != run):
        where = f" run={shown_path(str(run))}"
    return f"python -m isli.evaluate +experiment={experiment}{where}"


class MissingInputs(Exception):
    """A figure's inputs are absent; the message names what is missing and the command that makes it."""


# ---------------------------------------------------------------------------------------------
# Choosing runs from the index
# ---------------------------------------------------------------------------------------------

def _select(index: pd.DataFrame, **equal) -> pd.DataFrame:
    """Rows of the index whose columns equal the given values (no rows if a column is absent)."""
    mask = pd.Series(True, index=index.index)
    for col, value in equal.items():
        if col not in index:
            return index.iloc[0:0]
        mask &= index[col].eq(value)
    return index[mask]


def _mtime(path) -> float:
    try:
        return Path(path).stat().st_mtime
    except (OSError, TypeError):
        return -np.inf


def _ordered(runs: pd.DataFrame) -> pd.DataFrame:
    """Oldest first: by `created` if the index has it, else by folder mtime, else index order."""
    if "created" in runs and runs["created"].notna().any():
        return runs.sort_values("created", kind="stable", na_position="first")
    key = runs["path"].map(_mtime) if "path" in runs else pd.Series(0.0, index=runs.index)
    return runs.assign(_m=key).sort_values("_m", kind="stable").drop(columns="_m")


def _has(row, *files: str) -> list[str]:
    """The files of `files` missing from the run folder of `row`."""
    folder = Path(str(row["path"])) if "path" in row and pd.notna(row["path"]) else None
    return [f for f in files if folder is None or not (folder / f).is_file()]


def best_eval_command(index: pd.DataFrame, experiment: str) -> str:
    """'`python -m isli.evaluate +experiment=NAME run=FOLDER` (the best TGR run, ID)', as a hint prints it: the run
    `make evaluate` takes (isli.evaluate.every.choose_run), not an arch comparison's other encoders."""
    best, on = best_train_run(index, arch="tgr"), "the best TGR run"
    if best is None:  # no TGR run trained here: the prober committed with the repository (`make evaluate`'s fallback)
        best, on = best_train_run(run_index(SHIPPED_ROOT), arch="tgr"), "the shipped prober"
    on = f" ({on}, {best['run_id']})" if best is not None else ""
    return f"`{eval_command(experiment, best['path'] if best is not None else None)}`{on}"


def latest_eval_run(index: pd.DataFrame, experiment: str, *files: str) -> pd.Series:
    """The latest completed eval run of `experiment` whose folder holds all of `files`."""
    runs = _select(index, job_type="eval", status="completed", experiment=experiment)
    if runs.empty:
        raise MissingInputs(f"no completed eval run of {experiment} — run {best_eval_command(index, experiment)}")
    runs = _ordered(runs)
    for _, row in runs.iloc[::-1].iterrows():
        if not _has(row, *files):
            return row
    latest = runs.iloc[-1]
    raise MissingInputs(f"eval run {latest['run_id']} ({experiment}) has no {', '.join(_has(latest, *files))}"
                        f" — run `{eval_command(experiment, source_folder(latest['path'], latest))}`")


def _read_parquet(row, name: str, **assign) -> pd.DataFrame:
    return read_parquet_file(Path(str(row["path"])) / name).assign(**assign)


# ---------------------------------------------------------------------------------------------
# Loaders: index -> (keyword arguments of the figure function, the index rows used)
# ---------------------------------------------------------------------------------------------

Loaded = tuple[dict, pd.DataFrame]


def load_return_curves(index: pd.DataFrame) -> Loaded:
    """Train runs labelled sweep arch_comparison, else the runs of one recipe trained with several encoders (today's
    sweep, which carries no label: isli.report.recipes.encoder_comparison), else every train run; not failed ones,
    metrics concatenated, each row with its recipe's label (isli.report.recipes: seeds of one recipe share it).
    Only completed runs are drawn (a run still training would count as a seed over the steps it has reached); the
    others are named in "unfinished"."""
    train = _select(index, job_type="train")
    if "status" in train:
        train = train[train["status"] != "failed"]
    runs, source = _select(train, sweep="arch_comparison"), "sweep arch_comparison"
    if runs.empty:
        runs, source = encoder_comparison(train), "encoder comparison at one recipe"
    if runs.empty:
        runs, source = train, "every train run under the root"
    unfinished = sorted(runs.loc[runs["status"] != "completed", "run_id"]) if "status" in runs else []
    runs = runs[runs["status"] == "completed"] if "status" in runs else runs
    if runs.empty and unfinished:
        raise MissingInputs(f"no completed train run yet ({', '.join(unfinished)} still to finish)")
    if runs.empty:
        raise MissingInputs(f"no runs of sweep arch_comparison (nor other train runs that did not fail) — run `{SWEEP_COMMANDS['arch_comparison']}`")
    runs = runs[[not _has(r, "metrics.parquet") for _, r in runs.iterrows()]]
    if runs.empty:
        raise MissingInputs(f"no metrics.parquet in the train runs ({source}) — run `{SWEEP_COMMANDS['arch_comparison']}`")
    recipes = label_runs_by_recipe(runs)
    metrics = pd.concat([_read_parquet(r, "metrics.parquet", run_id=r["run_id"], arch=r["arch"],
                                       recipe=recipes[r["run_id"]], probe=probe_point(r["path"]))
                         for _, r in runs.iterrows()], ignore_index=True)
    if metrics["episode_return"].isna().all():
        raise MissingInputs(f"the train runs ({source}) logged no episode_return yet — run `{SWEEP_COMMANDS['arch_comparison']}`")
    return {"metrics": metrics, "source": source, "unfinished": unfinished}, runs


def load_targeting_curves(index: pd.DataFrame) -> Loaded:
    """Completed train runs whose metrics log the leader share and the argmax-q accuracy, each row with its recipe's
    label."""
    train = _select(index, job_type="train")
    if "status" in train:
        train = train[train["status"] == "completed"]
    runs = train[[not _has(r, "metrics.parquet") for _, r in train.iterrows()]] if len(train) else train
    frames = []
    for _, r in runs.iterrows():
        m = _read_parquet(r, "metrics.parquet", run_id=r["run_id"])
        if "argmax_correct" in m:
            num_agents = (read_config(r["path"]).get("env") or {}).get("num_agents", np.nan)
            frames.append((r, m.assign(num_agents=num_agents)))
    if not frames:
        raise MissingInputs(f"no train run logged argmax_correct yet — run `{TRAIN_COMMAND}`")
    used = pd.DataFrame([r for r, _ in frames])
    recipes = label_runs_by_recipe(used)
    metrics = pd.concat([m.assign(label=recipes[str(r["run_id"])]) for r, m in frames], ignore_index=True)
    return {"metrics": metrics}, used


def load_grid_search(index: pd.DataFrame) -> Loaded:
    """Every train run of sweep grid_search (any status) and the metrics of those that have them."""
    runs = _select(index, job_type="train", sweep="grid_search")
    if runs.empty:
        raise MissingInputs(f"no runs of sweep grid_search — run `{SWEEP_COMMANDS['grid_search']}`")
    frames = [_read_parquet(r, "metrics.parquet", run_id=r["run_id"])
              for _, r in runs.iterrows() if not _has(r, "metrics.parquet")]
    metrics = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    return {"runs": runs, "metrics": metrics}, runs


def load_generalization(index: pd.DataFrame) -> Loaded:
    """The learned prober's rows of surface.parquet in the latest completed generalization eval (the record also
    holds the oracle's and the classifier's, which a mean over the grid point would mix in)."""
    run = latest_eval_run(index, "generalization", "surface.parquet")
    surface = learned_isli(_read_parquet(run, "surface.parquet"))
    if surface.empty:
        raise MissingInputs(f"surface.parquet of eval run {run['run_id']} has no rows of the learned prober — run "
                            f"`{eval_command('generalization')}`")
    return {"surface": surface}, run.to_frame().T


def load_confidence(index: pd.DataFrame, experiment: str) -> Loaded:
    """The learned prober's episodes in the latest completed eval of `experiment`."""
    from isli.runs.record import RunRecord

    run = latest_eval_run(index, experiment, "episodes.parquet")
    episodes = _read_parquet(run, "episodes.parquet")
    if "experiment" in episodes and (episodes["experiment"] == experiment).any():
        episodes = episodes[episodes["experiment"] == experiment]
    episodes = learned_isli(episodes)
    if episodes.empty:
        raise MissingInputs(f"eval run {run['run_id']} has no episodes of the learned prober — run `{eval_command(experiment)}`")
    estimator = ((read_config(run["path"]).get("eval") or {}).get("estimator") or {})
    summary = RunRecord(run["path"]).read_summary()
    return {"episodes": episodes, "experiment": experiment, "posterior": estimator.get("mode"),
            "references": condition_references(summary.get("conditions") or []),
            # the paper's figure lives once, in experiments/<name>.yaml, and each eval summary carries it
            "paper_accuracy": summary.get("paper_accuracy")}, run.to_frame().T


def _concat_runs(runs, name: str, select=None) -> pd.DataFrame:
    """One table from the file `name` of every run (each filtered by `select`), labelled with its experiment."""
    frames = []
    for r in runs:
        frame = _read_parquet(r, name)
        frame = select(frame) if select is not None else frame
        frames.append(frame if "experiment" in frame else frame.assign(experiment=r["experiment"]))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def _latest_with(index: pd.DataFrame, experiments, *files: str) -> list[pd.Series]:
    """The latest completed eval run holding `files`, for each experiment that has one, in order."""
    found = []
    for exp in experiments:
        try:
            found.append(latest_eval_run(index, exp, *files))
        except MissingInputs:
            continue
    return found


def load_posterior_timeline(index: pd.DataFrame) -> Loaded:
    """Recorded posteriors of every eval experiment but disconnection (the figure picks N = 8 or the smallest)."""
    exps = [e for e in EPISODE_EXPERIMENTS if e != "disconnection"]
    runs = _latest_with(index, exps, "posterior.parquet")
    posterior = _concat_runs(runs, "posterior.parquet")
    if posterior.empty:
        raise MissingInputs(f"no eval run with a recorded posterior.parquet ({', '.join(exps)}) — "
                            f"run `{eval_command('generalization')}`")
    return {"posterior": posterior}, pd.DataFrame(runs)


def load_disconnection(index: pd.DataFrame) -> Loaded:
    """posterior.parquet and meta.json of the latest completed disconnection eval."""
    run = latest_eval_run(index, "disconnection", "posterior.parquet", "meta.json")
    posterior = _read_parquet(run, "posterior.parquet")
    meta = json.loads((Path(str(run["path"])) / "meta.json").read_text())
    if "experiment" in posterior and (posterior["experiment"] == "disconnection").any():
        posterior = posterior[posterior["experiment"] == "disconnection"]
    if posterior.empty:
        raise MissingInputs(f"posterior.parquet of eval run {run['run_id']} is empty — run `{eval_command('disconnection')}`")
    first = posterior[posterior["episode"] == posterior["episode"].iloc[0]]
    if disconnection_event(first, meta)[0] is None:
        raise MissingInputs(f"eval run {run['run_id']}: meta.json has no hide_time_s and no agent turns "
                            f"invisible — run `{eval_command('disconnection')}`")
    return {"posterior": posterior, "meta": meta}, run.to_frame().T


def load_trajectory(index: pd.DataFrame) -> Loaded:
    """trajectory.npz of the first eval experiment (in EPISODE_EXPERIMENTS order) that recorded one."""
    runs = _latest_with(index, EPISODE_EXPERIMENTS, "trajectory.npz")
    if not runs:
        raise MissingInputs(f"no eval run with a trajectory.npz ({', '.join(EPISODE_EXPERIMENTS)}) — "
                            f"run `{eval_command('generalization')}`")
    run = runs[0]
    with np.load(Path(str(run["path"])) / "trajectory.npz") as npz:
        traj = {k: npz[k] for k in npz.files}
    try:
        check_trajectory(traj)
    except KeyError as err:
        raise MissingInputs(f"trajectory.npz of eval run {run['run_id']}: {err.args[0]} — "
                            f"run `{eval_command(str(run['experiment']))}`") from None
    return {"traj": traj}, run.to_frame().T


def load_reliability(index: pd.DataFrame) -> Loaded:
    """The summary's own reliability table (reliability.parquet) of the learned prober in the paper setting at
    the headline rate, for each experiment in RELIABILITY_EXPERIMENTS: the figure draws what the summary scored."""
    runs = _latest_with(index, RELIABILITY_EXPERIMENTS, "reliability.parquet")
    tables = _concat_runs(runs, "reliability.parquet", headline_rate)
    if tables.empty:
        raise MissingInputs(f"no reliability table of the learned prober ({', '.join(RELIABILITY_EXPERIMENTS)}) — "
                            f"run {best_eval_command(index, 'confidence_n19')}")
    return {"tables": tables}, pd.DataFrame(runs)


def load_baselines(index: pd.DataFrame) -> Loaded:
    """episodes.parquet of the latest completed baselines eval (every prober and env setting)."""
    run = latest_eval_run(index, "baselines", "episodes.parquet")
    episodes = _read_parquet(run, "episodes.parquet")
    if "experiment" in episodes and (episodes["experiment"] == "baselines").any():
        episodes = episodes[episodes["experiment"] == "baselines"]
    if episodes.empty:
        raise MissingInputs(f"episodes.parquet of eval run {run['run_id']} is empty — run `{eval_command('baselines')}`")
    return {"episodes": episodes}, run.to_frame().T
