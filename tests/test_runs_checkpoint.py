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


def test_a_state_field_added_after_the_checkpoint_keeps_its_fresh_value(tmp_path):
    # EnvState.boid_leader came after runs whose checkpoints resume: every saved leaf restores, the new one starts fresh
    ckpt = Checkpoints(tmp_path / "checkpoints")
    ckpt.save(3, {"env": {"p": jnp.full(3, 2.0), "k": jnp.int32(7)}, "opt": (jnp.ones(2), {"mu": jnp.arange(2.0)})})
    like = {"env": {"p": jnp.zeros(3), "k": jnp.int32(0), "boid_leader": jnp.zeros(4, bool)},
            "opt": (jnp.zeros(2), {"mu": jnp.zeros(2)})}
    restored = ckpt.restore(like)
    ckpt.close()
    np.testing.assert_array_equal(restored["env"]["p"], [2.0, 2.0, 2.0])
    assert int(restored["env"]["k"]) == 7 and restored["env"]["boid_leader"].tolist() == [False] * 4
    np.testing.assert_array_equal(restored["opt"][1]["mu"], [0.0, 1.0])


def test_a_leaf_whose_shape_changed_is_named_not_restored(tmp_path):
    import pytest

    ckpt = Checkpoints(tmp_path / "checkpoints")
    ckpt.save(1, {"env": {"p": jnp.zeros(3)}})
    with pytest.raises(ValueError, match=r"env\.p has shape \(3,\), the run needs \(4,\)"):
        ckpt.restore({"env": {"p": jnp.zeros(4), "boid_leader": jnp.zeros((), bool)}})
    ckpt.close()
