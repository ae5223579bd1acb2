"""A config that cannot train is rejected in one line before any JAX work, and leaves no run record."""
from __future__ import annotations

import pytest

from conftest import compose_train
from isli.train.job import run_training


@pytest.mark.parametrize("override,needle", [
    ("num_seeds=0", "num_seeds=0 must be >= 1"),
    ("env.v_max=0", "env.v_max = 0.0 is invalid: must be > 0"),
    ("env.prober_v_max=0", "env.prober_v_max = 0.0 is invalid: must be > 0"),
    ("env.push_cap=0", "env.push_cap = 0.0 is invalid: must be > 0, or null"),
    ("train.updates_per_chunk=0", "train.updates_per_chunk=0 must be >= 1"),
    ("ppo.num_envs=7", "ppo.num_envs=7 must be divisible by ppo.num_minibatches=2"),
    ("curriculum.r_p=-1.0", "curriculum.r_p=-1.0 must be > 0"),
    ("ppo.leader_coef=1.0", "needs model.leader_head=true"),
    ("env.dt=0", "env.dt = 0.0 is invalid: must be > 0"),
    ("env.r_p=0", "env.r_p = 0.0 is invalid: must be > 0"),
    ("env.d_sep=-0.1", "env.d_sep = -0.1 is invalid: must be > 0"),
    ("env.w_coh=-1", "env.w_coh = -1.0 is invalid: must be >= 0"),
    ("env.K_p=-2", "env.K_p = -2.0 is invalid: must be >= 0"),
    ("env.max_steps=0", "env.max_steps = 0 is invalid: must be >= 1"),
    ("env.num_substeps=0", "env.num_substeps = 0 is invalid: must be >= 1"),
    ("env.goal_dist_max=1", "env.goal_dist_max = 1.0 is invalid: must be >= goal_dist_min"),
    ("env.prober_dist_min=11 env.prober_dist_max=12", "env.prober_dist_max = 12.0 is invalid: must be < term_dist"),
    ("env.goal_tol=100", "env.goal_tol = 100.0 is invalid: must be < goal_dist_min"),
    ("env.w_mli=-1", "env.w_mli = -1.0 is invalid: must be >= 0"),
    ("env.mask_factor=5", "env.mask_factor = 5.0 is invalid: must be in [0, 1]"),
    ("ppo.num_envs=0", "ppo.num_envs=0 must be > 0"),
    ("ppo.lr=nan", "ppo.lr=nan must be a finite number"),
    ("logger.name=bogus", "logger.name='bogus' is unknown; allowed: wandb, none"),
    ("logger.mode=bogus", "logger.mode='bogus' is unknown; allowed: offline, online, disabled"),
    ("ppo.clip_eps=inf", "ppo.clip_eps=inf must be a finite number"),
    ("ppo.ent_coef=nan", "ppo.ent_coef=nan must be a finite number"),
    ("ppo.num_steps=0", "ppo.num_steps=0 must be > 0"),
    ("ppo.num_minibatches=0", "ppo.num_minibatches=0 must be > 0"),
    ("ppo.gamma=1.5", "ppo.gamma=1.5 must lie in [0, 1]"),
    ("ppo.max_grad_norm=0", "ppo.max_grad_norm=0.0 must be > 0"),
    ("ppo.ent_coef=-0.1", "ppo.ent_coef=-0.1 must be >= 0"),
    ("ppo.reward_scale=0", "ppo.reward_scale=0.0 must be a finite number > 0"),
    ("ppo.reward_scale=-1", "ppo.reward_scale=-1.0 must be a finite number > 0"),
    ("ppo.imitation_fade=0", "ppo.imitation_fade=0.0 must lie in (0, 1]"),
    ("ppo.imitation_fade=1.5", "ppo.imitation_fade=1.5 must lie in (0, 1]"),
    ("ppo.imitation_fade=nan", "ppo.imitation_fade=nan must lie in (0, 1]"),
    ("ppo.imitation_fade=0.5", "ppo.imitation_fade=0.5 needs ppo.imitation_coef > 0"),
    ("curriculum.v_max_mix=[0.5,0.23]", "curriculum.v_max_mix=[0.5, 0.23] must be [lo, hi] m/s with 0 < lo <= hi < inf"),
    ("curriculum.v_max_mix=[0.3]", "curriculum.v_max_mix=[0.3] must be [lo, hi] m/s with 0 < lo <= hi < inf"),
    ("curriculum.v_max_mix=[0.4,0.5]", "curriculum.v_max_mix=[0.4, 0.5] must hold env.v_max=0.3"),
    ("model.d_model=0", "model.d_model must be >= 1, got 0"),
    ("model.ssm_size=7", "model.ssm_size must be even"),
    ("train.keep_checkpoints=0", "train.keep_checkpoints=0 must be >= 1"),
    ("train.progress_every_s=-1", "train.progress_every_s=-1.0 must be >= 0"),
    ("train.heldout_every_updates=-1", "train.heldout_every_updates=-1 must be >= 0 (0: no probe)"),
    ("train.heldout_episodes=0", "train.heldout_episodes=0 must be >= 1"),
    ("train.heldout_num_agents=1", "train.heldout_num_agents=1 must be >= 2"),
    ("train.heldout_v_max=0", "train.heldout_v_max=0.0 must be > 0 m/s"),
    ("train.select_after=[best]", "criterion 'best' is unknown; allowed: validation, midway, heldout"),
    ("train.select_after=[validation]", "needs kept checkpoints to choose among: set train.keep_every_updates > 0"),
    ("train.select_episodes=0", "train.select_episodes=0 must be >= 1"),
    ("train.select_after=[midway] train.keep_every_updates=2 train.heldout_num_agents=16", "no swarm size lies between the training N = 15 and the held-out probe's N = 16"),
])
def test_a_config_that_cannot_train_leaves_no_record(tmp_path, override, needle):
    cfg = compose_train(["+arch=ds", "preset=smoke", "logger=none", f"output_root={tmp_path}", *override.split()])
    with pytest.raises(ValueError) as err:
        run_training(cfg)
    assert needle in str(err.value) and "\n" not in str(err.value)
    assert not (tmp_path / "runs").exists()  # no record, no checkpoint, no wandb run


class Stop(Exception):
    """Raised where the record would be opened: run_training has checked (or not) by then, and trains nothing."""


@pytest.fixture
def counted(monkeypatch):
    """The number of times run_training's config reaches validate_run_config; opening a record stops the run."""
    import isli.train.checks as checks
    import isli.train.job as job

    calls = []
    real = checks.validate_run_config
    monkeypatch.setattr(checks, "validate_run_config", lambda cfg: (calls.append(cfg), real(cfg)))

    def no_record(path):
        raise Stop(path)

    monkeypatch.setattr(job, "RunRecord", no_record)
    return calls


def test_the_command_lines_config_is_checked_once(tmp_path, counted):
    from isli.train.cli import checked_config

    cfg = compose_train(["+arch=ds", "preset=smoke", "logger=none", f"output_root={tmp_path}"])
    once = checked_config(cfg, validate=True)  # what `python -m isli.train` does before the training libraries load
    assert len(counted) == 1
    with pytest.raises(Stop):
        run_training(once)
    assert len(counted) == 1  # not again
    with pytest.raises(Stop):
        run_training(cfg)  # any other form is checked here: the in-process entry, a sweep job's fresh process
    assert len(counted) == 2
    assert checked_config(cfg, validate=False) == once.config  # a sweep's parent leaves the check to each job
    assert len(counted) == 2
