"""Multiruns: every job's record lands in the index, failures stay inside their job, reruns skip or resume."""
from __future__ import annotations

import os
import signal
import subprocess
import sys

import pandas as pd
import pytest

from conftest import SMOKE, run_cli
from isli.runs.listing import main as runs_main
from isli.runs.record import RunRecord, run_index
from test_train_job import wait_for

pytestmark = pytest.mark.e2e  # every test here launches commands or trains end to end

TINY = (*SMOKE, "ppo.total_timesteps=256")  # 2 updates per job


@pytest.fixture(scope="module")
def finished_sweep(tmp_path_factory):
    """2 archs x 2 seeds through the real multirun, once for the module."""
    cwd = tmp_path_factory.mktemp("sweep")
    result = run_cli("isli.train", "-m", "+arch=ds,tgr", "seed=0,1", *TINY, cwd=cwd, timeout=900)
    return cwd, result


def test_multirun_gives_one_completed_record_per_job(finished_sweep):
    cwd, result = finished_sweep
    assert result.returncode == 0, result.stderr[-3000:]
    index = run_index(cwd / "outputs")
    assert len(index) == 4
    assert set(index["status"]) == {"completed"}
    assert sorted(index["arch"]) == ["ds", "ds", "tgr", "tgr"]
    assert "4 of 4 jobs completed" in result.stdout


def test_rerunning_a_finished_sweep_trains_nothing(finished_sweep):
    cwd, _ = finished_sweep
    before = {p: RunRecord(p).read_metrics() for p in (cwd / "outputs" / "runs").iterdir()}
    again = run_cli("isli.train", "-m", "+arch=ds,tgr", "seed=0,1", *TINY, cwd=cwd, timeout=600)
    assert again.returncode == 0, again.stderr[-3000:]
    assert again.stdout.count("already completed") == 4
    for path, frame in before.items():
        pd.testing.assert_frame_equal(frame, RunRecord(path).read_metrics())


def test_runs_cli_filters_and_exports(finished_sweep, capsys, tmp_path):
    cwd, _ = finished_sweep
    assert runs_main(["--root", str(cwd / "outputs"), "--status", "completed", "--csv", str(tmp_path / "i.csv")]) == 0
    printed = capsys.readouterr().out
    assert printed.count("completed") >= 4
    assert len(pd.read_csv(tmp_path / "i.csv")) == 4
    assert runs_main(["--root", str(cwd / "outputs"), "--status", "bogus"]) == 2


def test_a_failing_job_does_not_stop_the_others(tmp_path):
    result = run_cli("isli.train", "-m", "+arch=ds", "env.num_agents=1,4", *TINY, cwd=tmp_path, timeout=600)
    assert result.returncode == 3  # some jobs completed, one failed: the partial-sweep exit code
    index = run_index(tmp_path / "outputs")
    assert sorted(index["status"]) == ["completed"]  # the rejected config (N = 1) leaves no run record
    assert "env.num_agents = 1 is invalid" in result.stderr + result.stdout
    assert "1 of 2 jobs completed" in result.stdout and "FAIL" in result.stdout


def test_rerunning_an_interrupted_sweep_resumes_it(tmp_path):
    args = ["+arch=ds", *SMOKE, "ppo.total_timesteps=4096"]
    env = dict(os.environ, JAX_PLATFORMS="cpu")
    proc = subprocess.Popen([sys.executable, "-m", "isli.train", *args, "seed=0"], cwd=tmp_path, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    runs = tmp_path / "outputs" / "runs"

    def one_checkpoint_done():  # a finished orbax step folder is named by its step alone
        return any(p.is_dir() and p.name.isdigit() for p in runs.glob("*/checkpoints/*"))

    assert wait_for(one_checkpoint_done, 300)
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)
    # the same config as a sweep job: job 0 resumes the killed run, job 1 starts fresh
    result = run_cli("isli.train", "-m", *args, "seed=0,1", cwd=tmp_path, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    index = run_index(tmp_path / "outputs")
    assert len(index) == 2 and set(index["status"]) == {"completed"}
    job_logs = "".join(p.read_text() for p in (tmp_path / "outputs" / "hydra").rglob("*.log"))
    assert "resuming" in result.stdout + job_logs


_SAVING_JOB = '''
import pathlib, signal, sys, time
here = pathlib.Path.cwd()
def save_then_leave(signum, frame):
    time.sleep(1.5)  # longer than subprocess.run's 0.25 s grace before it kills the child
    (here / "saved").write_text("checkpoint")
    sys.exit(143)
signal.signal(signal.SIGTERM, save_then_leave)
(here / "started").write_text("")
time.sleep(60)
'''

_SWEEP_PARENT = ("import sys; from pathlib import Path; from isli.runs.cli import outcome; from isli.runs import launch; "
                 "launch.parallel_jobs = lambda: 1; "  # outside Hydra: the launcher's n_jobs
                 "sys.exit(int(outcome(lambda: launch.run_in_fresh_process({}, 'saving_job', '', Path('job.yaml'), "
                 "'job'))))")


def test_a_sigterm_to_a_sweep_waits_for_its_job_to_save_and_ends_in_one_line(tmp_path):
    from conftest import cli_env

    (tmp_path / "saving_job.py").write_text(_SAVING_JOB)
    parent = subprocess.Popen([sys.executable, "-c", _SWEEP_PARENT], cwd=tmp_path, env=cli_env(),
                              stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        wait_for(lambda: (tmp_path / "started").exists(), 60)
        os.killpg(parent.pid, signal.SIGTERM)  # what a scheduler does: the whole process group
        _, err = parent.communicate(timeout=60)
    finally:
        if parent.poll() is None:
            os.killpg(parent.pid, signal.SIGKILL)
            parent.wait(30)
    assert (tmp_path / "saved").read_text() == "checkpoint", err  # the job was not killed while it saved
    lines = [text for text in err.splitlines() if text.strip()]
    assert parent.returncode == 143 and len(lines) == 1 and lines[0].startswith("error: terminated (SIGTERM)"), err
