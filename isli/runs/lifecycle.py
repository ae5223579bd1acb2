"""One lifecycle for every run, training and evaluation alike: own the run folder, keep a heartbeat in its
record, and end in a true status.

`run_lifecycle(record)` takes the folder's lock (isli.runs.lock), logs the takeover of a run whose process
died, and yields a `Lifecycle`. `start(**fields)` writes `running` with the holder's pid, host and a
heartbeat; `beat()` refreshes the heartbeat. Any exception after `start` ends as status `failed` (or
`interrupted` for Ctrl-C) with the error in summary.json, the full traceback in `<run>/run.log`, and one
`RunFailed` line for the terminal. This process's temporary files in the folder are removed on every exit.

A started run keeps RESERVE_BYTES of the disk in its folder (`.end-status.reserve`) and frees them just before
it writes its end status: a disk that filled up during the run still has room for the record to say how it
ended. A run killed outright leaves the reserve, and the run that takes the folder over reuses it.
"""
from __future__ import annotations

import contextlib
import os
import socket
import tempfile
import time
import traceback
from pathlib import Path
from typing import Callable, Iterator

from isli.runs.lock import RunLock
from isli.runs.paths import portable_path
from isli.runs.record import RunRecord

LOG_NAME = "run.log"
RESERVE_NAME = ".end-status.reserve"
RESERVE_BYTES = 32 * 1024
"""Room for the end status: summary.json's atomic rewrite (the old file and the new one, a few kB each) and the
traceback's lines in run.log, with pages to spare on a 4 kB-page disk."""


class RunFailed(RuntimeError):
    """A started run failed; the message is one line naming the cause, the run and where the traceback is."""


def owner_fields() -> dict:
    """Who holds a run now: written into its summary at start and refreshed by every heartbeat."""
    return {"pid": os.getpid(), "host": socket.gethostname(), "heartbeat": time.time()}


ONE_LINE_LIMIT = 400
"""Characters of an error's message kept on the terminal (a TensorStore error runs to thousands); the run's log
holds the whole traceback."""


def one_line(err: BaseException) -> str:
    """`Type: message` on one line (OSError keeps its errno text and path), cut to ONE_LINE_LIMIT characters in
    the middle: a long message starts with what failed and ends with why (an OS reason such as "No space left")."""
    text = " ".join(str(err).split()) or "(no message)"
    if len(text) > ONE_LINE_LIMIT:
        head = (ONE_LINE_LIMIT - 5) * 2 // 3
        text = text[:head] + " ... " + text[-(ONE_LINE_LIMIT - 5 - head):]
    return f"{type(err).__name__}: {text}"


def remove_own_temporaries(folder: Path) -> None:
    """Delete the `.<name>.<pid>.tmp` files this process left in a run folder (a write that failed midway)."""
    if folder.is_dir():
        for tmp in folder.glob(f".*.{os.getpid()}.tmp"):
            with contextlib.suppress(OSError):
                tmp.unlink()


ORBAX_UNFINISHED = "*.orbax-checkpoint-tmp*"  # orbax's folder of a save that has not committed yet


def remove_unfinished_checkpoints(record: RunRecord) -> None:
    """Delete the checkpoint saves that never committed (orbax cannot read them): after a failure, so that a
    disk that filled up during a save has room for the record's end status."""
    import shutil

    if record.checkpoint_dir.is_dir():
        for unfinished in record.checkpoint_dir.glob(ORBAX_UNFINISHED):
            shutil.rmtree(unfinished, ignore_errors=True)


def write_traceback(record: RunRecord, text: str) -> Path:
    """Append a traceback to the run's log; a folder that cannot be written gets it in the temp folder."""
    stamp = time.strftime("%Y-%m-%d %H:%M:%S")
    for path in (record.path / LOG_NAME, Path(tempfile.gettempdir()) / f"isli-{record.path.name}.log"):
        try:
            with open(path, "a") as log:
                log.write(f"--- {stamp} pid {os.getpid()}\n{text}\n")
            return path
        except OSError:
            continue
    return record.path / LOG_NAME  # pragma: no cover - even the temp folder refused


class Lifecycle:
    """The run a `run_lifecycle` block owns."""

    def __init__(self, record: RunRecord):
        self.record = record
        self.started = False

    def start(self, **fields) -> dict:
        reserve_end_status(self.record)  # before `started`: a disk too full for it refuses the run, leaving nothing
        self.started = True
        return self.record.update_summary(status="running", error=None, **owner_fields(), **fields)

    def beat(self, **fields) -> dict:
        return self.record.update_summary(heartbeat=time.time(), **fields)

    def finish(self, **fields) -> dict:
        free_end_status_reserve(self.record)
        return self.record.update_summary(status="completed", **fields)


def reserve_end_status(record: RunRecord) -> None:
    """Write the reserve with real bytes (a sparse file would hold no pages); OSError where the disk lacks them."""
    record.path.mkdir(parents=True, exist_ok=True)
    path = record.path / RESERVE_NAME
    try:
        with open(path, "wb") as reserve:
            reserve.write(bytes(RESERVE_BYTES))
            reserve.flush()
            os.fsync(reserve.fileno())
    except OSError:
        with contextlib.suppress(OSError):
            path.unlink(missing_ok=True)
        raise


def free_end_status_reserve(record: RunRecord) -> None:
    with contextlib.suppress(OSError):
        (record.path / RESERVE_NAME).unlink(missing_ok=True)


def _record_end(record: RunRecord, status: str, error: str, **fields) -> str:
    """Write the end status; where the record itself cannot be written, say so in the returned note."""
    free_end_status_reserve(record)
    try:
        record.update_summary(status=status, error=error, **fields)
        return ""
    except OSError as err:
        return f"; the record could not be updated ({one_line(err)})"


@contextlib.contextmanager
def run_lifecycle(record: RunRecord, wait: bool = False, log: Callable[[str], None] = print) -> Iterator[Lifecycle]:
    """Own `record`'s folder for the block (RunBusy if another process does, unless `wait`)."""
    existed = record.path.exists()
    lock = RunLock(record.path).acquire(wait=wait, log=log)
    life = Lifecycle(record)
    try:
        left = record.read_summary()
        if left.get("status") == "running":
            age = time.time() - float(left.get("heartbeat") or left.get("updated") or time.time())
            log(f"[isli] taking over {record.path.name}: it was left running by pid {left.get('pid', '?')} on "
                f"{left.get('host', '?')} (last heartbeat {age:.0f} s ago), whose process is gone")
        yield life
    except KeyboardInterrupt as stop:  # Ctrl-C, or SIGTERM as isli.runs.stops.Terminated
        if life.started:
            _record_end(record, "interrupted", f"{type(stop).__name__}: rerun the same command to resume")
        raise
    except BaseException as err:
        if not life.started:
            raise
        remove_own_temporaries(record.path)
        remove_unfinished_checkpoints(record)
        log_path = record.path / LOG_NAME  # the status first: on a full disk the record matters more than the log
        note = _record_end(record, "failed", one_line(err), traceback_log=portable_path(log_path, record.path))
        written = write_traceback(record, traceback.format_exc())
        if written != log_path:
            _record_end(record, "failed", one_line(err), traceback_log=portable_path(written, record.path))
            log_path = written
        raise RunFailed(f"run {record.path.name} failed: {one_line(err)} (run folder {record.path}; "
                        f"traceback in {log_path}){note}") from err
    finally:
        remove_own_temporaries(record.path)
        free_end_status_reserve(record)
        if not existed and not life.started:  # refused before it began: leave no folder behind
            with contextlib.suppress(OSError):
                lock.path.unlink()
                record.path.rmdir()
        lock.release()
