"""The trained run an evaluation reads: found by folder or run id, restored from its config and checkpoint."""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from isli.tracking import RunRecord, run_index


class EvalError(ValueError):
    """A run or a setting the evaluation cannot use; the message names the bad value and what is allowed."""


# ------------------------------------------------------------------------------------------- the source run
@dataclass
class Source:
    """The trained run being evaluated: its record, config, network and parameters (leading seed axis)."""

    record: RunRecord
    run_id: str
    cfg: Any
    container: dict
    net: Any
    params: Any
    seeds: list
    arch: str
    preset: str
    train_num_agents: int
    train_v_max: float


def resolve_run(run: str, output_root: str | Path) -> RunRecord:
    """The run record that `run` names: a folder holding summary.json, or a run id in the index."""
    if run is None or str(run).strip() == "" or str(run) == "???":
        raise EvalError("no run given: add run=RUN_ID or run=PATH/TO/outputs/runs/RUN_ID "
                        "(`python -m isli.runs --job-type train` lists them)")
    path = Path(str(run))
    if (path / "summary.json").exists() or (path / "config.yaml").exists():
        return RunRecord(path)
    index = run_index(output_root)
    hits = index[index["run_id"] == str(run)] if len(index) else index
    if len(hits):
        return RunRecord(hits.iloc[-1]["path"])
    train = index[index["job_type"] == "train"]["run_id"].tolist() if len(index) else []
    known = ", ".join(train[-8:]) if train else "none"
    if path.is_absolute() or os.sep in str(run):
        raise EvalError(f"run={run!r}: no run folder there (it needs config.yaml and checkpoints/); "
                        f"train runs under {output_root!r}: {known}")
    raise EvalError(f"run={run!r} is neither a run folder nor a run id in the index under "
                    f"output_root={str(output_root)!r}; train runs there: {known}")


def load_source(record: RunRecord, seeds=None) -> Source:
    """Restore the checkpoint of a trained run: the network and its parameters for the chosen seeds."""
    if not record.config_path.exists():
        raise EvalError(f"run folder {record.path} has no config.yaml: it is not a run record")
    ckpt_dir = record.checkpoint_dir
    steps = [p for p in ckpt_dir.iterdir() if p.is_dir() and p.name.isdigit()] if ckpt_dir.is_dir() else []
    if not steps:
        raise EvalError(f"run {record.path.name} has no checkpoints under {ckpt_dir}: train it first "
                        f"(python -m isli.train ...), or pick a run whose checkpoints/ holds a saved step")
    import jax

    from isli.checkpoint import Checkpoints
    from isli.job import typed
    from isli.ppo import make_train, seed_keys

    container = record.read_config()
    cfg = typed(container)
    if cfg.arch is None:
        raise EvalError(f"run {record.path.name} has no arch in its config.yaml")
    setup, init, _ = make_train(cfg)
    like = jax.eval_shape(init, seed_keys(cfg.seed, cfg.num_seeds))
    ckpt = Checkpoints(ckpt_dir)
    try:
        runner = ckpt.restore(like)
    except Exception as err:  # a checkpoint of another code version or config
        raise EvalError(f"run {record.path.name}: its checkpoint does not restore into the network its "
                        f"config.yaml describes ({type(err).__name__}: {str(err)[:300]})") from None
    finally:
        ckpt.close()
    params = runner.train_state.params
    num_seeds = int(jax.tree_util.tree_leaves(params)[0].shape[0])
    chosen = list(range(num_seeds)) if seeds is None else [int(s) for s in seeds]
    bad = [s for s in chosen if not 0 <= s < num_seeds]
    if not chosen or bad:
        raise EvalError(f"eval.seeds = {list(seeds) if seeds is not None else None}: the checkpoint holds "
                        f"seeds 0..{num_seeds - 1}")
    if chosen != list(range(num_seeds)):
        idx = np.asarray(chosen)
        params = jax.tree_util.tree_map(lambda x: x[idx], params)
    summary = record.read_summary()
    return Source(record=record, run_id=summary.get("run_id", record.path.name), cfg=cfg, container=container,
                  net=setup.net, params=params, seeds=chosen, arch=cfg.arch.name,
                  preset=summary.get("preset", container.get("preset_name")),
                  train_num_agents=int(cfg.env.num_agents), train_v_max=float(cfg.env.v_max))
