"""Checkpoints of the whole runner state through orbax, one step per saved PPO update count."""
from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import jax
import numpy as np
import orbax.checkpoint as ocp

SAVE_WAIT_WARNING = "Waiting for previous save to complete"
COMMIT_MARKER = "commit_success.txt"  # orbax's marker of a finished step: it reads whether the file exists, not its text


class _NoSaveWaitWarning(logging.Filter):
    """Orbax counts our own `wait_until_finished` after each save as "waiting for the previous save" and
    warns on every save that followed one slower than 1 s: a message about a wait we chose, once per chunk."""

    def filter(self, record: logging.LogRecord) -> bool:
        return SAVE_WAIT_WARNING not in record.getMessage()


logging.getLogger("absl").addFilter(_NoSaveWaitWarning())


class Checkpoints:
    """Save and restore a pytree under `directory`; keeps the newest `keep` steps, and every step that is a
    multiple of `keep_every` (0: none), the candidates isli.train.select chooses among."""

    def __init__(self, directory: str | Path, keep: int = 2, keep_every: int = 0):
        self.directory = Path(directory).absolute()
        options = ocp.CheckpointManagerOptions(max_to_keep=max(1, keep), create=True,
                                               keep_period=int(keep_every) if keep_every > 0 else None)
        self._manager = ocp.CheckpointManager(self.directory, options=options)

    def latest_step(self) -> int | None:
        return self._manager.latest_step()

    def save(self, step: int, tree: Any) -> None:
        """Write synchronously: a checkpoint that returns is on disk."""
        self._manager.save(int(step), args=ocp.args.StandardSave(tree), force=True)
        self._manager.wait_until_finished()
        self._portable_markers(int(step))

    def _portable_markers(self, step: int) -> None:
        """Orbax writes the absolute folder of the step into its markers; name it from the run folder instead, so
        that a record committed or copied elsewhere holds no folder of the machine that made it."""
        run = self.directory.parent
        for marker in (self.directory / str(step)).rglob(COMMIT_MARKER):
            marker.write_text(f"Checkpoint commit was successful to {marker.parent.relative_to(run)}")

    def restore(self, like: Any, step: int | None = None) -> Any:
        """Restore into the structure, shapes and dtypes of `like` (a live pytree). A leaf of `like` that the
        checkpoint lacks (a state field added after it was written) keeps `like`'s value: its fresh start."""
        step = self.latest_step() if step is None else step
        if step is None:
            raise FileNotFoundError(f"no checkpoint under {self.directory}")
        abstract = jax.tree_util.tree_map(ocp.utils.to_shape_dtype_struct, like)
        try:
            return uncommitted(self._manager.restore(step, args=ocp.args.StandardRestore(abstract)))
        except ValueError as error:
            if "MISSING" not in str(error):
                raise
        saved = dict(_leaves_by_path(self.restore_raw(step)))
        leaves = []
        for path, leaf in _leaves_by_path(like):
            value = np.asarray(saved.get(path, leaf), dtype=np.asarray(leaf).dtype)
            if value.shape != np.shape(leaf):
                raise ValueError(f"checkpoint step {step} under {self.directory}: {'.'.join(path)} has shape "
                                 f"{value.shape}, the run needs {np.shape(leaf)}")
            leaves.append(value)
        return jax.tree_util.tree_unflatten(jax.tree_util.tree_structure(like), leaves)

    def restore_raw(self, step: int | None = None) -> Any:
        """Restore without a target: the saved tree as nested dicts of arrays (a NamedTuple's fields by name)."""
        step = self.latest_step() if step is None else step
        if step is None:
            raise FileNotFoundError(f"no checkpoint under {self.directory}")
        return self._manager.restore(step, args=ocp.args.StandardRestore())

    def close(self) -> None:
        self._manager.close()


def uncommitted(tree: Any) -> Any:
    """The arrays as a jitted program returns them, placed on the default device but not committed to it. Orbax
    commits what it restores, and XLA writes a committed argument's sharding into the program: a resumed run's
    chunk was a new program (one more compile, a cache miss) where it is now the uninterrupted run's."""
    import jax.numpy as jnp

    return jax.tree_util.tree_map(lambda leaf: jnp.asarray(np.asarray(leaf)), tree)


def _leaves_by_path(tree) -> list:
    """[(path, leaf)] with each path a tuple of field names, keys and indices as strings (a NamedTuple, a dataclass
    and the nested dicts of a raw restore name the same leaf alike)."""
    def name(key):
        for attr in ("name", "key", "idx"):
            if hasattr(key, attr):
                return str(getattr(key, attr))
        return str(key)

    return [(tuple(name(k) for k in path), leaf) for path, leaf in jax.tree_util.tree_flatten_with_path(tree)[0]]


def restore_params(directory: str | Path, step: int | None = None) -> Any:
    """The network parameters (leading seed axis) saved at `step` (default: the latest) under `directory`: the
    train_state.params of a runner checkpoint, or of a selection (isli.train.select)."""
    ckpt = Checkpoints(directory)
    try:
        return ckpt.restore_raw(step)["train_state"]["params"]
    finally:
        ckpt.close()
