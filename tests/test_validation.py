"""A config that cannot train is rejected in one line before any JAX work, and leaves no run record."""
from __future__ import annotations

import pytest

from conftest import compose_train
from isli.job import run_training


@pytest.mark.parametrize("override,needle", [
    ("num_seeds=0", "num_seeds=0 must be >= 1"),
    ("env.v_max=0", "env.v_max = 0.0 is invalid: must be > 0"),
    ("env.prober_v_max=0", "env.prober_v_max = 0.0 is invalid: must be > 0"),
    ("env.push_cap=0", "env.push_cap = 0.0 is invalid: must be > 0, or null"),
    ("train.updates_per_chunk=0", "train.updates_per_chunk=0 must be >= 1"),
    ("ppo.num_envs=7", "ppo.num_envs=7 must be divisible by ppo.num_minibatches=2"),
    ("curriculum.r_p=-1.0", "curriculum.r_p=-1.0 must be > 0"),
    ("ppo.leader_coef=1.0", "needs model.leader_head=true"),
])
def test_a_config_that_cannot_train_leaves_no_record(tmp_path, override, needle):
    cfg = compose_train(["+arch=ds", "preset=smoke", "logger=none", f"output_root={tmp_path}", override])
    with pytest.raises(ValueError) as err:
        run_training(cfg)
    assert needle in str(err.value) and "\n" not in str(err.value)
    assert not (tmp_path / "runs").exists()  # no record, no checkpoint, no wandb run
