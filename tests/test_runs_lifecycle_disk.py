"""A run's true status when the disk fails it: a write failure mid-run, a disk that stays full, a disk filled to
the last byte, and a disk full before launch (isli/runs/lifecycle.py). The small disks are tmpfs mounts."""
from __future__ import annotations

import contextlib
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import SMOKE, cli_env, run_cli, smoke_record
from isli.runs.lifecycle import LOG_NAME, RunFailed
from isli.runs.record import RunRecord, run_index

pytestmark = pytest.mark.e2e  # every test here launches commands or trains end to end

DISK_FULL = "OSError(28, 'No space left on device', str(self.metrics_path))"


# a run whose metrics writer fails on the second chunk, as a full disk or a folder turned read-only would
FAILING_RUN = f"""
import runpy, sys
import isli.runs.record as tracking
calls = []
original = tracking.RunRecord.append_metrics
def append_then_fail(self, rows):
    calls.append(1)
    if len(calls) == 2:
        raise {DISK_FULL}
    return original(self, rows)
tracking.RunRecord.append_metrics = append_then_fail
sys.argv = ["isli.train"] + sys.argv[1:]
runpy.run_module("isli.train", run_name="__main__")
"""


def test_a_write_failure_mid_run_ends_in_one_line_a_failed_record_and_no_debris(tmp_path):
    args = ["+arch=ds", *SMOKE, f"output_root={tmp_path}"]
    result = subprocess.run([sys.executable, "-c", FAILING_RUN, *args], cwd=tmp_path, env=cli_env(),
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 1, result.stderr[-3000:]
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr[-3000:]
    record = smoke_record(tmp_path)
    assert lines[0].startswith(f"error: run {record.path.name} failed: OSError: [Errno 28] No space left on device")
    assert str(record.metrics_path) in lines[0] and str(record.path / LOG_NAME) in lines[0]
    summary = record.read_summary()
    assert summary["status"] == "failed" and summary["error"].startswith("OSError: [Errno 28]")
    assert "Traceback" in (record.path / LOG_NAME).read_text()  # the whole traceback is in the run's log
    assert not list(record.path.glob(".*.tmp"))
    assert run_index(tmp_path).iloc[0]["status"] == "failed"
    resumed = run_cli("isli.train", *args, cwd=tmp_path, timeout=600)  # the disk has room again
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert record.read_summary()["status"] == "completed"
    assert sorted(record.read_metrics()["update"]) == [0, 1, 2, 3]


@contextlib.contextmanager
def small_disk(folder: Path, size: str):
    """A tmpfs of `size` mounted at folder for the block (skips where this machine refuses the mount)."""
    folder.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f"a small disk needs a tmpfs mount, which this machine refused: {mounted.stderr.strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)


def test_a_disk_that_stays_full_ends_in_one_line_a_failed_record_and_no_unfinished_checkpoint(tmp_path):
    import json

    # 400 kB: room for the record and about one smoke checkpoint, never for the whole run
    with small_disk(tmp_path / "disk", "400k") as disk:
        args = ["+arch=ds", *SMOKE, "ppo.total_timesteps=2048", f"output_root={disk}"]
        result = subprocess.run([sys.executable, "-m", "isli.train", *args], cwd=tmp_path, env=cli_env(),
                                capture_output=True, text=True, timeout=600)
        lines = [text for text in result.stderr.splitlines() if text.strip()]
        assert result.returncode == 1 and len(lines) == 1, result.stderr[-3000:]  # no logging tracebacks after it
        assert lines[0].startswith("error: run ds-") and "No space left on device" in lines[0]
        summary = json.loads(next((disk / "runs").glob("*/summary.json")).read_text())
        assert summary["status"] == "failed" and "No space left on device" in summary["error"]
        assert not list(disk.rglob("*.orbax-checkpoint-tmp*"))  # the save that never committed is gone


def _fill(path: Path) -> None:
    """Write zeros to `path` until the disk refuses another byte."""
    with open(path, "wb", buffering=0) as filler:
        for size in (65536, 4096, 512, 1):
            with contextlib.suppress(OSError):
                while True:
                    filler.write(bytes(size))


def test_a_disk_filled_to_the_last_byte_mid_run_still_gets_the_end_status(tmp_path):
    """The failed status lands in summary.json though nothing else fits: the run's reserve gives the room back
    (without it the record stayed `running` and the line ended "the record could not be updated")."""
    from isli.runs.lifecycle import RESERVE_NAME, run_lifecycle

    with small_disk(tmp_path / "disk", "128k") as disk:
        record = RunRecord(disk / "run")
        with pytest.raises(RunFailed, match="No space left on device") as failed:
            with run_lifecycle(record) as life:
                life.start(num_updates=3)
                assert (record.path / RESERVE_NAME).stat().st_size > 0
                _fill(disk / "filler")
                with pytest.raises(OSError):  # the disk is full to the last byte
                    (disk / "one more").write_bytes(b"x")
                life.beat(updates_done=1)  # what the next heartbeat meets
        assert "could not be updated" not in str(failed.value), failed.value
        summary = record.read_summary()
        assert summary["status"] == "failed" and "No space left on device" in summary["error"]
        assert (record.path / summary["traceback_log"]).exists() or Path(summary["traceback_log"]).exists()
        assert not (record.path / RESERVE_NAME).exists() and not list(record.path.glob(".*.tmp"))


def test_a_disk_full_before_launch_is_exit_1_in_one_line_and_leaves_nothing(tmp_path):
    with small_disk(tmp_path / "disk", "64k") as disk:
        (disk / "filler").write_bytes(b"\0" * 60_000)
        _fill(disk / "rest")
        result = run_cli("isli.train", "+arch=ds", *SMOKE, f"output_root={disk}", cwd=tmp_path, timeout=300)
        lines = [text for text in result.stderr.splitlines() if text.strip()]
        assert result.returncode == 1, result.stderr[-3000:]
        assert lines == [f"error: OSError: [Errno 28] No space left on device, writing Hydra's log folder under "
                         f"{disk / 'hydra'}; nothing ran"], result.stderr[-3000:]
        assert sorted(p.name for p in disk.iterdir()) == ["filler", "rest"]
