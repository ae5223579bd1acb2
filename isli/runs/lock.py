"""One owner per run folder: an exclusive `fcntl` lock on `<run>/.lock`, held while a process works on it.

The OS drops the lock when its holder exits in any way (kill -9 included), so a stale lock never
needs breaking: the next launch simply takes it. The holder's pid, host and start time are written
into the lock file, so a refused launch can name who holds the run.
"""
from __future__ import annotations

import fcntl
import os
import socket
import time
from pathlib import Path

LOCK_NAME = ".lock"


class RunBusy(ValueError):
    """Another live process holds the run folder."""


def _holder(fd: int, patience_s: float = 1.0) -> str:
    """Who holds the lock, as its holder wrote it; it writes just after taking the lock, so wait a moment."""
    deadline = time.monotonic() + patience_s
    while True:
        text = os.pread(fd, 256, 0).decode(errors="replace").strip()
        if text or time.monotonic() > deadline:
            return text or "another process"
        time.sleep(0.02)


class RunLock:
    """Take with `acquire()` (RunBusy if held); `release()` or process exit lets go."""

    def __init__(self, folder: str | Path):
        self.path = Path(folder) / LOCK_NAME
        self._fd: int | None = None

    def acquire(self, wait: bool = False, log=print) -> "RunLock":
        """Take the lock; a held one raises RunBusy naming its holder, or with `wait` blocks until it is free."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            if not wait:
                os.close(fd)
                raise RunBusy(f"run folder {self.path.parent} is in use by {holder}; rerun with --wait to wait for "
                              "it, or stop it (a run whose process died is taken over automatically)") from None
            log(f"[isli] waiting for run folder {self.path.parent}, in use by {holder}")
            fcntl.flock(fd, fcntl.LOCK_EX)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()} since {time.strftime('%Y-%m-%d %H:%M:%S')}"
                  .encode(), 0)
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> "RunLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def is_held(folder: str | Path) -> bool:
    """True while a live process holds the run folder's lock (False for a folder without one)."""
    path = Path(folder) / LOCK_NAME
    if not path.exists():
        return False
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        fcntl.flock(fd, fcntl.LOCK_UN)
        return False
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
