"""The trained run an evaluation reads: found by folder or run id, restored from its config and checkpoint."""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from isli.runs.paths import shown_path
from isli.runs.record import SHIPPED_ROOT, RunRecord, run_index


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
                        f"train runs under {str(output_root)!r}: {known}")
    plain = not set(str(run)) & set("*?[]")  # a run id, not a pattern
    shipped = sorted(SHIPPED_ROOT.glob(f"**/runs/{run}/summary.json")) if plain else []
    if shipped:  # a run committed with the repository is in no user index: name its folder
        raise EvalError(f"run={run!r} is not in the index under output_root={str(output_root)!r}; it is a run "
                        f"committed with the repository: run={shown_path(shipped[0].parent)}")
    raise EvalError(f"run={run!r} is neither a run folder nor a run id in the index under "
                    f"output_root={str(output_root)!r}; train runs there: {known}")


def param_shapes(net, env_config):
    """The shapes of one seed's network parameters for observations of `env_config` (nothing computed)."""
    import jax
    import jax.numpy as jnp

    from isli import env as isli_env

    obs, _ = jax.eval_shape(isli_env.reset, jax.random.PRNGKey(0), isli_env.make_params(env_config))
    seq = jax.tree_util.tree_map(lambda x: jax.ShapeDtypeStruct((1, 1, *x.shape), x.dtype), obs)
    starts = jax.ShapeDtypeStruct((1, 1), jnp.bool_)
    return jax.eval_shape(lambda s, st: net.init(jax.random.PRNGKey(0), net.initialize_carry(1), s, st), seq, starts)


def check_params(params, net, env_config) -> None:
    """Raise ValueError unless `params` (leading seed axis) has the tree and shapes of `net`'s parameters."""
    import jax

    want = param_shapes(net, env_config)
    have_tree, want_tree = jax.tree_util.tree_structure(params), jax.tree_util.tree_structure(want)
    if have_tree != want_tree:
        raise ValueError(f"parameter tree {have_tree} is not the network's {want_tree}")
    for (path, have), w in zip(jax.tree_util.tree_leaves_with_path(params), jax.tree_util.tree_leaves(want)):
        if tuple(have.shape[1:]) != tuple(w.shape):
            raise ValueError(f"{jax.tree_util.keystr(path)}: shape {tuple(have.shape[1:])}, the network's {tuple(w.shape)}")


def checkpoint_for(record: RunRecord, checkpoint: str) -> tuple[Path, int | None]:
    """(folder, step) of what eval.checkpoint names: the run's last checkpoint ("last"), one kept update count
    of it ("600"), or a selection of isli.train.select (its criterion's name)."""
    checkpoint = str(checkpoint)
    kept = record.saved_steps()
    if checkpoint == "last":
        return record.checkpoint_dir, None
    if checkpoint.isdigit():
        if int(checkpoint) not in kept:
            raise EvalError(f"eval.checkpoint = {checkpoint}: run {record.path.name} kept no checkpoint at that update; "
                            f"kept: {', '.join(map(str, kept)) or 'none'}")
        return record.checkpoint_dir, int(checkpoint)
    made = sorted(p.stem for p in record.selected_dir.glob("*.json")) if record.selected_dir.is_dir() else []
    if checkpoint not in made:
        raise EvalError(f"eval.checkpoint = {checkpoint!r}: run {record.path.name} has no such selection; allowed: "
                        f"last, a kept update ({', '.join(map(str, kept)) or 'none'}){''.join(', ' + m for m in made)} "
                        f"(make a selection with python -m isli.train.select {record.path} --criterion NAME)")
    return record.selected_dir / checkpoint, None


def _first_line(err: Exception, limit: int = 160) -> str:
    text = " ".join(str(err).split("\n")[0].split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def load_source(record: RunRecord, seeds=None, checkpoint: str = "last") -> Source:
    """Restore a trained run from its config and checkpoint alone: the network (isli.models) and its
    parameters for the chosen seeds (`checkpoint`: eval.checkpoint); the trainer is not rebuilt."""
    if not record.config_path.exists():
        raise EvalError(f"run folder {record.path} has no config.yaml: it is not a run record")
    ckpt_dir, step = checkpoint_for(record, checkpoint)
    if not record.saved_steps(ckpt_dir):
        raise EvalError(f"run {record.path.name} has no checkpoints under {ckpt_dir}: train it first "
                        f"(python -m isli.train ...), or pick a run whose checkpoints/ holds a saved step")
    import jax  # lazy, like every JAX-side import of the command line: a bad input fails before JAX loads

    from isli.config import typed
    from isli.models import make_actor_critic
    from isli.runs.checkpoint import restore_params

    container = record.read_config()
    cfg = typed(container)
    if cfg.arch is None:
        raise EvalError(f"run {record.path.name} has no arch in its config.yaml")
    net = make_actor_critic(cfg.arch, cfg.model)
    kept = record.saved_steps(ckpt_dir)
    try:
        params = restore_params(ckpt_dir, step)
    except Exception as err:  # damaged or cut-short files
        others = [k for k in kept if k != (kept[-1] if step is None else step)]
        raise EvalError(f"run {record.path.name}: checkpoint {kept[-1] if step is None else step} under {ckpt_dir} "
                        f"cannot be read, it may be damaged ({type(err).__name__}: {_first_line(err)}); kept steps "
                        f"that may still read: {', '.join(map(str, others)) or 'none'} (eval.checkpoint=STEP)") from None
    try:
        check_params(params, net, cfg.env)
    except Exception as err:  # a checkpoint of another code version or config
        raise EvalError(f"run {record.path.name}: its checkpoint does not restore into the network its "
                        f"config.yaml describes ({type(err).__name__}: {_first_line(err)})") from None
    num_seeds = int(jax.tree_util.tree_leaves(params)[0].shape[0])
    chosen = list(range(num_seeds)) if seeds is None else [int(s) for s in seeds]
    bad = [s for s in chosen if not 0 <= s < num_seeds]
    if not chosen or bad:
        raise EvalError(f"eval.seeds = {list(seeds) if seeds is not None else None}: the checkpoint holds "
                        f"seeds 0..{num_seeds - 1}")
    if chosen != list(range(num_seeds)):
        import numpy as np

        idx = np.asarray(chosen)
        params = jax.tree_util.tree_map(lambda x: x[idx], params)
    summary = record.read_summary()
    return Source(record=record, run_id=summary.get("run_id", record.path.name), cfg=cfg, container=container,
                  net=net, params=params, seeds=chosen, arch=cfg.arch.name,
                  preset=summary.get("preset", container.get("preset_name")),
                  train_num_agents=int(cfg.env.num_agents), train_v_max=float(cfg.env.v_max))
