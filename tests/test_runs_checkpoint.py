"""Checkpoints (isli/runs/checkpoint.py): a saved step restores, and its files name no folder of this machine."""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from isli.runs.checkpoint import COMMIT_MARKER, Checkpoints


def test_a_saved_step_restores_and_its_commit_markers_name_it_from_the_run_folder(tmp_path):
    run = tmp_path / "runs" / "tgr-0123456789"
    ckpt = Checkpoints(run / "checkpoints")
    tree = {"w": jnp.arange(3.0), "step": jnp.int32(7)}
    ckpt.save(5, tree)
    restored = ckpt.restore(tree)
    ckpt.close()
    np.testing.assert_array_equal(restored["w"], tree["w"])
    assert int(restored["step"]) == 7
    markers = sorted(p.relative_to(run).as_posix() for p in run.rglob(COMMIT_MARKER))
    assert markers == ["checkpoints/5/commit_success.txt", "checkpoints/5/default/commit_success.txt"]
    texts = [(run / m).read_text() for m in markers]
    assert texts == ["Checkpoint commit was successful to checkpoints/5",
                     "Checkpoint commit was successful to checkpoints/5/default"]
    assert not any(str(tmp_path).encode() in p.read_bytes() for p in run.rglob("*") if p.is_file())
