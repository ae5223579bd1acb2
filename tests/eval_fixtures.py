"""Helpers for the evaluation tests: a run record with a checkpoint, made without training.

`make_checkpoint_run` writes what `isli.train.cli` leaves behind (config.yaml, summary.json with status
completed, an orbax checkpoint of the whole vmapped RunnerState) with the network's initial
parameters (and zeros for the env and optimizer state, which an evaluation never reads): the
evaluation code cannot tell it from a trained run, and it takes seconds instead of the minutes a
smoke training needs on two busy cores.
"""
from __future__ import annotations

import functools
import os
import time
from pathlib import Path

from hydra import compose, initialize_config_dir

from isli.config import register_configs, to_container

ROOT = Path(__file__).resolve().parents[1]
SMALL = ("preset=smoke", "logger=none", "progress=false", "ppo.bootstrap_truncation=false",
         "ppo.num_envs=2", "ppo.num_minibatches=1")


def make_checkpoint_run(output_root: Path, overrides=(), final_return: float = -10.0) -> Path:
    """A completed TGR 'training' run (initial parameters) under output_root/runs; returns its folder."""
    import jax
    import jax.numpy as jnp

    from isli.runs.checkpoint import Checkpoints
    from isli.config import typed
    from isli.train.ppo import init_runner
    from isli.train.setup import make_setup, seed_keys
    from isli.runs.machine import machine_description
    from isli.runs.record import RunRecord, run_id_for

    register_configs()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=["+arch=tgr", *SMALL, f"output_root={output_root}", *overrides])
    container = to_container(cfg)
    cfg = typed(container)
    run_id = run_id_for(container)
    record = RunRecord(Path(output_root) / "runs" / run_id)
    setup = make_setup(cfg)
    keys = seed_keys(cfg.seed, cfg.num_seeds)
    # The runner's structure without compiling the init program (most of a minute on 2 busy cores);
    # only the network parameters matter to an evaluation, the rest is zeros of the right shapes.
    like = jax.eval_shape(jax.vmap(functools.partial(init_runner, setup)), keys)
    runners = jax.tree_util.tree_map(lambda s: jnp.zeros(s.shape, s.dtype), like)
    params = initial_params(setup.net, keys, jax.tree_util.tree_map(lambda x: x[0], runners.obs))
    runners = runners._replace(train_state=runners.train_state.replace(params=params))
    ckpt = Checkpoints(record.checkpoint_dir)
    ckpt.save(1, runners)
    ckpt.close()
    record.write_config(container)
    record.update_summary(run_id=run_id, job_type="train", status="completed", arch="tgr", preset=cfg.preset_name,
                          num_seeds=cfg.num_seeds, created=time.time(), machine=machine_description(),
                          final_return=final_return, env_steps=0, error=None, sweep=None)
    return record.path


def initial_params(net, keys, obs):
    """The network's initial parameters, one set per key (a leading seed axis), for a batch of observations
    `obs` (B, ...): what a training starts from, without compiling the training."""
    import jax
    import jax.numpy as jnp

    batch = jax.tree_util.tree_leaves(obs)[0].shape[0]
    sequence = jax.tree_util.tree_map(lambda x: x[None], obs)  # (1, B, ...)
    carry = net.initialize_carry(batch)
    return jax.jit(jax.vmap(lambda k: net.init(k, carry, sequence, jnp.ones((1, batch), bool))))(keys)


EPISODE_STEPS = 32  # the fixture run's env.max_steps: every test episode is this long


_SESSION: dict = {}  # one cache folder and one run per test session, whichever test module asks first


def session_jax_cache(tmp_path_factory):
    """The session's persistent XLA cache (set up by conftest.py for this process and every subprocess)."""
    if "cache" not in _SESSION:
        path = Path(os.environ.get("ISLI_JAX_CACHE") or tmp_path_factory.mktemp("jax_cache"))
        os.environ["ISLI_JAX_CACHE"] = str(path)
        _SESSION["cache"] = path
    return _SESSION["cache"]


def session_trained(tmp_path_factory):
    """(output_root, run folder) of a completed 2-seed TGR run with a checkpoint and 32-step episodes."""
    session_jax_cache(tmp_path_factory)
    if "trained" not in _SESSION:
        root = tmp_path_factory.mktemp("evalroot")
        _SESSION["trained"] = (root, make_checkpoint_run(root, ["num_seeds=2", f"env.max_steps={EPISODE_STEPS}"]))
    return _SESSION["trained"]
