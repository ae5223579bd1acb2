"""The exit codes of every `python -m isli.*` command, one convention for the whole CLI (docs/usage.md, "Exit codes")."""
from __future__ import annotations

from enum import IntEnum


class ExitCode(IntEnum):
    OK = 0             # everything asked for is completed (or already was)
    RUN_FAILED = 1     # a run started and failed: its record says `failed`, the cause is on stderr
    USAGE = 2          # a bad command line or config: nothing ran and no run record was written
    SWEEP_PARTIAL = 3  # a multirun in which some jobs completed and others did not
    BUSY = 4           # the run folder is held by another live process (rerun later, or add --wait)
    INTERRUPTED = 130  # Ctrl-C: the record says `interrupted`; the same command resumes
    TERMINATED = 143   # SIGTERM (a scheduler's time limit or pre-emption): as Ctrl-C, `interrupted`, resumable
