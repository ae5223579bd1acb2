"""One training job: find or create its run record, resume from its checkpoint, train in jitted
chunks, and leave metrics, a summary and checkpoints behind. `isli.train.cli` calls `run_training`
in-process for a single run, and `run_job_file` (`python -m isli.train --job CONFIG.yaml`) in a fresh process for each
job of a multirun (so no JAX state or memory carries from one job to the next).
"""
from __future__ import annotations

import logging
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from isli.config import IsliConfig, to_container, typed
from isli.runs.cli import outcome
from isli.runs.exit_codes import ExitCode
from isli.runs.lifecycle import Lifecycle, run_lifecycle
from isli.runs.progress import Progress
from isli.runs.paths import portable_path
from isli.runs.machine import machine_description
from isli.runs.record import RunRecord, run_id_for
from isli.runs.stops import raise_if_stopped
from isli.train.checks import CheckedConfig, checked
from isli.train.heldout import probe_due
from isli.train.select import select_after

FINAL_FRACTION = 0.1  # final metrics average the last 10% of updates (at least one)
logging.getLogger("absl").setLevel(logging.WARNING)  # orbax logs every save at INFO


class NonFiniteLoss(FloatingPointError):
    """Training produced NaN or inf; the run is marked failed instead of continuing silently."""


def chunk_rows(metrics: dict, first_update: int, steps_per_update: int, elapsed: float,
               wall_start: float) -> pd.DataFrame:
    """Metrics of one chunk (leaves (seeds, updates)) as rows: one per update and seed."""
    arrays = {k: np.asarray(v) for k, v in metrics.items()}
    num_seeds, num_updates = next(iter(arrays.values())).shape
    frame = pd.DataFrame({k: v.reshape(-1) for k, v in arrays.items()})
    frame.insert(0, "seed", np.repeat(np.arange(num_seeds), num_updates))
    updates = first_update + np.tile(np.arange(num_updates), num_seeds)
    frame.insert(0, "update", updates)
    frame.insert(2, "env_steps", (updates + 1) * steps_per_update)
    frame["steps_per_sec"] = num_seeds * num_updates * steps_per_update / max(elapsed, 1e-9)
    frame["wall_time_s"] = wall_start + elapsed
    frame["load_avg_1m"] = os.getloadavg()[0]  # every speed figure is read beside the load it ran under
    return frame


def check_finite(rows: pd.DataFrame) -> None:
    """Fail loudly on the first NaN/inf loss, naming the update and the seed."""
    losses = rows[["loss_total", "loss_value", "loss_actor"]].to_numpy()
    bad = ~np.isfinite(losses).all(axis=1)
    if bad.any():
        first = rows[bad].iloc[0]
        raise NonFiniteLoss(
            f"non-finite loss at update {int(first['update'])}, seed {int(first['seed'])}: "
            f"loss_total={first['loss_total']}, loss_value={first['loss_value']}; try a lower ppo.lr"
        )


def final_window(metrics: pd.DataFrame) -> pd.DataFrame:
    """The rows of one run's metrics that its final numbers average: the last FINAL_FRACTION of updates.

    Updates in which no episode ended log NaN and are left out. A seed whose last updates all ended
    none (a short run: the last update may end none) falls back to its last update that ended some.
    """
    last = metrics["update"].max()
    window = max(1, math.ceil((last + 1) * FINAL_FRACTION))
    ended = metrics.dropna(subset=["episode_return"]).sort_values("update")
    tail = ended[ended["update"] > last - window]
    fallback = ended[~ended["seed"].isin(tail["seed"])].groupby("seed").tail(1)
    return pd.concat([tail, fallback])


def final_metrics(metrics: pd.DataFrame) -> dict:
    """The summary's final numbers: per-seed means over `final_window`, then across seeds."""
    per_seed = final_window(metrics).groupby("seed")[["episode_return", "leader_share", "episode_length"]].mean()
    per_seed = per_seed.reindex(sorted(metrics["seed"].unique()))
    out = {
        "final_return": float(np.nanmean(per_seed["episode_return"])) if per_seed["episode_return"].notna().any() else None,
        "final_return_per_seed": [None if np.isnan(x) else float(x) for x in per_seed["episode_return"]],
        "final_leader_share": float(np.nanmean(per_seed["leader_share"])) if per_seed["leader_share"].notna().any() else None,
        "env_steps": int(metrics["env_steps"].max()),
    }
    return out


def run_training(cfg: CheckedConfig | IsliConfig | DictConfig | dict, overrides: str = "",
                 hydra_dir: str | None = None) -> dict:
    """Train (or resume, or skip) the run this config identifies; return its summary. From here on the config
    is the typed IsliConfig (isli.config.typed) down to the compiled programs; its plain dict is what the record
    stores and the run id hashes. A CheckedConfig (isli.train.checks.checked, what the command line passes) is
    not checked again; any other form is checked here, before any record exists.

    ValueError (a config that cannot train: no record is written), RunBusy (another process holds the run),
    RunFailed (the run started and failed: its record says so), or KeyboardInterrupt.
    """
    if isinstance(cfg, CheckedConfig):
        cfg, container = cfg.config, to_container(cfg.config)
    else:  # checked before any record exists: a rejected config leaves nothing behind
        container = to_container(cfg)
        cfg = checked(cfg if isinstance(cfg, IsliConfig) else typed(container)).config
    run_id = run_id_for(container)
    record = RunRecord(Path(cfg.output_root) / "runs" / run_id)
    with run_lifecycle(record, wait=cfg.wait) as life:  # one process per run folder
        previous = record.read_summary()
        if previous.get("status") == "completed":
            if not cfg.resume:  # a finished run's data is never overwritten
                raise ValueError(f"resume=false, but run {run_id} is already completed in {record.path}; "
                                 "delete that folder to train it again, or change the seed")
            print(f"[isli] run {run_id} is already completed: nothing to train ({record.path})", flush=True)
            summary = previous
        else:
            record.write_config(container)
            life.start(run_id=run_id, job_type="train", arch=cfg.arch.name, sweep=cfg.sweep_name,
                       preset=cfg.preset_name, num_seeds=cfg.num_seeds, overrides=overrides,
                       created=previous.get("created", time.time()), machine=machine_description(),
                       hydra_dir=portable_path(hydra_dir, cfg.output_root))
            summary = _train(cfg, container, life, run_id, overrides)
    if summary is not previous:  # outside the lifecycle, as the selection: neither can mark the finished run failed
        print(closing_line(summary, record.path), flush=True)
    select_after(cfg, record.path)
    return summary


def closing_line(summary: dict, path: Path) -> str:
    """What a finished training says last, progress or not: its status, its figures, its record, the next command."""
    def shown(key: str, text: str) -> str:  # None (no episode ended in the final window) and nan say nothing
        value = summary.get(key)
        return text.format(value) if isinstance(value, (int, float)) and value == value else ""

    return (f"[isli] run {summary.get('run_id')} {summary.get('status')}: "
            f"{shown('env_steps', '{:,} env steps per seed')}{shown('final_return', ', final return {:.2f}')}"
            f"{shown('final_leader_share', ', final leader share {:.3f}')}; record {path}; "
            f"next: python -m isli.evaluate +experiment=confidence_n19 run={path}")


def _resume(cfg, record, checkpoints, fresh, num_updates: int):
    """(runners, updates done, metrics so far, wall time so far): the last checkpoint's state with the metrics
    cut back to it, or the fresh runners and no metrics."""
    done = 0
    runners = fresh
    if cfg.resume and checkpoints.latest_step() is not None:
        runners = checkpoints.restore(fresh)
        done = int(np.asarray(runners.update)[0])
        record.truncate_metrics(done)
        print(f"[isli] resuming {record.path.name} from update {done}/{num_updates}", flush=True)
    else:
        record.truncate_metrics(0)
    metrics = record.read_metrics()
    wall = float(metrics["wall_time_s"].max()) if metrics is not None and len(metrics) else 0.0
    return runners, done, metrics, wall


def _heldout_probe(cfg, setup):
    """probed(rows, runners, done, n) -> rows: a chunk's rows with the held-out probe's columns
    (isli.train.heldout), its numbers on the chunk's last update when a probe is due and NaN elsewhere (every
    row carries the columns, so the parquet schema holds); the rows unchanged when train.heldout_every_updates
    is 0."""
    import jax

    from isli.train.heldout import make_heldout

    every = cfg.train.heldout_every_updates
    if every <= 0:
        return lambda rows, runners, done, n: rows
    probe = make_heldout(setup, cfg.seed, cfg.train.heldout_num_agents, cfg.train.heldout_v_max,
                         cfg.train.heldout_episodes)

    def probed(rows, runners, done, n):
        rows = rows.assign(heldout_argmax_q=np.nan, heldout_leader_share=np.nan, heldout_s=np.nan)
        if not probe_due(done, n, every, setup.num_updates):
            return rows
        start = time.perf_counter()
        scores = jax.device_get(probe(runners.train_state.params))
        last = rows["update"] == done - 1
        for name, per_seed in scores.items():
            rows.loc[last, name] = np.asarray(per_seed)[rows.loc[last, "seed"].to_numpy()]
        rows.loc[last, "heldout_s"] = time.perf_counter() - start
        return rows

    return probed


def _log_to_wandb(wandb_run, rows) -> None:
    """One wandb step per update: the chunk's rows averaged over seeds."""
    means = rows.groupby("update").mean(numeric_only=True)
    for update, row in means.iterrows():
        wandb_run.log({k: float(v) for k, v in row.items() if k != "seed"}, step=int(update))


def _train(cfg, container: dict, life: Lifecycle, run_id: str, overrides: str) -> dict:
    """The chunked training loop of a started run: resume, train, log, checkpoint, finish."""
    import jax  # imported here so that config errors above never wait for JAX

    from isli.runs.checkpoint import Checkpoints
    from isli.runs.jax_cache import enable_compilation_cache
    from isli.train.ppo import make_train
    from isli.train.setup import seed_keys
    from isli.runs.wandb_log import WandbRun

    record = life.record
    enable_compilation_cache()
    checkpoints = wandb_run = progress = None
    exit_code = 1
    try:
        setup, init, chunk = make_train(cfg)
        record.update_summary(num_updates=setup.num_updates)
        steps_per_update = setup.ppo.num_envs * setup.ppo.num_steps
        wandb_run = WandbRun(
            cfg.logger, record.path, run_id, "train", cfg.sweep_name,
            [cfg.arch.name, cfg.preset_name] + [o for o in overrides.split() if "=" in o], container,
        )
        checkpoints = Checkpoints(record.checkpoint_dir, keep=cfg.train.keep_checkpoints,
                                  keep_every=cfg.train.keep_every_updates)
        runners, done, metrics, wall = _resume(cfg, record, checkpoints, init(seed_keys(cfg.seed, cfg.num_seeds)),
                                               setup.num_updates)
        raise_if_stopped()  # a Ctrl-C during the init program's compilation
        progress = Progress(cfg.progress, setup.num_updates * steps_per_update, done * steps_per_update, run_id,
                            num_seeds=cfg.num_seeds, every_s=cfg.train.progress_every_s)
        chunks_done = 0
        probed = _heldout_probe(cfg, setup)
        while done < setup.num_updates:
            n = min(cfg.train.updates_per_chunk, setup.num_updates - done)
            start = time.perf_counter()
            runners, chunk_metrics = chunk(runners, n)
            chunk_metrics = jax.device_get(chunk_metrics)
            raise_if_stopped()  # a Ctrl-C while this chunk compiled or ran: stop before recording it
            elapsed = time.perf_counter() - start
            rows = chunk_rows(chunk_metrics, done, steps_per_update, elapsed, wall)
            check_finite(rows)
            wall += elapsed
            done += n
            rows = probed(rows, runners, done, n)
            chunks_done += 1
            # metrics first, checkpoint second: a kill in between leaves rows that a resume truncates
            metrics = record.append_metrics(rows)
            if chunks_done % cfg.train.checkpoint_every_chunks == 0 or done == setup.num_updates:
                checkpoints.save(done, runners)
            life.beat(updates_done=done)
            _log_to_wandb(wandb_run, rows)
            ended = rows["episode_return"].notna().any()
            progress.update(done * steps_per_update, n * steps_per_update, elapsed, compiled=chunks_done == 1,
                            mean_return=float(np.nanmean(rows["episode_return"])) if ended else float("nan"))
        finals = final_metrics(metrics)
        summary = life.finish(wall_time_s=wall, **finals)
        wandb_run.summary(finals)
        exit_code = 0
        return summary
    finally:
        if progress is not None:
            progress.close()
        if checkpoints is not None:
            checkpoints.close()
        if wandb_run is not None:
            wandb_run.finish(exit_code=exit_code)


def run_job_file(path: str | None, overrides: str = "") -> int:
    """`python -m isli.train --job CONFIG.yaml [OVERRIDES]`: one multirun job in a fresh process."""
    from isli.runs.launch import missing_job_file

    if missing_job_file("isli.train", path):
        return int(ExitCode.USAGE)
    container: Any = OmegaConf.to_container(OmegaConf.load(path))
    return int(outcome(lambda: run_training(container, overrides=overrides, hydra_dir=str(Path(path).parent))))
