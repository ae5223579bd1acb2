"""End-to-end training: tiny runs through the real CLI and the real PPO, run records, resume, wandb."""
from __future__ import annotations

import logging
import signal
import subprocess
import sys
import time
from pathlib import Path

import jax
import numpy as np
import pandas as pd
import pytest

from behaviour_pin import check_pinned
from conftest import SMOKE, run_cli
from isli.train.job import NonFiniteLoss, check_finite, run_training
from isli.runs.lifecycle import RunFailed
from isli.train.ppo import compute_gae, make_train
from isli.train.setup import seed_keys, Setup, Transition
from isli.runs.record import RunRecord, run_index

pytestmark = pytest.mark.e2e  # every test here launches commands or trains end to end


def only_run(root: Path) -> RunRecord:
    runs = sorted((root / "runs").iterdir())
    assert len(runs) == 1, runs
    return RunRecord(runs[0])


def test_smoke_run_leaves_a_complete_record(tmp_path):
    result = run_cli("isli.train", "+arch=tgr", *SMOKE, "num_seeds=2", cwd=tmp_path, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    record = only_run(tmp_path / "outputs")
    summary = record.read_summary()
    assert summary["status"] == "completed" and summary["arch"] == "tgr" and summary["num_seeds"] == 2
    metrics = record.read_metrics()
    num_updates = summary["num_updates"]
    assert len(metrics) == num_updates * 2
    assert sorted(metrics["update"].unique()) == list(range(num_updates))
    for column in ("episode_return", "episode_length", "r_mli", "r_ld", "r_as", "leader_share", "loss_total",
                   "loss_actor", "loss_value", "entropy", "steps_per_sec", "env_steps", "load_avg_1m"):
        assert column in metrics.columns
    assert np.isfinite(metrics[["loss_total", "loss_value", "entropy", "r_ld"]].to_numpy()).all()
    assert (record.path / "config.yaml").exists() and record.checkpoint_dir.exists()
    index = run_index(tmp_path / "outputs")
    assert list(index["run_id"]) == [summary["run_id"]] and index.loc[0, "status"] == "completed"


def test_rerunning_a_completed_run_trains_nothing(tmp_path):
    first = run_cli("isli.train", "+arch=ds", *SMOKE, cwd=tmp_path, timeout=300)
    assert first.returncode == 0, first.stderr[-3000:]
    before = only_run(tmp_path / "outputs").read_metrics()
    second = run_cli("isli.train", "+arch=ds", *SMOKE, cwd=tmp_path, timeout=300)
    assert second.returncode == 0
    assert "already completed" in second.stdout
    pd.testing.assert_frame_equal(before, only_run(tmp_path / "outputs").read_metrics())


def metrics_of(cfg):
    setup, init, chunk = make_train(cfg)
    runners, metrics = chunk(init(seed_keys(cfg.seed, cfg.num_seeds)), setup.num_updates)
    return jax.device_get(metrics)


def test_same_seed_same_metrics_and_seeds_differ(smoke_cfg):
    smoke_cfg.num_seeds = 2
    a, b = metrics_of(smoke_cfg), metrics_of(smoke_cfg)
    for name in ("loss_total", "reward", "entropy"):
        np.testing.assert_array_equal(a[name], b[name])
    assert not np.allclose(a["reward"][0], a["reward"][1])  # the two vmapped seeds are independent
    check_pinned("smoke_train", a)  # and the same numbers as before the package move (tests/behaviour_pin.py)


def test_vmapped_seed_equals_the_same_seed_alone(smoke_cfg):
    smoke_cfg.num_seeds = 2
    both = metrics_of(smoke_cfg)
    setup, init, chunk = make_train(smoke_cfg)
    keys = seed_keys(smoke_cfg.seed, 2)
    _, second_alone = chunk(init(keys[1:]), setup.num_updates)
    np.testing.assert_allclose(both["loss_total"][1], np.asarray(second_alone["loss_total"][0]), rtol=2e-4, atol=1e-5)


def test_gae_matches_a_hand_computed_case():
    """T=3, one env, gamma=0.5, lambda=1: advantages by hand."""
    from isli.config import PPOConfig

    setup = Setup(ppo=PPOConfig(gamma=0.5, gae_lambda=1.0), net=None, env_params=None, tx=None, num_updates=1)
    reward = np.array([[1.0], [2.0], [4.0]], np.float32)
    value = np.array([[0.5], [1.0], [1.5]], np.float32)
    done = np.array([[False], [True], [False]])
    traj = Transition(obs=None, reset=None, action=None, log_prob=None, value=value, reward=reward, done=done, info=None,
                      leader_offset=None, teacher_action=None, driven=None)
    adv, targets = compute_gae(setup, traj, last_value=np.array([2.0], np.float32))
    # t=2: 4 + 0.5*2 - 1.5 = 3.5 ; t=1 (done): 2 - 1 = 1 ; t=0: delta 1 + 0.5*1 - 0.5 = 1, + 0.5*1 = 1.5
    np.testing.assert_allclose(np.asarray(adv)[:, 0], [1.5, 1.0, 3.5], rtol=1e-6)
    np.testing.assert_allclose(np.asarray(targets)[:, 0], [2.0, 2.0, 5.0], rtol=1e-6)


def test_non_finite_loss_fails_loudly():
    rows = pd.DataFrame({"update": [3, 3], "seed": [0, 1], "loss_total": [1.0, np.nan],
                         "loss_value": [1.0, 2.0], "loss_actor": [0.1, 0.1]})
    with pytest.raises(NonFiniteLoss, match="update 3, seed 1"):
        check_finite(rows)


def test_failed_run_is_recorded_with_its_error(smoke_cfg, monkeypatch):
    import isli.train.job as job

    def broken(*_):
        raise NonFiniteLoss("non-finite loss at update 0, seed 0")

    monkeypatch.setattr(job, "check_finite", broken)
    with pytest.raises(RunFailed) as err:
        run_training(smoke_cfg)
    assert isinstance(err.value.__cause__, NonFiniteLoss) and "non-finite loss" in str(err.value)
    record = only_run(Path(smoke_cfg.output_root))
    summary = record.read_summary()
    assert summary["status"] == "failed" and "non-finite loss" in summary["error"]


def wait_for(predicate, timeout: float) -> bool:
    end = time.time() + timeout
    while time.time() < end:
        if predicate():
            return True
        time.sleep(0.2)
    return False


def test_resume_after_kill_has_no_gap_and_no_duplicates(tmp_path):
    args = ["+arch=ds", *SMOKE, "ppo.total_timesteps=4096"]  # 32 updates, 16 chunks
    clean = run_cli("isli.train", *args, "output_root=clean", cwd=tmp_path, timeout=600)
    assert clean.returncode == 0, clean.stderr[-3000:]
    reference = only_run(tmp_path / "clean").read_metrics()

    import os

    env = dict(os.environ, JAX_PLATFORMS="cpu", PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "isli.train", *args, "output_root=killed"], cwd=tmp_path,
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    runs = tmp_path / "killed" / "runs"

    def some_chunks_done():
        metrics = list(runs.glob("*/metrics.parquet"))
        return bool(metrics) and RunRecord(metrics[0].parent).read_metrics()["update"].max() >= 7

    assert wait_for(some_chunks_done, 300), "training never wrote two chunks"
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)
    record = only_run(tmp_path / "killed")
    assert record.read_summary()["status"] == "running"
    partial = record.read_metrics()["update"].max()
    assert partial < 31, "the run finished before it could be killed; make it longer"

    resumed = run_cli("isli.train", *args, "output_root=killed", cwd=tmp_path, timeout=600)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert "resuming" in resumed.stdout
    metrics = record.read_metrics()
    assert record.read_summary()["status"] == "completed"
    assert sorted(metrics["update"]) == list(range(32))  # no gap, no duplicate
    for column in ("loss_total", "episode_return", "reward"):  # resumed = uninterrupted, bit for bit: the same program
        np.testing.assert_array_equal(metrics[column].to_numpy(), reference[column].to_numpy())


def test_wandb_offline_leaves_a_syncable_run(tmp_path):
    result = run_cli("isli.train", "+arch=ds", "preset=smoke", "progress=false", cwd=tmp_path, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    record = only_run(tmp_path / "outputs")
    offline = list((record.path / "wandb").glob("offline-run-*"))
    assert len(offline) == 1
    assert list(offline[0].glob("*.wandb")), "no .wandb log file for `wandb sync`"


def test_two_runs_in_the_same_second_do_not_collide(tmp_path):
    from isli.config import register_configs
    from omegaconf import OmegaConf

    register_configs()
    dirs = {OmegaConf.create({"d": "x_${isli_uid:}"}).d for _ in range(20)}
    assert len(dirs) == 20


def test_final_metrics_skip_updates_in_which_no_episode_ended():
    from isli.train.job import final_metrics

    # 10 updates, 2 seeds; the window is the last 10% = update 9. Update 9 ended no episode (NaN),
    # so each seed falls back to its last update that did: seed 0 -> 8.0, seed 1 -> 18.0.
    rows = [{"update": u, "seed": s, "env_steps": (u + 1) * 10, "episode_return": float(u + 10 * s),
             "leader_share": 0.1 * s, "episode_length": 5.0} for s in (0, 1) for u in range(10)]
    m = pd.DataFrame(rows)
    m.loc[m["update"] == 9, ["episode_return", "leader_share", "episode_length"]] = np.nan
    out = final_metrics(m)
    assert out["final_return_per_seed"] == [8.0, 18.0] and out["final_return"] == pytest.approx(13.0)
    assert out["final_leader_share"] == pytest.approx(0.05) and out["env_steps"] == 100
    m.loc[m["seed"] == 1, "episode_return"] = np.nan  # a seed that never finished an episode
    assert final_metrics(m)["final_return_per_seed"] == [8.0, None]
    m = pd.DataFrame(rows)  # with 20 updates the window is updates 18 and 19, NaN rows left out
    m = pd.concat([m, m.assign(update=m["update"] + 10, episode_return=m["episode_return"] + 10)])
    m.loc[(m["update"] == 19) & (m["seed"] == 0), "episode_return"] = np.nan
    assert final_metrics(m)["final_return_per_seed"] == [18.0, pytest.approx(28.5)]


def test_orbax_save_wait_warning_is_silenced_and_other_warnings_pass(tmp_path, monkeypatch, caplog):
    import jax.numpy as jnp
    import orbax.checkpoint.checkpoint_manager as manager

    from isli.runs.checkpoint import SAVE_WAIT_WARNING, Checkpoints

    monkeypatch.setattr(manager, "_WAIT_FOR_PREV_SAVE_WARNING_THRESHOLD_SECS", -1.0)  # warn on every save
    checkpoints = Checkpoints(tmp_path / "ckpt", keep=2)
    with caplog.at_level(logging.WARNING, logger="absl"):
        for step in (1, 2, 3):
            checkpoints.save(step, {"w": jnp.ones(3) * step})
        logging.getLogger("absl").warning("another orbax warning")
    checkpoints.close()
    messages = [r.getMessage() for r in caplog.records]
    assert "another orbax warning" in messages
    assert not [m for m in messages if SAVE_WAIT_WARNING in m]


def test_a_finished_training_closes_with_its_status_figures_record_and_next_command(tmp_path):
    from isli.train.job import closing_line

    path = tmp_path / "runs" / "tgr-1"
    summary = {"run_id": "tgr-1", "status": "completed", "env_steps": 5996544, "final_return": 1634.27417,
               "final_leader_share": 0.28354}
    assert closing_line(summary, path) == (
        f"[isli] run tgr-1 completed: 5,996,544 env steps per seed, final return 1634.27, final leader share 0.284; "
        f"record {path}; next: python -m isli.evaluate +experiment=confidence_n19 run={path}")
    quiet = closing_line({**summary, "final_return": None, "final_leader_share": float("nan")}, path)
    assert quiet.startswith("[isli] run tgr-1 completed: 5,996,544 env steps per seed; record ")  # nothing unknown
