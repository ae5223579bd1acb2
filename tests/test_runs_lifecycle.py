"""A run's whole life: one owner, a heartbeat, and a true status on every exit (issue: reliability).

Each test reproduces one probe of the issue: a kill -9, two launches of one config at once, a launch that waits
for the holder, Ctrl-C and SIGTERM, damaged records. What a failing disk does is in test_runs_lifecycle_disk.py.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import ROOT, SMOKE, cli_env, compose_train, run_cli, smoke_record
from isli.train.job import run_training
from isli.runs.lifecycle import RunFailed
from isli.runs.lock import RunLock
from isli.runs.record import RunRecord, run_index

pytestmark = pytest.mark.e2e  # every test here launches commands or trains end to end


def test_an_exception_in_process_is_recorded_and_raised_as_one_line(tmp_path, monkeypatch):
    import isli.runs.record as tracking

    def disk_full(self, rows):
        raise OSError(28, "No space left on device", str(self.metrics_path))

    monkeypatch.setattr(tracking.RunRecord, "append_metrics", disk_full)
    with pytest.raises(RunFailed) as err:
        run_training(compose_train(["+arch=ds", *SMOKE, f"output_root={tmp_path}"]))
    assert "\n" not in str(err.value) and "No space left on device" in str(err.value)
    assert isinstance(err.value.__cause__, OSError)


def test_a_killed_run_reads_interrupted_and_the_next_launch_takes_it_over(tmp_path):
    args = ["+arch=ds", *SMOKE, "ppo.total_timesteps=1000000", f"output_root={tmp_path}"]
    record = smoke_record(tmp_path, "ppo.total_timesteps=1000000")
    child = subprocess.Popen([sys.executable, "-m", "isli.train", *args], cwd=tmp_path, env=cli_env(),
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 300
        while time.time() < deadline and not record.read_summary().get("updates_done"):
            time.sleep(0.5)
        summary = record.read_summary()
        assert summary["status"] == "running" and summary["pid"] == child.pid and summary["updates_done"] >= 1
        assert run_index(tmp_path).iloc[0]["status"] == "running"
    finally:
        os.kill(child.pid, signal.SIGKILL)
        child.wait(timeout=30)
    listed = run_cli("isli.runs", "--root", str(tmp_path), cwd=tmp_path, timeout=120)
    assert listed.returncode == 0 and "interrupted" in listed.stdout and " running" not in listed.stdout
    from isli.runs.lifecycle import run_lifecycle

    said = []
    with run_lifecycle(record, log=said.append):
        pass
    assert len(said) == 1 and f"left running by pid {child.pid}" in said[0] and "taking over" in said[0]


def test_two_launches_of_one_config_at_once_one_trains_and_the_other_refuses(tmp_path):
    args = ["+arch=ds", *SMOKE, f"output_root={tmp_path}"]
    launches = [subprocess.Popen([sys.executable, "-m", "isli.train", *args], cwd=tmp_path, env=cli_env(),
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outcomes = sorted((p.wait(timeout=600), p.stderr.read()) for p in launches)
    (ok, _), (busy, refusal) = outcomes
    record = smoke_record(tmp_path)
    if busy == 0:  # the second started after the first had finished: it found the run completed
        assert ok == 0 and record.read_summary()["status"] == "completed"
    else:
        assert (ok, busy) == (0, 4), refusal
        assert refusal.strip().count("\n") == 0 and "is in use by pid" in refusal and "--wait" in refusal
    assert record.read_summary()["status"] == "completed" and record.read_summary()["error"] is None
    assert sorted(record.read_metrics()["update"]) == [0, 1, 2, 3]  # no update lost or doubled


def test_a_launch_with_wait_trains_once_the_holder_lets_go(tmp_path):
    record = smoke_record(tmp_path)
    holder = f"from isli.runs.lock import RunLock; RunLock({str(record.path)!r}).acquire(); print('held', flush=True); " \
             "input()"  # holds the run folder until told to go
    child = subprocess.Popen([sys.executable, "-c", holder], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                             env=cli_env())
    try:
        assert child.stdout.readline().strip() == "held"
        refused = run_cli("isli.train", "+arch=ds", *SMOKE, f"output_root={tmp_path}", cwd=tmp_path, timeout=300)
        assert refused.returncode == 4 and "in use by pid" in refused.stderr, refused.stderr[-3000:]
        assert not record.summary_path.exists()  # the refused launch wrote nothing
        waiter = subprocess.Popen([sys.executable, "-m", "isli.train", "+arch=ds", *SMOKE, f"output_root={tmp_path}",
                                   "--wait"], cwd=tmp_path, env=cli_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True)
        first = waiter.stdout.readline()
        assert "waiting for run folder" in first and f"pid {child.pid}" in first
        child.communicate("go\n", timeout=30)
        out, err = waiter.communicate(timeout=600)
    finally:
        child.kill()
    assert waiter.returncode == 0, err[-3000:]
    assert record.read_summary()["status"] == "completed"


def test_a_refused_evaluation_leaves_no_folder(tmp_path):
    from isli.runs.lifecycle import run_lifecycle

    record = RunRecord(tmp_path / "evals" / "custom-0123456789")
    with pytest.raises(ValueError):
        with run_lifecycle(record):
            raise ValueError("eval.episodes=0 must be >= 1")  # rejected before the run started
    assert not record.path.exists()


def test_a_stale_record_of_another_host_reads_interrupted_once_its_heartbeat_is_old(tmp_path):
    from isli.runs.record import STALE_AFTER_S

    for name, age in (("fresh", 10.0), ("stale", STALE_AFTER_S + 60)):
        RunRecord(tmp_path / "runs" / name).update_summary(
            run_id=name, job_type="train", status="running", host="another-host", pid=1, heartbeat=time.time() - age,
            created=time.time())
    statuses = dict(zip(run_index(tmp_path)["run_id"], run_index(tmp_path)["status"]))
    assert statuses == {"fresh": "running", "stale": "interrupted"}
    with RunLock(tmp_path / "runs" / "fresh"):  # a lock on this host does not change another host's reading
        assert run_index(tmp_path).set_index("run_id").loc["fresh", "status"] == "running"


# The child restores Python's KeyboardInterrupt handler itself: run from a shell's background job
# (nohup pytest &), SIGINT arrives ignored and Python installs no handler; preexec_fn would do it in the
# forked child of a multithreaded (JAX) process instead, which can deadlock.
_WITH_SIGINT = ("import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
                "sys.argv[0] = 'isli.train'; runpy.run_module('isli.train', run_name='__main__', alter_sys=True)")


@pytest.mark.parametrize("stop,code,line", [(signal.SIGINT, 130, "error: interrupted"),
                                            (signal.SIGTERM, 143, "error: terminated (SIGTERM)")])
def test_ctrl_c_or_sigterm_ends_in_one_line_and_an_interrupted_record_that_resumes(tmp_path, stop, code, line):
    args = ["+arch=ds", *SMOKE, "ppo.total_timesteps=1000000", f"output_root={tmp_path}"]
    record = smoke_record(tmp_path, "ppo.total_timesteps=1000000")
    child = subprocess.Popen([sys.executable, "-c", _WITH_SIGINT, *args], cwd=tmp_path, env=cli_env(),
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 300
        while time.time() < deadline and not record.read_summary().get("updates_done"):
            time.sleep(0.5)
        child.send_signal(stop)
        _, err = child.communicate(timeout=120)
    finally:
        if child.poll() is None:  # never leave a training process behind a failed test
            child.kill()
            child.wait(30)
    assert child.returncode == code, err[-3000:]
    lines = [text for text in err.splitlines() if text.strip()]
    assert len(lines) == 1 and lines[0].startswith(line), err[-3000:]
    summary = record.read_summary()
    assert summary["status"] == "interrupted" and "rerun the same command to resume" in summary["error"]
    assert record.checkpoint_dir.exists() and not list(record.path.glob(".*.tmp"))


def test_ctrl_c_while_jax_compiles_stops_the_run_at_the_next_chance(tmp_path):
    # an empty compilation cache: the first programs compile for tens of seconds, and the signal lands in that
    # time, where Python may run its handler inside a compiler callback that drops the exception
    args = ["+arch=ds", *SMOKE, "ppo.total_timesteps=1000000", f"output_root={tmp_path}"]
    record = smoke_record(tmp_path, "ppo.total_timesteps=1000000")
    env = dict(cli_env(), ISLI_JAX_CACHE=str(tmp_path / "empty-cache"))
    child = subprocess.Popen([sys.executable, "-c", _WITH_SIGINT, *args], cwd=tmp_path, env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 300
        while time.time() < deadline and record.read_summary().get("status") != "running":
            time.sleep(0.2)
        time.sleep(2.0)  # inside make_train's compilations: nothing is cached
        assert not record.read_summary().get("updates_done"), "the first chunk ended before the signal was sent"
        child.send_signal(signal.SIGINT)
        _, err = child.communicate(timeout=300)  # without the next-chance check, training went on to 1M steps
    finally:
        if child.poll() is None:
            child.kill()
            child.wait(30)
    assert child.returncode == 130, err[-3000:]
    assert [text for text in err.splitlines() if text.startswith("error:")] == [
        "error: interrupted; the run record says `interrupted`, and the same command resumes it"], err[-3000:]
    summary = record.read_summary()
    assert summary["status"] == "interrupted" and not summary.get("updates_done")


def test_a_damaged_summary_is_named_and_hides_no_other_run(tmp_path, capsys):
    import shutil

    for run in ("tgr-0682f6e0d8", "tgr-791cf78548"):
        shutil.copytree(ROOT / "trained" / "runs" / run, tmp_path / "runs" / run)
    damaged = tmp_path / "runs" / "tgr-0682f6e0d8" / "summary.json"
    damaged.write_text('{"status": "compl')  # a write cut short
    index = run_index(tmp_path)
    assert list(index["run_id"]) == ["tgr-791cf78548"]
    assert f"left out of the run index: {damaged} is not valid JSON" in capsys.readouterr().err
    result = run_cli("isli.evaluate", f"run={damaged.parent}", f"output_root={tmp_path / 'out'}", cwd=tmp_path,
                     timeout=300)
    assert result.returncode == 2 and result.stderr.strip().count("\n") == 0, result.stderr[-2000:]
    assert f"error: {damaged} is not valid JSON" in result.stderr and not (tmp_path / "out").exists()


def test_a_damaged_checkpoint_is_named_with_the_kept_steps_that_may_still_read(tmp_path):
    import shutil

    run = tmp_path / "tgr-a81e9c31f3"
    shutil.copytree(ROOT / "trained" / "runs" / run.name, run)
    for chunk in (run / "checkpoints" / "1464" / "default" / "ocdbt.process_0" / "d").iterdir():
        chunk.write_bytes(chunk.read_bytes()[:10])  # a copy cut short
    result = run_cli("isli.evaluate", f"run={run}", f"output_root={tmp_path / 'out'}", "eval.episodes=1",
                     "eval.num_agents=[6]", "eval.v_max=[0.3]", "progress=false", cwd=tmp_path, timeout=300)
    assert result.returncode == 2, result.stderr[-2000:]
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("error: run tgr-a81e9c31f3: checkpoint 1464 under ") and "cannot be read" in last
    assert last.endswith("kept steps that may still read: 1460 (eval.checkpoint=STEP)") and len(last) < 500
    assert not (tmp_path / "out").exists()


def test_a_long_error_keeps_what_failed_and_why_in_its_one_line():
    from isli.runs.lifecycle import ONE_LINE_LIMIT, one_line

    err = ValueError("Failed writing: " + "/deep/folder" * 60 + ": No space left on device [os_error_code='28']")
    line = one_line(err)
    assert line.startswith("ValueError: Failed writing: /deep/folder") and " ... " in line
    assert line.endswith("No space left on device [os_error_code='28']")
    assert len(line) == len("ValueError: ") + ONE_LINE_LIMIT
    assert one_line(ValueError("short")) == "ValueError: short"


def test_a_key_added_at_its_neutral_value_keeps_the_earlier_runs_ids():
    # the runs recorded before env/curriculum.boid_arrive_share existed resume under the same id; the aid itself is a
    # new recipe
    from isli.runs.record import NEUTRAL_ADDITIONS, config_hash

    before = {"arch": {"name": "tgr"}, "env": {"v_max": 0.3}, "curriculum": {"r_p": 0.3}, "seed": 0}
    after = {**before, "env": {"v_max": 0.3, "boid_arrive_share": 0.0},
             "curriculum": {"r_p": 0.3, "boid_arrive_share": None}}
    assert set(NEUTRAL_ADDITIONS) == {("env", "boid_arrive_share"), ("curriculum", "boid_arrive_share"),
                                      ("ppo", "teacher_drive"), ("env", "nrp_scale"), ("env", "mli_mask"),
                                      ("ppo", "imitation_fade"), ("curriculum", "v_max_mix")}
    assert config_hash(after) == config_hash(before)
    aided = {**after, "curriculum": {"r_p": 0.3, "boid_arrive_share": 1.0}}
    assert config_hash(aided) != config_hash(before)
    # the 2026-12-23 additions (ppo.teacher_drive, env.nrp_scale, env.mli_mask) and ppo.imitation_fade alike
    later = {**after, "ppo": {"lr": 1e-3, "teacher_drive": 0.0, "imitation_fade": None},
             "env": {"v_max": 0.3, "boid_arrive_share": 0.0, "nrp_scale": 10.0, "mli_mask": "paper"},
             "curriculum": {"r_p": 0.3, "boid_arrive_share": None, "v_max_mix": None}}
    assert config_hash(later) == config_hash({**before, "ppo": {"lr": 1e-3}})
    for section, key, value in (("ppo", "teacher_drive", 0.25), ("env", "nrp_scale", 1.0), ("env", "mli_mask", "gains"),
                                ("ppo", "imitation_fade", 0.6), ("curriculum", "v_max_mix", [0.23, 0.5])):
        changed = {**later, section: {**later[section], key: value}}
        assert config_hash(changed) != config_hash(later), key
    assert after["env"] == {"v_max": 0.3, "boid_arrive_share": 0.0}  # the container itself is left as it was
