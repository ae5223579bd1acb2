"""One owner per run folder: a second launch is refused in one line, and a dead owner's run reads `interrupted`."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import compose_train
from isli.train.job import run_training
from isli.runs.lock import RunBusy, RunLock, is_held
from isli.runs.record import RunRecord, run_id_for, run_index
from isli.config import to_container


def _record(tmp_path):
    cfg = compose_train(["+arch=ds", "preset=smoke", "logger=none", f"output_root={tmp_path}"])
    return cfg, RunRecord(tmp_path / "runs" / run_id_for(to_container(cfg)))


def test_a_second_launch_of_a_held_run_is_refused_in_one_line_and_writes_nothing(tmp_path):
    cfg, record = _record(tmp_path)
    with RunLock(record.path):
        with pytest.raises(RunBusy) as err:
            run_training(cfg)
    message = str(err.value)
    assert f"pid {os.getpid()}" in message and "in use by" in message and "\n" not in message
    assert not record.summary_path.exists() and not record.checkpoint_dir.exists()


def test_the_lock_is_free_again_after_its_holder_is_killed(tmp_path):
    cfg, record = _record(tmp_path)
    record.update_summary(run_id=record.path.name, job_type="train", status="running")
    code = f"from isli.runs.lock import RunLock; RunLock({str(record.path)!r}).acquire(); print('held', flush=True); " \
           "import time; time.sleep(60)"
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "held"
    assert is_held(record.path)
    assert run_index(tmp_path).iloc[0]["status"] == "running"  # a live owner: running
    os.kill(child.pid, signal.SIGKILL)
    child.wait(timeout=10)
    deadline = time.time() + 5
    while is_held(record.path) and time.time() < deadline:
        time.sleep(0.05)
    assert not is_held(record.path)
    assert run_index(tmp_path).iloc[0]["status"] == "interrupted"  # its process is gone
    with RunLock(record.path):  # taken over without any manual cleanup
        assert is_held(record.path)
